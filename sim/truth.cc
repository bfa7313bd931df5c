#include "sim/truth.h"

#include <cmath>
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
  t.needle = s.needle;
  if (s.errors.needle_manufacture) {
    std::mt19937_64 nr(s.seed ^ 0x6e6565646c65ULL);
    const double radius = s.needle.radius_m() * (1.0 + s.needle_manufacture.radius_fraction * u(nr));
    t.needle.arc_length_m = s.needle.arc_length_m * (1.0 + s.needle_manufacture.arc_length_fraction * u(nr));
    t.needle.set_radius_m = radius;
  }
  if (s.errors.tissue_settling) {
    std::mt19937_64 sr(s.seed ^ 0x736574746c65ULL);
    const double sink = s.tissue.settling.sink_m * 0.5 * (1.0 + u(sr));
    const double sx = s.tissue.settling.shift_m * u(sr), sz = s.tissue.settling.shift_m * u(sr);
    t.tissue_settle_T = Eigen::Vector3d(sx, -sink, sz);
  }
  t.group_index = s.tissue.material == "porcine_skin" ? s.materials.porcine_skin.group_index : s.materials.phantom.group_index;
  if (s.errors.group_index) {
    std::mt19937_64 gr(s.seed ^ 0x67696e646578ULL);
    t.group_index += s.materials.group_index_error * u(gr);
  }
  t.X_EN = w.X_ED * GraspToX_DN(t.needle, t.grasp);
  const Eigen::Vector3d dp(u(rng), u(rng), u(rng));
  Eigen::Vector3d axis(gauss(rng), gauss(rng), gauss(rng));
  axis.normalize();
  const double angle = s.oct.placement_error.angle_rad * std::abs(u(rng));
  Pose error = Pose::Identity();
  error.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  error.translation() = s.oct.placement_error.position_m * dp;
  t.X_WO = w.X_WO * error;  // the error expressed in the nominal O frame
  if (s.errors.robot_accuracy) {
    std::mt19937_64 kr(s.seed ^ 0x6b696e656d617469ULL);
    const Scenario::Robot::Accuracy& a = s.robot.accuracy;
    KinematicErrors& k = t.kinematics;
    const size_t n = static_cast<size_t>(w.robot.num_joints());
    k.origin_shift_m.assign(n, Eigen::Vector3d::Zero());
    k.zero_offset_rad.assign(n, 0.0);
    k.axis_tilt_rad.assign(n, Eigen::Vector3d::Zero());
    for (const Link& l : w.robot.links()) {  // (parents first: the joints in chain order)
      if (l.joint < 0) continue;
      const size_t j = static_cast<size_t>(l.joint);
      k.origin_shift_m[j] = a.origin_shift_m * Eigen::Vector3d(u(kr), u(kr), u(kr));
      k.zero_offset_rad[j] = a.zero_offset_rad * u(kr);
      // a uniform direction perpendicular to the axis
      const Eigen::Vector3d& z = l.axis_J;
      const Eigen::Vector3d e1 = z.unitOrthogonal(), e2 = z.cross(e1);
      const double phi = M_PI * u(kr);
      k.axis_tilt_rad[j] = a.axis_tilt_rad * std::abs(u(kr)) * (std::cos(phi) * e1 + std::sin(phi) * e2);
    }
  }
  return t;
}

}  // namespace octsuture::sim
