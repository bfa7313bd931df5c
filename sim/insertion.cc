#include "sim/insertion.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <random>
#include <sstream>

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
  const NeedleGeometry& g = truth.needle;  // the true needle, as the scripted stitch is made from the truth
  const double r = g.radius_m();
  // The stitch frame S: in the B-scan plane (z = −z_O), x along the
  // unwounded surface's line in that plane, y up from it (as T's when the
  // tissue is not tilted; levelled, as the paper's planner levels the
  // B-scan), its origin on the unwounded surface level above the wound's
  // deepest point in the stitch plane z_T = 0.  The needle turns about S's z
  // axis, in the B-scan plane.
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
    // turned about z_S onto the surface's line: the surface normal y_T, in S,
    // crossed with z_S
    const Eigen::Vector3d n_S = X_TS.linear().transpose() * Eigen::Vector3d::UnitY();
    const double level = std::atan2(-n_S.x(), n_S.y());
    X_TS.linear() = X_TS.linear() * Eigen::AngleAxisd(level, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    X_TS.translation() = Eigen::Vector3d(cx, 0.0, 0.0);
  }
  CollisionOptions copt = w.collision;
  copt.allow_needle_in_tissue = true;
  const CollisionChecker stitch_checker = w.MakeChecker(truth.X_EN, copt);
  const double dphi = 0.5 * std::numbers::pi / 180.0;
  std::vector<JointVector> stitch;
  // where the stitch circle goes under the rest surface, outside the rim on
  // each side (the right bite from +x, the left exit from −x; < 0: inside)
  auto rim_clearance = [&](const Eigen::Vector3d& p_SC) {
    const Eigen::Vector3d c_T = X_TS * p_SC, u_T = X_TS.linear() * Eigen::Vector3d::UnitX(),
                          v_T = X_TS.linear() * Eigen::Vector3d::UnitY();
    const double r_tip = std::hypot(r, g.tip_length_m);  // the tip's path, which cuts the holes
    double out[2] = {NAN, NAN};
    for (int side = 0; side < 2; ++side) {
      const double sgn = side == 0 ? 1.0 : -1.0;
      // from the circle's side, level with the centre, down toward its bottom
      for (double a = 0.0; a <= 0.5 * std::numbers::pi; a += 1e-4) {
        const Eigen::Vector3d p = c_T + r_tip * (sgn * std::cos(a) * u_T - std::sin(a) * v_T);
        if (p.y() < wound.TopHeight(p.x(), p.z())) {
          out[side] = sgn * (p.x() - wound.CentreX(p.z())) - wound.HalfWidth(p.z());
          break;
        }
      }
    }
    return std::min(out[0], out[1]);
  };
  // as the planned stitch: a deep wound may bring the driver's jaws down to
  // the tissue before the tip is out, and a stitch may come out through the
  // surface too near a rim (planning.plan.rim_margin_widths needle widths):
  // then shallower, in steps of 10 % of the depth, down to the planner's
  // minimum (planning.plan.min_depth_fraction); none: no stitch
  const double rim_margin = opt.planner_limits ? s.planning.plan.rim_margin_widths * g.width_m : -INFINITY;
  const double min_fraction = opt.planner_limits ? s.planning.plan.min_depth_fraction : 0.3;
  for (double fraction = opt.depth_fraction; fraction > min_fraction - 1e-9 && stitch.empty(); fraction -= 0.1) {
    const Eigen::Vector3d p_SC(0.0, r - fraction * depth, 0.0);
    const double rc = rim_clearance(p_SC);
    if (opt.planner_limits && !(rc >= rim_margin)) {
      std::ostringstream m;
      m << "no stitch: at " << std::lround(100.0 * fraction) << " % depth the circle goes into the surface "
        << std::fixed << std::setprecision(3) << rc * 1e3 << " mm outside a rim (" << rim_margin * 1e3 << " mm needed)";
      res.message = m.str();
      continue;
    }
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
    res.rim_clearance_m = rc;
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
