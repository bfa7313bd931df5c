// The simulated world: its MuJoCo scene agrees with the core, its tissue
// surface is closed and outward, and SimArm moves, refuses and errs as it should.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/scene.h"
#include "sim/sim_arm.h"
#include "sim/tissue.h"
#include "sim/truth.h"
#include "sim/insertion.h"
#include "sim/needle_load.h"
#include "sim/world.h"
#include "sim/wound.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kFkTol_m = 1e-9;
constexpr double kFkTol_rad = 1e-9;

class SimWorld : public ::testing::Test {
 protected:
  Scenario s = [] {
    Scenario x = testing::ExactBench({});  // each source below switched on where a test studies it
    x.tissue.mesh.fine_spacing_m = 0.4e-3;  // a coarse tissue keeps the test fast
    x.errors.robot_accuracy = true;         // the scene's arm off the URDF's
    return x;
  }();
  World world{s, "(defaults)"};
  const Workcell& w = world.workcell();        // the pipeline's belief (the URDF's arm)
  const Workcell& tw = world.true_workcell();  // the scene's arm (with the kinematic errors)
  const TrialTruth& truth = world.truth();
  Tissue& tissue = world.tissue();
  Scene& scene = world.scene();
};

TEST_F(SimWorld, SceneKinematicsAgreeWithTheCore) {
  std::mt19937_64 rng(9);
  for (int t = 0; t < 200; ++t) {
    const JointVector q = testing::RandomConfiguration(w.robot, rng);
    scene.SetJointPositions(q);
    for (const char* link : {"link_3", "tool0", "driver_jaw"}) {
      const Pose X_core = tw.robot.FramePose(q, tw.robot.LinkIndex(link));
      EXPECT_LT(TranslationError(scene.BodyPose(link), X_core), kFkTol_m) << link;
      EXPECT_LT(RotationError(scene.BodyPose(link), X_core), kFkTol_rad) << link;
    }
    const Pose X_WN = tw.robot.FramePose(q, tw.tool_link) * truth.X_EN;
    EXPECT_LT(TranslationError(scene.BodyPose("needle"), X_WN), kFkTol_m);
  }
}

// The true arm's flange off the URDF's by what its drawn errors predict to
// first order: per joint j, the origin shift carried to the flange (turned
// into W by the parent's rotation), and the zero offset and the axis tilt as
// small rotations δ_j a_j and τ_j about joint j's place, moving the flange
// by (δ_j a_j + τ_j-part) × (p_E − p_j).  Off, the two arms are one.
TEST_F(SimWorld, TheTrueArmIsTheUrdfsOffByItsKinematicErrors) {
  ASSERT_EQ(truth.kinematics.zero_offset_rad.size(), 6u);
  std::mt19937_64 rng(10);
  std::vector<double> off_m, off_rad;
  for (int t = 0; t < 200; ++t) {
    const JointVector q = testing::RandomConfiguration(w.robot, rng);
    const Pose nominal = w.robot.FramePose(q, w.tool_link), actual = tw.robot.FramePose(q, tw.tool_link);
    // first order: each joint's error as a small motion of the chain beyond it
    std::vector<Pose> X_WL;
    w.robot.LinkPoses(q, &X_WL);
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    for (int l = 0; l < w.robot.num_links(); ++l) {
      const Link& link = w.robot.link(l);
      if (link.joint < 0) continue;
      const int j = link.joint;
      const Pose X_WJ = X_WL[link.parent] * link.X_PJ;  // joint frame at the joint's zero (W)
      const Eigen::Vector3d a_W = X_WJ.linear() * link.axis_J;
      // the tilt τ turns the axis; the link's turn by q about a' instead of a
      // is, to first order, the rotation (I − R(q)) τ-part: R(a', q) R(a, q)ᵀ ≈ I + [(I − R) τ]×
      const Eigen::Matrix3d Rq = Eigen::AngleAxisd(q[j], link.axis_J).toRotationMatrix();
      const Eigen::Vector3d w_tilt = X_WJ.linear() * ((Eigen::Matrix3d::Identity() - Rq) * truth.kinematics.axis_tilt_rad[j]);
      const Eigen::Vector3d rot = truth.kinematics.zero_offset_rad[j] * a_W + w_tilt;
      dp += X_WL[link.parent].linear() * truth.kinematics.origin_shift_m[j] + rot.cross(nominal.translation() - X_WJ.translation());
    }
    const Eigen::Vector3d actual_dp = actual.translation() - nominal.translation();
    EXPECT_LT((actual_dp - dp).norm(), 0.02 * actual_dp.norm() + 1e-7) << "configuration " << t;  // second-order terms
    off_m.push_back(actual_dp.norm());
    off_rad.push_back(RotationError(actual, nominal));
  }
  std::sort(off_m.begin(), off_m.end());
  std::sort(off_rad.begin(), off_rad.end());
  std::cout << "flange error over 200 configurations: position median " << off_m[100] * 1e3 << " mm, max "
            << off_m.back() * 1e3 << " mm; rotation median " << off_rad[100] * 1e3 << " mrad, max "
            << off_rad.back() * 1e3 << " mrad\n";
  // switched off, the true arm is the URDF's
  Scenario exact = s;
  exact.errors.robot_accuracy = false;
  EXPECT_TRUE(SampleTruth(exact, w).kinematics.zero_offset_rad.empty());
}

TEST_F(SimWorld, TruthFollowsTheErrorSwitches) {
  // with the grasp error switched off the needle sits at the nominal grasp
  Scenario exact = s;
  exact.errors.grasp = false;
  const TrialTruth t = SampleTruth(exact, w);
  EXPECT_LT(TranslationError(t.X_EN, w.X_EN_nominal), 1e-15);
  // with it on, within the configured bounds: position along the body, tilt
  EXPECT_LE(std::abs(truth.grasp.arc_position_m - s.grasp.nominal.arc_position_m), s.grasp.error.arc_position_m);
  EXPECT_LE(std::abs(truth.grasp.tilt_rad), s.grasp.error.tilt_rad);
  EXPECT_LE(TranslationError(truth.X_WO, w.X_WO), std::sqrt(3.0) * s.oct.placement_error.position_m + 1e-12);
  EXPECT_LE(RotationError(truth.X_WO, w.X_WO), s.oct.placement_error.angle_rad + 1e-12);
}

TEST_F(SimWorld, TissueSurfaceIsClosedAndOutward) {
  // divergence theorem: the boundary's signed volume equals the solid's
  double boundary = 0.0;
  for (const auto& f : tissue.BoundaryTriangles()) {
    const auto& a = tissue.grid().X_T[f[0]];
    const auto& b = tissue.grid().X_T[f[1]];
    const auto& c = tissue.grid().X_T[f[2]];
    boundary += a.dot(b.cross(c)) / 6.0;
  }
  // the solid: block minus the wound, integrated over the top surface heights
  double solid = 0.0;
  for (const auto& f : tissue.TopTriangles()) {
    const auto& a = tissue.grid().X_T[f[0]];
    const auto& b = tissue.grid().X_T[f[1]];
    const auto& c = tissue.grid().X_T[f[2]];
    const double area = 0.5 * std::abs((b - a).cross(c - a).y());
    solid += area * ((a.y() + b.y() + c.y()) / 3.0 + tissue.size_T().y());
  }
  EXPECT_NEAR(boundary, solid, 1e-9 * solid);
  EXPECT_GT(boundary, 0.0);
  for (const auto& f : tissue.TopTriangles()) {
    const auto& a = tissue.grid().X_T[f[0]];
    EXPECT_GT((tissue.grid().X_T[f[1]] - a).cross(tissue.grid().X_T[f[2]] - a).y(), 0.0);
  }
}

JointTrajectory Move(const JointVector& from, const JointVector& to, double T) {
  return {{0.0, T}, {from, to}};
}

TEST_F(SimWorld, SimArmFollowsAndSettles) {
  SimArmOptions opt;
  opt.repeatability_m = 0.0;
  SimArm arm(&scene, tw.robot, nullptr, opt);
  JointVector target = s.robot.q_home_rad;
  target[0] -= 0.2;
  target[4] += 0.1;
  arm.Execute(Move(arm.JointPositions(), target, 0.5));
  EXPECT_LT((arm.JointPositions() - target).cwiseAbs().maxCoeff(), 1e-6);
  const Pose X_true = scene.BodyPose("tool0");
  EXPECT_LT(TranslationError(X_true, tw.robot.FramePose(target, tw.tool_link)), 1e-6);
}

// A joint ramp at v: with the latency L and the low-pass τ the encoders lag
// the commanded path by v (L + τ) more than without (the servo's own
// tracking aside); the move still ends at its last knot.
TEST_F(SimWorld, SimArmFollowsItsPathLateByTheLatencyAndTheFilter) {
  const double v = 0.1, T = 2.0, L = 0.02, tau = 0.01, probe_s = 1.0;
  auto lag_at_probe = [&](double latency, double filter) {
    scene.SetJointPositions(s.robot.q_home_rad);
    SimArmOptions opt;
    opt.repeatability_m = 0.0;
    opt.latency_s = latency;
    opt.filter_time_s = filter;
    SimArm arm(&scene, tw.robot, nullptr, opt);
    const JointVector start = arm.JointPositions();
    JointVector target = start;
    target[0] += v * T;
    double lag = NAN, t0 = NAN;  // (the callback's time is the scene's, from before this move)
    arm.SetStepCallback([&](double t) {
      if (std::isnan(t0)) t0 = t - scene.model()->opt.timestep;
      if (std::isnan(lag) && t - t0 >= probe_s - 1e-12) lag = (start[0] + v * (t - t0)) - arm.JointPositions()[0];
    });
    arm.Execute(Move(start, target, T));
    EXPECT_LT((arm.JointPositions() - target).cwiseAbs().maxCoeff(), 1e-6) << "latency " << latency;
    return lag;
  };
  const double base = lag_at_probe(0.0, 0.0), late = lag_at_probe(L, tau);
  EXPECT_NEAR(late - base, v * (L + tau), 0.02 * v * (L + tau)) << "base lag " << base;
}

TEST_F(SimWorld, SimArmCarriesItsRepeatabilityUnseen) {
  SimArmOptions opt;
  opt.repeatability_m = 10e-6;
  SimArm arm(&scene, tw.robot, nullptr, opt);
  JointVector target = s.robot.q_home_rad;
  target[1] += 0.05;
  arm.Execute(Move(arm.JointPositions(), target, 0.3));
  // the encoders read the target; the flange is off by up to the repeatability
  EXPECT_LT((arm.JointPositions() - target).cwiseAbs().maxCoeff(), 1e-6);
  const double off = TranslationError(scene.BodyPose("tool0"), tw.robot.FramePose(target, tw.tool_link));
  EXPECT_GT(off, 0.0);
  EXPECT_LT(off, 10e-6 * 1.05);  // first order in the small joint offset
}

TEST_F(SimWorld, SimArmRefusesWhatTheCoreWouldRefuse) {
  const CollisionChecker checker = w.MakeChecker(truth.X_EN);
  SimArm arm(&scene, w.robot, &checker, {});
  const JointVector here = arm.JointPositions();
  JointVector beyond = here;
  beyond[2] = 1.5;  // joint 3 above +70°
  try {
    arm.Execute(Move(here, beyond, 2.0));
    ADD_FAILURE() << "no refusal";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("joint_3"), std::string::npos) << e.what();
  }
  JointVector far = here;
  far[0] -= 1.0;
  try {
    arm.Execute(Move(here, far, 0.05));  // 20 rad/s
    ADD_FAILURE() << "no refusal";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("above its limit"), std::string::npos) << e.what();
  }
  // straight down into the tissue: the needle would collide
  Pose X_ON = w.NominalX_ON(s);
  X_ON.translation().y() = 4e-3;
  JointVector into;
  ASSERT_TRUE(SolveIk(w.robot, w.tool_link, truth.X_EN, truth.X_WO * X_ON, here, &into, s.ik).converged);
  try {
    arm.Execute(Move(here, into, 1.0));
    ADD_FAILURE() << "no refusal";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("collides"), std::string::npos) << e.what();
  }
  // nothing moved
  EXPECT_LT((arm.JointPositions() - here).cwiseAbs().maxCoeff(), 1e-9);
}

TEST_F(SimWorld, TheWorldChecksTheArmAgainstTheScannerHeadWhereItStandsAndForContactAlone) {
  auto head = [](const Workcell& c) {
    for (const Obstacle& ob : c.obstacles)
      if (ob.name == "scanner_head") return ob.box.X_WB;
    ADD_FAILURE() << "no scanner_head";
    return Pose::Identity();
  };
  // the scanner stands off its nominal place (the placement error): the
  // pipeline's head is at the nominal place, the world's where it stands
  ASSERT_GT((truth.X_WO.translation() - w.X_WO.translation()).norm(), 1e-4);
  EXPECT_TRUE(head(w).isApprox(w.X_WO * w.head_O.X_WB, 1e-12));
  EXPECT_TRUE(head(tw).isApprox(truth.X_WO * tw.head_O.X_WB, 1e-12));
  // the planner's margin for the arm's accuracy is the pipeline's, not the world's
  Scenario padded = s;
  padded.collision.arm_padding_m = 1e-3;
  const World other(padded, "(test)");
  EXPECT_EQ(other.workcell().collision.arm_padding_m, 1e-3);
  EXPECT_EQ(other.true_workcell().collision.arm_padding_m, 0.0);
}

TEST_F(SimWorld, OpenJawsLeaveTheNeedleWhereItIsAndCloseOnItWhereTheyAre) {
  // the world's own arm (its repeatability on), moved with the jaws open
  SimArm& arm = world.arm();
  const Pose X_WN0 = scene.BodyPose("needle");
  world.OpenJaws();
  JointVector to = arm.JointPositions();
  to[5] += 0.02;  // the flange turns about the last joint by 1.1°
  to[4] -= 0.01;
  arm.Execute(Move(arm.JointPositions(), to, 0.3));
  const Pose X_WN1 = scene.BodyPose("needle");
  EXPECT_LT(TranslationError(X_WN1, X_WN0), kFkTol_m);
  // (held through each physics step from the pose the jaws had after the
  // last one: the last settling step turns it by nrad)
  EXPECT_LT(RotationError(X_WN1, X_WN0), 1e-7);
  world.CloseJaws();
  // the new grasp is where the needle sits in the moved jaws
  const Pose X_EN = world.true_X_EN();
  EXPECT_GT(TranslationError(X_EN, truth.X_EN), 1e-4);
  EXPECT_LT(TranslationError(scene.BodyPose("tool0") * X_EN, X_WN0), kFkTol_m);
  EXPECT_EQ(world.stitch().regrasps, 1);
  // closed, the needle moves with the jaws again
  JointVector back = arm.JointPositions();
  back[5] -= 0.02;
  arm.Execute(Move(arm.JointPositions(), back, 0.3));
  EXPECT_GT(TranslationError(scene.BodyPose("needle"), X_WN0), 50e-6);
  EXPECT_LT(TranslationError(scene.BodyPose("needle"), scene.BodyPose("tool0") * X_EN), kFkTol_m);
}

// errors.needle_manufacture: the scene's needle is the model made to the
// drawn radius and length, held by the jaws at the true grasp: the grasped
// point on its centreline lies the chord 2 r' sin(θ/2), θ = p / r', from N's
// origin and the tip's apex at √(c² + L² + 2 c L cos(θ/2)) from it
TEST(SimWorldNeedle, TheTrueNeedleIsTheModelMadeToItsDrawnRadiusAndLength) {
  Scenario s = testing::ExactBench({});
  s.tissue.mesh.fine_spacing_m = 0.4e-3;
  s.errors.needle_manufacture = true;
  constexpr double kDistanceTol_m = 1e-9;
  World world(s, "(test)");
  const NeedleGeometry& model = s.needle;
  const NeedleGeometry& g = world.truth().needle;
  const double r = g.radius_m(), p = world.truth().grasp.arc_position_m, L = g.tip_length_m;
  EXPECT_LE(std::abs(r / model.radius_m() - 1.0), s.needle_manufacture.radius_fraction);
  EXPECT_LE(std::abs(g.arc_length_m / model.arc_length_m - 1.0), s.needle_manufacture.arc_length_fraction);
  EXPECT_GT(std::abs(r / model.radius_m() - 1.0), 1e-4);  // drawn, not the model's
  EXPECT_NE(r, g.arc_length_m / std::numbers::pi);          // and no longer a half circle
  Scene& scene = world.scene();
  const Eigen::Vector3d grasped_W = scene.HolderPose() * world.workcell().X_ED.translation();
  const Pose X_WN = scene.BodyPose("needle");
  const mjModel* m = scene.model();
  const int site = mj_name2id(m, mjOBJ_SITE, "needle_tip");
  ASSERT_GE(site, 0);
  const Eigen::Vector3d apex_W(scene.data()->site_xpos[3 * site], scene.data()->site_xpos[3 * site + 1],
                               scene.data()->site_xpos[3 * site + 2]);
  const double theta = p / r, chord = 2.0 * r * std::sin(0.5 * theta);
  EXPECT_NEAR((X_WN.translation() - grasped_W).norm(), chord, kDistanceTol_m);
  EXPECT_NEAR((apex_W - grasped_W).norm(), std::sqrt(chord * chord + L * L + 2.0 * chord * L * std::cos(0.5 * theta)),
              kDistanceTol_m);
  // the model's needle would put the apex elsewhere: the error is seen
  const double r0 = model.radius_m(), th0 = p / r0, c0 = 2.0 * r0 * std::sin(0.5 * th0);
  EXPECT_GT(std::abs((apex_W - grasped_W).norm() - std::sqrt(c0 * c0 + L * L + 2.0 * c0 * L * std::cos(0.5 * th0))), 1e-6);
}

// errors.tissue_settling: the block stays where it was placed (and scanned)
// until the needle first comes near it, then sits moved by the drawn
// settling; a flat surface's depth under a beam changes by n·Δp / n·d
TEST(SimWorldTissue, TheBlockSettlesByItsDrawnMoveWhenTheNeedleFirstComesNearIt) {
  Scenario s = testing::ExactBench({});
  s.tissue.mesh.fine_spacing_m = 0.4e-3;
  s.tissue.roughness_rms_m = 0.0;  // a flat top beside the wound
  s.errors.tissue_settling = true;
  s.errors.repeatability = false;
  constexpr double kPoseTol = 1e-12, kDelayTol_m = 1e-9;
  World world(s, "(test)");
  const TrialTruth& truth = world.truth();
  const Eigen::Vector3d settle = truth.tissue_settle_T;
  EXPECT_LE(settle.y(), 0.0);
  EXPECT_GE(settle.y(), -s.tissue.settling.sink_m);
  EXPECT_LE(std::abs(settle.x()), s.tissue.settling.shift_m);
  EXPECT_LE(std::abs(settle.z()), s.tissue.settling.shift_m);
  EXPECT_GT(settle.norm(), 1e-7);
  const Pose placed = world.tissue().X_WT();
  EXPECT_LT((placed.matrix() - world.placed_X_WT().matrix()).cwiseAbs().maxCoeff(), kPoseTol);
  // a beam on the flat, far from the wound and the needle's plane
  const Eigen::Vector2d lat(0.9 * s.oct.field_of_view_m.x(), 0.15 * s.oct.field_of_view_m.z());
  SimOctScanner& scanner = world.scanner();
  scanner.Refresh();
  const BeamEvents before = scanner.Trace(lat);
  ASSERT_GT(before.surface_delay_m, 0.0);
  ASSERT_FALSE(before.shadowed_by_metal);
  // a move away from the tissue changes nothing
  SimArm& arm = world.arm();
  const Workcell& w = world.workcell();
  auto move_needle_by = [&](const Eigen::Vector3d& dp_W) {
    const Pose X_WN = world.scene().BodyPose("needle");
    Pose target = X_WN;
    target.translation() += dp_W;
    JointVector q;
    const IkSummary ik = SolveIk(world.true_workcell().robot, w.tool_link, truth.X_EN, target, arm.JointPositions(), &q, s.ik);
    ASSERT_TRUE(ik.converged) << ik.message;
    arm.Execute(Move(arm.JointPositions(), q, 0.5));
  };
  move_needle_by(Eigen::Vector3d(0.0, 0.0, 0.5e-3));
  EXPECT_FALSE(world.tissue_settled());
  EXPECT_LT((world.tissue().X_WT().matrix() - placed.matrix()).cwiseAbs().maxCoeff(), kPoseTol);
  // down to within the coupling's reach of the surface (the tip, about 2.5 mm
  // above it at home, now about 0.5 mm above it)
  move_needle_by(Eigen::Vector3d(0.0, 0.0, -2.5e-3));
  EXPECT_EQ(world.stitch().crossings.size(), 0u);
  EXPECT_TRUE(world.tissue_settled());
  Pose expected = placed;
  expected.translation() += placed.linear() * settle;
  EXPECT_LT((world.tissue().X_WT().matrix() - expected.matrix()).cwiseAbs().maxCoeff(), kPoseTol);
  scanner.Refresh();
  const BeamEvents after = scanner.Trace(lat);
  ASSERT_FALSE(after.shadowed_by_metal);
  const Pose X_OT = truth.X_WO.inverse() * placed;
  const Eigen::Vector3d n_O = X_OT.linear() * Eigen::Vector3d::UnitY(), dp_O = X_OT.linear() * settle;
  const double expected_change = n_O.dot(dp_O) / n_O.dot(Eigen::Vector3d::UnitY());
  EXPECT_NEAR(after.surface_delay_m - before.surface_delay_m, expected_change, kDelayTol_m);
}

// errors.wound_variation: a V wound whose centre line wanders by at most
// wound.variation.centre_m and whose width varies by at most
// wound.variation.width_fraction along it, the V's depth profile carried
// with them; off, the shape is the former one to the bit
TEST(WoundShapeVariation, TheWallsFollowTheCentreAndWidthAlongTheWound) {
  Scenario s;
  const WoundShape fixed(s.wound, s.tissue, 7), same(s.wound, s.tissue, 7, false), varied(s.wound, s.tissue, 7, true);
  const auto& v = s.wound.variation;
  double max_shift = 0.0, max_width = 0.0;
  for (double z = -4e-3; z <= 4e-3; z += 0.1e-3) {
    EXPECT_EQ(same.TopHeight(0.3e-3, z), fixed.TopHeight(0.3e-3, z));
    EXPECT_EQ(fixed.CentreX(z), s.wound.offset_m);
    const double c = varied.CentreX(z), hw = varied.HalfWidth(z), hw0 = 0.5 * s.wound.width_m;
    EXPECT_LE(std::abs(c - s.wound.offset_m), v.centre_m + 1e-15);
    EXPECT_LE(std::abs(hw / hw0 - 1.0), v.width_fraction + 1e-12);
    max_shift = std::max(max_shift, std::abs(c - s.wound.offset_m));
    max_width = std::max(max_width, std::abs(hw / hw0 - 1.0));
    // the V about the varied centre and half width (away from the ends' taper)
    for (double u : {-0.9, -0.4, 0.0, 0.5, 0.95})
      EXPECT_NEAR(varied.WoundDepth(c + u * hw, z), s.wound.depth_m * (1.0 - std::abs(u)), 1e-12) << z << ", " << u;
    EXPECT_EQ(varied.WoundDepth(c + 1.001 * hw, z), 0.0);
    EXPECT_EQ(varied.WoundDepth(c - 1.001 * hw, z), 0.0);
  }
  // it does vary: over 8 mm of a 2 mm wavelength it reaches a good part of its bound
  EXPECT_GT(max_shift, 0.2 * v.centre_m);
  EXPECT_GT(max_width, 0.2 * v.width_fraction);
}

// errors.needle_load: a force F across the lever L from the grasped point,
// in the needle's plane, deflects the tip F L³ / (3 E I) (I = π d⁴ / 64);
// the moment's part about the wire bends nothing; beyond the grip the
// needle turns between the jaws by the compliance times the excess
TEST(NeedleLoad, TheTipDeflectsAsACantileverAndTurnsInTheJawsBeyondTheGrip) {
  const NeedleGeometry g;  // the 4-0 needle: 0.448 mm wire
  constexpr double E = 200e9, kRelTol = 1e-12;
  const double I = std::numbers::pi * std::pow(g.width_m, 4) / 64.0;
  const Eigen::Vector3d grasped(0.01, 0.02, 0.03), wire = Eigen::Vector3d::UnitX(), pivot = Eigen::Vector3d::UnitY();
  const double L = 7e-3, F = 0.15;
  // the lever along −x (the tip behind the grasped point), the force along y: both in the plane z = const
  const Eigen::Vector3d tip = grasped - L * Eigen::Vector3d::UnitX();
  const NeedleLoadStep st = NeedleUnderLoad(g, E, 1.0, grasped, wire, pivot, tip, F * Eigen::Vector3d::UnitY());
  EXPECT_NEAR(st.bend_W.norm() * L, F * L * L * L / (3.0 * E * I), kRelTol * F * L * L * L / (3.0 * E * I));
  EXPECT_NEAR(st.bend_W.z(), -st.bend_W.norm(), 1e-18);  // about the needle's axis, the way the force pushes
  EXPECT_EQ(st.slip_rad, 0.0);                            // (about z, not the pivot)
  // a force whose moment lies along the wire: torsion, left out
  const Eigen::Vector3d tip_side = grasped + L * Eigen::Vector3d::UnitY();
  const NeedleLoadStep twist = NeedleUnderLoad(g, E, 1.0, grasped, wire, pivot, tip_side, F * Eigen::Vector3d::UnitZ());
  EXPECT_LT(twist.bend_W.norm(), 1e-18);
  // a moment about the pivot: held within the grip, turned beyond it
  const Eigen::Vector3d push = F * Eigen::Vector3d::UnitZ();  // (−L x) × (F z) = L F y: about the pivot
  const double M = L * F, c = L / (3.0 * E * I);
  EXPECT_EQ(NeedleUnderLoad(g, E, 1.1 * M, grasped, wire, pivot, tip, push).slip_rad, 0.0);
  const NeedleLoadStep slips = NeedleUnderLoad(g, E, 0.5 * M, grasped, wire, pivot, tip, push);
  EXPECT_NEAR(slips.slip_rad, c * 0.5 * M, kRelTol * c * M);
  EXPECT_NEAR(slips.bend_W.y(), c * M, kRelTol * c * M);
}

// errors.needle_load in a scripted stitch: the needle bends by no more than
// the largest force's cantilever turn allows, and the stitch still holds
TEST(NeedleLoad, AStitchBendsTheNeedleWithinItsLargestForcesTurn) {
  Scenario s = testing::ExactBench({});
  s.tissue.mesh.fine_spacing_m = 0.4e-3;
  s.errors.needle_load = true;
  s.errors.repeatability = false;
  World world(s, "(test)");
  const InsertionResult r = RunInsertion(world);
  ASSERT_TRUE(r.ok) << r.message;
  const StitchAccount& st = r.account;
  EXPECT_EQ(st.crossings.size(), 4u) << st.Describe();
  const NeedleGeometry& g = world.truth().needle;
  // the lever is at most the distance from the grasped point to the tip
  const double L = (g.p_NTip() - g.BodyPoint(world.truth().grasp.arc_position_m)).norm();
  const double bound = NeedleCompliance(g, s.needle_load.youngs_modulus_pa, L) * st.max_force_n * L;
  EXPECT_GT(st.max_needle_bend_rad, 0.0);
  EXPECT_LE(st.max_needle_bend_rad, bound * (1.0 + 1e-9)) << "max force " << st.max_force_n << " N";
  std::cerr << "needle load: max force " << st.max_force_n << " N, max bend " << st.max_needle_bend_rad * 1e3
            << " mrad (tip " << st.max_needle_bend_rad * L * 1e6 << " um), slip " << st.needle_slip_rad << " rad\n";
}

// errors.group_index: the world's scanner stretches the tissue's depths by
// the drawn index, within materials.group_index_error of the material's
// (which the grader believes); off, by the material's own
TEST(SimWorldTissue, TheScannerImagesTheTissuesDrawnGroupIndex) {
  for (const bool on : {false, true}) {
    Scenario s = testing::ExactBench({});
    s.tissue.mesh.fine_spacing_m = 0.4e-3;
    s.tissue.material = "porcine_skin";
    s.errors.group_index = on;
    World world(s, "(test)");
    const double n = world.truth().group_index, n0 = s.materials.porcine_skin.group_index;
    if (on) {
      EXPECT_LE(std::abs(n - n0), s.materials.group_index_error);
      EXPECT_GT(std::abs(n - n0), 1e-6);
    } else {
      EXPECT_EQ(n, n0);
    }
    SimOctScanner& scanner = world.scanner();
    scanner.Refresh();
    const BeamEvents ev = scanner.Trace(Eigen::Vector2d(0.9 * s.oct.field_of_view_m.x(), 0.15 * s.oct.field_of_view_m.z()));
    // the epidermis, then the dermis from where the beam has gone through it:
    // their starts lie the drawn index times the geometric path apart in delay
    ASSERT_GE(ev.scatters.size(), 2u);
    for (const auto& sc : ev.scatters) EXPECT_EQ(sc.group_index, n);
    const double geometric = (ev.scatters[1].p0_T - ev.scatters[0].p0_T).norm();
    EXPECT_GT(geometric, s.materials.porcine_skin.epidermis_thickness_m * 0.99);
    EXPECT_NEAR(ev.scatters[1].delay0_m - ev.scatters[0].delay0_m, n * geometric, 1e-12);
  }
}

}  // namespace
}  // namespace octsuture::sim
