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
  auto f = [&](double t) {
    return ((a + t * d).cwiseAbs() - box.half_size_m).cwiseMax(0.0).squaredNorm();
  };
  // golden-section search of the convex f on [0, 1]
  constexpr double kInvPhi = 0.6180339887498949;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  while (hi - lo > 1e-12) {
    if (f1 == 0.0) return 0.0;
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kInvPhi * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kInvPhi * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::sqrt(std::min({f(0.0), f(1.0), f1, f2}));
}

double Clearance(const Capsule& c1, const Capsule& c2) {
  return SegmentSegmentDistance(c1.a, c1.b, c2.a, c2.b) - c1.radius_m - c2.radius_m;
}

double Clearance(const Capsule& c, const Box& box) {
  return SegmentBoxDistance(c.a, c.b, box) - c.radius_m;
}

}  // namespace octsuture
