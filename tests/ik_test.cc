#include "octsuture/kinematics/ik.h"

#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "octsuture/kinematics/workcell.h"
#include "test_util.h"

namespace octsuture {
namespace {

// acceptance of the foundation issue: residuals below 1 µm and 1e-6 rad
constexpr double kPositionResidual_m = 1e-6;
constexpr double kRotationResidual_rad = 1e-6;
constexpr double kRequiredSuccess = 0.999;

class IkTest : public ::testing::Test {
 protected:
  Scenario s = LoadScenario("");
  Workcell w = Workcell::FromScenario(s, "(defaults)");
};

TEST_F(IkTest, ReachesRandomNeedlePosesInTheOctWorkspace) {
  // 1,000 needle poses in the 10 mm cube at the scanner's focus, within ±30°
  // of the nominal orientation, seeded from the home configuration
  // (over the whole joint ranges: the margin's own test is below)
  const auto poses = SampleWorkspaceX_ON(s, 1000, 10e-3, 30.0 * std::numbers::pi / 180.0, 2024);
  IkOptions whole = s.ik;
  whole.joint_margin_rad = 0.0;
  int ok = 0;
  for (const Pose& X_ON : poses) {
    const Pose X_WN = w.X_WO * X_ON;
    JointVector q;
    const IkSummary r = SolveIk(w.robot, w.tool_link, w.X_EN_nominal, X_WN, s.robot.q_home_rad, &q, whole);
    if (!r.converged) continue;
    ++ok;
    // independent check of the residuals: forward kinematics of the answer
    const Pose X_WN_fk = w.robot.FramePose(q, w.tool_link) * w.X_EN_nominal;
    EXPECT_LT(TranslationError(X_WN_fk, X_WN), kPositionResidual_m);
    EXPECT_LT(RotationError(X_WN_fk, X_WN), kRotationResidual_rad);
    EXPECT_NEAR(r.position_residual_m, TranslationError(X_WN_fk, X_WN), 1e-12);
    EXPECT_TRUE(w.robot.WithinLimits(q));
  }
  EXPECT_GE(ok, static_cast<int>(kRequiredSuccess * static_cast<double>(poses.size()))) << ok << " of " << poses.size();
}

// With the default margin every solution lies that far inside each joint's
// limits, and a pose whose only nearby solution lies within the margin is
// not reached there: joint 3 a degree from its upper limit.
TEST_F(IkTest, SolutionsKeepTheMarginFromTheJointLimits) {
  const double m = s.ik.joint_margin_rad;
  ASSERT_GT(m, 0.0);
  const auto poses = SampleWorkspaceX_ON(s, 300, 10e-3, 30.0 * std::numbers::pi / 180.0, 77);
  int ok = 0;
  for (const Pose& X_ON : poses) {
    JointVector q;
    if (!SolveIk(w.robot, w.tool_link, w.X_EN_nominal, w.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik).converged) continue;
    ++ok;
    for (int j = 0; j < 6; ++j) {
      EXPECT_GE(q[j], w.robot.limits()[j].lower_rad + m - 1e-12) << "joint " << j + 1;
      EXPECT_LE(q[j], w.robot.limits()[j].upper_rad - m + 1e-12) << "joint " << j + 1;
    }
  }
  EXPECT_GT(ok, 290);
  JointVector q_edge = s.robot.q_home_rad;
  q_edge[2] = w.robot.limits()[2].upper_rad - 0.5 * m;
  const Pose X_WE = w.robot.FramePose(q_edge, w.tool_link);
  JointVector q;
  IkOptions local = s.ik;
  local.max_restarts = 0;  // from the seed alone: no other branch of the arm
  IkOptions whole = local;
  whole.joint_margin_rad = 0.0;
  EXPECT_TRUE(SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WE, q_edge, &q, whole).converged);
  EXPECT_FALSE(SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WE, q_edge, &q, local).converged);
  std::string why;
  IkOptions bad = s.ik;
  bad.joint_margin_rad = -0.01;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("ik.joint_margin_rad"), std::string::npos) << why;
}

TEST_F(IkTest, RecoversConfigurationsFromTheirOwnForwardKinematics) {
  // targets made by FK of configurations near home are reachable by construction
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int t = 0; t < 200; ++t) {
    JointVector q_true = s.robot.q_home_rad;
    for (int i = 0; i < 6; ++i) q_true[i] += u(rng);
    q_true = w.robot.Clamp(q_true);
    const Pose X_WE = w.robot.FramePose(q_true, w.tool_link);
    JointVector q;
    const IkSummary r = SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WE, s.robot.q_home_rad, &q, s.ik);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_LT(r.position_residual_m, kPositionResidual_m);
    EXPECT_LT(r.rotation_residual_rad, kRotationResidual_rad);
  }
}

TEST_F(IkTest, RefusesAnUnreachableTargetWithAReason) {
  // 2 m away: beyond the IRB 120's 0.58 m reach
  Pose X_WT = Pose::Identity();
  X_WT.translation() = Eigen::Vector3d(2.0, 0.0, 0.5);
  JointVector q;
  IkOptions opt = s.ik;
  opt.max_restarts = 2;
  const IkSummary r = SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WT, s.robot.q_home_rad, &q, opt);
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.position_residual_m, 1.0);
  EXPECT_NE(r.message.find("no solution"), std::string::npos) << r.message;
  EXPECT_TRUE(w.robot.WithinLimits(q));  // the best attempt, never outside the limits
}

TEST_F(IkTest, StartsAtASolvedSeed) {
  const Pose X_WE = w.robot.FramePose(s.robot.q_home_rad, w.tool_link);
  JointVector q;
  const IkSummary r = SolveIk(w.robot, w.tool_link, Pose::Identity(), X_WE, s.robot.q_home_rad, &q, s.ik);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ((q - s.robot.q_home_rad).norm(), 0.0);
}

TEST(IkOptionsTest, ValidatesItsFields) {
  IkOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("ik.max_iterations"), std::string::npos);
}

}  // namespace
}  // namespace octsuture
