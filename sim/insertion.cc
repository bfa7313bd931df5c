#include "sim/insertion.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include "octsuture/kinematics/ik.h"

namespace octsuture::sim {

Pose StitchPose_TN(const Eigen::Vector3d& p_TC, double r, double phi) {
  // at φ = 0: x_N = −y_T (down), y_N = −x_T (toward the centre), z_N = −z_T
  Eigen::Matrix3d R0;
  R0.col(0) = -Eigen::Vector3d::UnitY();
  R0.col(1) = -Eigen::Vector3d::UnitX();
  R0.col(2) = -Eigen::Vector3d::UnitZ();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(phi, -Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Pose X = Pose::Identity();
  X.linear() = turn * R0;
  X.translation() = p_TC + turn * Eigen::Vector3d(r, 0.0, 0.0);
  return X;
}

Scenario StitchScenario(const Scenario& base, int i) {
  Scenario s = base;
  s.seed = base.seed * 1000003ULL + static_cast<std::uint64_t>(i);
  return s;
}

Scenario RandomStitchScenario(const Scenario& base, int i) {
  Scenario s = StitchScenario(base, i);
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const char* shapes[] = {"v", "u", "notch", "random"};
  s.wound.shape = shapes[static_cast<int>(u(rng) * 4) % 4];
  s.wound.width_m = 2.5e-3 + u(rng) * (5.1e-3 - 2.5e-3);
  s.wound.depth_m = 1.2e-3 + u(rng) * (3.1e-3 - 1.2e-3);
  const double tilt = 9.0 * std::numbers::pi / 180.0;
  s.scene.tissue_block.rpy_rad.x() = tilt * (2.0 * u(rng) - 1.0);
  s.scene.tissue_block.rpy_rad.y() = tilt * (2.0 * u(rng) - 1.0);
  return s;
}

InsertionResult RunInsertion(World& world, const InsertionOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  InsertionResult res;
  const Scenario& s = world.scenario();
  const Workcell& w = world.workcell();
  const TrialTruth& truth = world.truth();
  const Tissue& tissue = world.tissue();
  const NeedleGeometry& g = s.needle;
  const double r = g.radius_m();
  // The stitch frame S: the OCT's axes (x across, y up = −y_O, z = −z_O, as
  // T's when the tissue is not tilted), its origin on the unwounded surface
  // level above the wound's deepest point in the stitch plane z_T = 0.  The
  // needle turns about S's z axis, in the B-scan plane, as the paper's planner.
  const WoundShape& wound = tissue.wound();
  const double cx = wound.CentreX(0.0), depth = wound.WoundDepth(cx, 0.0);
  const Pose X_WT = tissue.X_WT();
  Pose X_TS = Pose::Identity();
  {
    const Eigen::Matrix3d R_WO = truth.X_WO.linear();
    Eigen::Matrix3d R_WS;
    R_WS.col(0) = R_WO.col(0);
    R_WS.col(1) = -R_WO.col(1);
    R_WS.col(2) = -R_WO.col(2);
    X_TS.linear() = X_WT.linear().transpose() * R_WS;
    X_TS.translation() = Eigen::Vector3d(cx, 0.0, 0.0);
  }
  CollisionOptions copt = w.collision;
  copt.allow_needle_in_tissue = true;
  const CollisionChecker stitch_checker = w.MakeChecker(truth.X_EN, copt);
  const double dphi = 0.5 * std::numbers::pi / 180.0;
  std::vector<JointVector> stitch;
  // a deep wound may bring the driver's jaws down to the tissue before the
  // tip is out: then the stitch is made shallower, in steps of 10 % of the depth
  for (double fraction = opt.depth_fraction; fraction > 0.25 && stitch.empty(); fraction -= 0.1) {
    const Eigen::Vector3d p_SC(0.0, r - fraction * depth, 0.0);
    auto pose_TN = [&](double phi) { return X_TS * StitchPose_TN(p_SC, r, phi); };
    // the tip 0.3 mm above the unwounded surface on the far side
    double exit_angle = std::numbers::pi / 2;
    while (exit_angle < std::numbers::pi && (pose_TN(exit_angle) * g.p_NTip()).y() < 0.3e-3) exit_angle += 0.005;
    JointVector q = s.robot.q_home_rad;
    std::vector<JointVector> path;
    bool feasible = true;
    for (double phi = opt.start_angle_rad; phi <= exit_angle + s.planning.path.overturn_rad + 1e-12; phi += dphi) {
      // IK of each milestone on the true grasp and scanner (this script may read the truth)
      const IkSummary ik = SolveIk(w.robot, w.tool_link, truth.X_EN, X_WT * pose_TN(phi), q, &q, s.ik);
      const bool clear = ik.converged && !stitch_checker.Check(q).collision;
      if (!clear && phi <= exit_angle) {
        feasible = false;
        res.message = "no collision-free stitch: " + (ik.converged ? std::string("the driver reaches the tissue")
                                                                     : "milestone unreachable: " + ik.message);
        break;
      }
      if (!clear) break;  // turn on past the exit only while the driver stays clear
      path.push_back(q);
      res.end_angle_rad = phi;
    }
    if (feasible && res.end_angle_rad < exit_angle + s.planning.path.min_past_exit_rad - 1e-9) {
      feasible = false;
      res.message = "no collision-free stitch: the driver reaches the tissue before the tip is past the exit";
    }
    if (!feasible) continue;
    stitch = std::move(path);
    res.depth_fraction = fraction;
    res.p_TC = X_TS * p_SC;
    const double yc = r - fraction * depth;  // the circle's centre above the level
    res.rim_clearance_m = std::abs(yc) < r ? std::sqrt(r * r - yc * yc) - wound.HalfWidth(0.0) : NAN;
  }
  if (stitch.empty()) return res;
  SimArm& arm = world.arm();
  JointTrajectory tr;
  const double dt = dphi / s.planning.path.angular_speed_rad_s;
  for (size_t i = 0; i < stitch.size(); ++i) {
    tr.t_s.push_back(dt * static_cast<double>(i));
    tr.q_rad.push_back(stitch[i]);
  }
  try {
    arm.Execute({{0.0, 2.0}, {arm.JointPositions(), stitch.front()}});
    tr.q_rad.front() = arm.JointPositions();
    arm.Execute(tr);
  } catch (const std::exception& e) {
    res.message = e.what();
    return res;
  }
  world.ReleaseNeedle();
  res.account = world.stitch();
  res.ok = res.account.OneTrack();
  if (!res.ok) res.message = "not one track: " + res.account.Describe();
  res.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace octsuture::sim
