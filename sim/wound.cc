#include "sim/wound.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace octsuture::sim {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kEndTaper_m = 1.0e-3;  // the wound's depth fades to zero over its last millimetre

double SmoothStep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

WoundShape::WoundShape(const Scenario::Wound& wound, const Scenario::Tissue& tissue, std::uint64_t seed, bool vary)
    : w_(wound), roughness_rms_(tissue.roughness_rms_m) {
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // roughness: 32 plane waves with wavelengths around the correlation length
  constexpr int kModes = 32;
  for (int i = 0; i < kModes; ++i) {
    const double k = kTwoPi / (tissue.roughness_length_m * (0.5 + u01(rng)));
    const double dir = kTwoPi * u01(rng);
    roughness_.push_back({k * std::cos(dir), k * std::sin(dir), kTwoPi * u01(rng), 1.0});
  }
  // a sum of N unit sinusoids with random phases has RMS √(N/2)
  for (auto& m : roughness_) m.amplitude = roughness_rms_ / std::sqrt(kModes / 2.0);
  // random shape: three slow modes along the wound for depth, width, centre and V/U blend
  for (int i = 0; i < 12; ++i) {
    const double wavelength = wound.length_m * (0.6 + 1.4 * u01(rng));
    shape_.push_back({0.0, kTwoPi / wavelength, kTwoPi * u01(rng), 2.0 * u01(rng) - 1.0});
  }
  // drawn after the rest, so that they stay as they were
  if (vary)
    for (int i = 0; i < 6; ++i) {
      const double wavelength = wound.variation.wavelength_m * (0.5 + u01(rng));
      variation_.push_back({0.0, kTwoPi / wavelength, kTwoPi * u01(rng), 1.0});
    }
}

double WoundShape::Variation(int first, double z) const {
  if (variation_.empty()) return 0.0;
  double v = 0.0;
  for (int i = first; i < first + 3; ++i)
    v += variation_[i].amplitude * std::sin(variation_[i].kz * z + variation_[i].phase) / 3.0;
  return v;
}

double WoundShape::CentreX(double z) const {
  const double varied = w_.offset_m + w_.variation.centre_m * Variation(0, z);
  if (w_.shape != "random") return varied;
  double c = 0.0;
  for (int i = 6; i < 9; ++i) c += shape_[i].amplitude * std::sin(shape_[i].kz * z + shape_[i].phase) / 3.0;
  return varied + w_.perturbation * 0.5 * w_.width_m * c;
}

double WoundShape::HalfWidth(double z) const {
  double hw = 0.5 * w_.width_m;
  if (w_.shape == "random") {
    double v = 0.0;
    for (int i = 3; i < 6; ++i) v += shape_[i].amplitude * std::sin(shape_[i].kz * z + shape_[i].phase) / 3.0;
    hw *= 1.0 + w_.perturbation * v;
  }
  return hw * (1.0 + w_.variation.width_fraction * Variation(3, z));
}

double WoundShape::WoundDepth(double x, double z) const {
  const double hw = HalfWidth(z);
  const double u = (x - CentreX(z)) / hw;
  if (std::abs(u) >= 1.0) return 0.0;
  const double along = std::abs(z);
  const double taper = SmoothStep((0.5 * w_.length_m - along) / kEndTaper_m);
  if (taper <= 0.0) return 0.0;
  const double au = std::abs(u);
  double profile;  // 1 at the deepest point, 0 at the rim
  if (w_.shape == "v") {
    profile = 1.0 - au;
  } else if (w_.shape == "u") {
    profile = std::sqrt(1.0 - u * u);
  } else if (w_.shape == "notch") {
    const double f = w_.notch_floor;
    profile = au <= f ? 1.0 : (1.0 - au) / (1.0 - f);
  } else {  // random: a blend of V and U whose mix, depth and width drift along z
    double mix = 0.0, depth = 0.0;
    for (int i = 0; i < 3; ++i) depth += shape_[i].amplitude * std::sin(shape_[i].kz * z + shape_[i].phase) / 3.0;
    for (int i = 9; i < 12; ++i) mix += shape_[i].amplitude * std::sin(shape_[i].kz * z + shape_[i].phase) / 3.0;
    const double a = 0.5 + 0.5 * std::clamp(mix, -1.0, 1.0);
    profile = ((1.0 - a) * (1.0 - au) + a * std::sqrt(1.0 - u * u)) * (1.0 + w_.perturbation * depth);
  }
  return w_.depth_m * taper * profile;
}

double WoundShape::TopHeight(double x, double z) const {
  double r = 0.0;
  for (const auto& m : roughness_) r += m.amplitude * std::sin(m.kx * x + m.kz * z + m.phase);
  return -WoundDepth(x, z) + r;
}

}  // namespace octsuture::sim
