#include "hil/egm_stream.h"
#include <algorithm>

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace octsuture::hil {

double RadToEgmDeg(double rad) { return rad * 180.0 / std::numbers::pi; }
double EgmDegToRad(double deg) { return deg * std::numbers::pi / 180.0; }
double MToEgmMm(double m) { return m * 1e3; }
double EgmMmToM(double mm) { return mm * 1e-3; }

std::vector<std::array<double, 6>> EgmSetpointsDeg(const JointTrajectory& tr, const std::vector<double>& vmax,
                                                   double cycle_s) {
  const size_t n = tr.t_s.size();
  if (n == 0 || n != tr.q_rad.size())
    throw std::invalid_argument("EGM stream: trajectory needs as many times as knots, and at least one");
  if (vmax.size() != 6) throw std::invalid_argument("EGM stream: six joint speed limits expected");
  if (!(cycle_s > 0.0)) throw std::invalid_argument("EGM stream: cycle must be positive");
  if (tr.t_s[0] != 0.0) throw std::invalid_argument("EGM stream: knot 0 must be at t = 0");
  for (size_t i = 1; i < n; ++i) {
    const double dt = tr.t_s[i] - tr.t_s[i - 1];
    if (!(dt > 0.0)) throw std::invalid_argument("EGM stream: knot " + std::to_string(i) + ": times must increase");
    for (int j = 0; j < 6; ++j) {
      const double v = std::abs(tr.q_rad[i][j] - tr.q_rad[i - 1][j]) / dt;
      if (v > vmax[j] * (1.0 + 1e-12))
        throw std::invalid_argument("EGM stream: knot " + std::to_string(i) + ": joint " + std::to_string(j + 1) +
                                    " would move at " + std::to_string(v) + " rad/s, above its limit " +
                                    std::to_string(vmax[j]) + " rad/s");
    }
  }
  std::vector<std::array<double, 6>> out;
  const double t_end = tr.t_s.back();
  const long cycles = static_cast<long>(std::ceil(t_end / cycle_s - 1e-9));
  size_t k = 0;
  for (long c = 0; c <= cycles; ++c) {
    const double t = std::min(static_cast<double>(c) * cycle_s, t_end);
    while (k + 2 < n && tr.t_s[k + 1] < t) ++k;
    std::array<double, 6> sp{};
    if (n == 1) {
      for (int j = 0; j < 6; ++j) sp[j] = RadToEgmDeg(tr.q_rad[0][j]);
    } else {
      const double f = std::clamp((t - tr.t_s[k]) / (tr.t_s[k + 1] - tr.t_s[k]), 0.0, 1.0);
      for (int j = 0; j < 6; ++j) sp[j] = RadToEgmDeg(tr.q_rad[k][j] + f * (tr.q_rad[k + 1][j] - tr.q_rad[k][j]));
    }
    out.push_back(sp);
  }
  return out;
}

}  // namespace octsuture::hil
