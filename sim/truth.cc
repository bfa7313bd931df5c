#include "sim/truth.h"

#include <random>

namespace octsuture::sim {

TrialTruth SampleTruth(const Scenario& s, const Workcell& w) {
  std::mt19937_64 rng(s.seed ^ 0x51ed270b27a1f5e3ULL);  // a stream of its own
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> gauss;
  TrialTruth t;
  t.grasp = s.grasp.nominal;
  if (s.errors.grasp) {
    t.grasp.arc_position_m += s.grasp.error.arc_position_m * u(rng);
    t.grasp.tilt_rad += s.grasp.error.tilt_rad * u(rng);
    t.grasp.twist_rad += s.grasp.error.twist_rad * u(rng);
  }
  t.X_EN = w.X_ED * GraspToX_DN(s.needle, t.grasp);
  const Eigen::Vector3d dp(u(rng), u(rng), u(rng));
  Eigen::Vector3d axis(gauss(rng), gauss(rng), gauss(rng));
  axis.normalize();
  const double angle = s.oct.placement_error.angle_rad * std::abs(u(rng));
  Pose error = Pose::Identity();
  error.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  error.translation() = s.oct.placement_error.position_m * dp;
  t.X_WO = w.X_WO * error;  // the error expressed in the nominal O frame
  return t;
}

}  // namespace octsuture::sim
