#include "octsuture/kinematics/collision.h"

#include <algorithm>
#include <cmath>

namespace octsuture {

double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                              const Eigen::Vector3d& q1, double* s_out, double* t_out) {
  constexpr double kEps = 1e-30;
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s, t;
  if (a <= kEps && e <= kEps) {
    s = t = 0.0;
  } else if (a <= kEps) {
    s = 0.0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      t = 0.0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  if (s_out) *s_out = s;
  if (t_out) *t_out = t;
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

double PointBoxDistance(const Eigen::Vector3d& p_W, const Box& box) {
  const Eigen::Vector3d p_B = box.X_WB.inverse() * p_W;
  const Eigen::Vector3d outside = (p_B.cwiseAbs() - box.half_size_m).cwiseMax(0.0);
  return outside.norm();
}

double SegmentBoxDistance(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, const Box& box) {
  const Pose X_BW = box.X_WB.inverse();
  const Eigen::Vector3d a = X_BW * a_W, d = X_BW * b_W - a;
  const Eigen::Vector3d& h = box.half_size_m;
  // The squared distance of a + t d from the box, Σ_i max(|a_i + t d_i| − h_i, 0)²,
  // is a quadratic in t between the parameters where a coordinate crosses a
  // face's plane (at most six in (0, 1)): minimised exactly on each piece.
  double ts[8];
  int n = 0;
  ts[n++] = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) continue;
    for (double face : {-h[i], h[i]}) {
      const double t = (face - a[i]) / d[i];
      if (t > 0.0 && t < 1.0) ts[n++] = t;
    }
  }
  ts[n++] = 1.0;
  for (int k = 2; k < n; ++k)  // (insertion sort: at most eight)
    for (int j = k; j > 1 && ts[j] < ts[j - 1]; --j) std::swap(ts[j], ts[j - 1]);
  auto f = [&](double t) { return ((a + t * d).cwiseAbs() - h).cwiseMax(0.0).squaredNorm(); };
  double best = f(0.0);
  for (int k = 0; k + 1 < n && best > 0.0; ++k) {
    const double lo = ts[k], hi = ts[k + 1];
    if (hi <= lo) continue;
    // on this piece each coordinate stays below −h_i, inside, or above h_i:
    // f(t) = Σ_outside (a_i + t d_i − c_i)², c_i the face it is beyond
    const double mid = 0.5 * (lo + hi);
    double A = 0.0, B = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double x = a[i] + mid * d[i];
      if (std::abs(x) <= h[i]) continue;
      const double c = x > 0.0 ? h[i] : -h[i];
      A += d[i] * d[i], B += d[i] * (a[i] - c);
    }
    const double t = A > 0.0 ? std::clamp(-B / A, lo, hi) : lo;
    best = std::min({best, f(t), f(hi)});
  }
  return std::sqrt(best);
}

double Clearance(const Capsule& c1, const Capsule& c2) {
  return SegmentSegmentDistance(c1.a, c1.b, c2.a, c2.b) - c1.radius_m - c2.radius_m;
}

double Clearance(const Capsule& c, const Box& box) {
  return SegmentBoxDistance(c.a, c.b, box) - c.radius_m;
}

}  // namespace octsuture
