#include "sim/needle_load.h"

#include <cmath>
#include <numbers>

namespace octsuture::sim {

double NeedleCompliance(const NeedleGeometry& g, double E, double lever_m) {
  const double d = g.width_m;
  const double I = std::numbers::pi * d * d * d * d / 64.0;
  return lever_m / (3.0 * E * I);
}

NeedleLoadStep NeedleUnderLoad(const NeedleGeometry& g, double E, double grip_n_m, const Eigen::Vector3d& grasped_W,
                               const Eigen::Vector3d& wire_W, const Eigen::Vector3d& pivot_W,
                               const Eigen::Vector3d& tip_W, const Eigen::Vector3d& F_W) {
  NeedleLoadStep out;
  const Eigen::Vector3d lever = tip_W - grasped_W;
  const double c = NeedleCompliance(g, E, lever.norm());
  const Eigen::Vector3d x = wire_W.normalized();
  Eigen::Vector3d M = lever.cross(F_W);
  M -= M.dot(x) * x;  // (no torsion)
  out.bend_W = c * M;
  const Eigen::Vector3d y = pivot_W.normalized();
  const double about_pivot = M.dot(y);
  if (std::abs(about_pivot) > grip_n_m) out.slip_rad = c * (about_pivot - std::copysign(grip_n_m, about_pivot));
  return out;
}

}  // namespace octsuture::sim
