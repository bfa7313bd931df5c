// The whole calibration procedure in the simulated world at test resolution
// (volumes of 400 × 1327 × 360, all artefacts on, grasp and scanner errors
// drawn): it succeeds, and the calibrated tip lands where the needle is.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "sim/world.h"
#include "octsuture/calibration/calibration_procedure.h"
#include "octsuture/kinematics/ik.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

// at 25 µm A-scan spacing (twice the paper's) the calibrated tip must land
// within 40 µm (the target at full resolution is 50 µm)
constexpr double kTipError_m = 40e-6;
constexpr double kResidualTranslation_m = 40e-6;

TEST(CalibrationProcedure, CalibratesTheNeedleTipAtTestResolution) {
  Scenario s = octsuture::testing::ExactBench({});  // the method on an exact bench
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  WorldOptions wo;
  wo.tissue_placed = false;  // the bare stage
  World world(WithCoarseTissue(s), "(test)", wo);
  const Scenario& bs = world.scenario();
  const Workcell& bw = world.workcell();
  const CalibrationProcedureOptions o = CalibrationProcedureOptions::FromScenario(bs);
  const CalibrationRun run = RunCalibration(world.arm(), world.scanner(), bw, bs, o);
  ASSERT_TRUE(run.ok) << run.message;
  std::string unused;
  for (const CalibrationViewRecord& r : run.views)
    if (!r.used) unused += " " + r.stage + " " + std::to_string(r.index) + ": " + r.message + ";";
  EXPECT_EQ(UsedViews(run).size(), 6u) << "not used:" << unused;
  EXPECT_LT(run.final_result.residuals.translation_rmse_m, kResidualTranslation_m);
  // the tip where the calibration believes it, at poses across the volume,
  // against where it is
  const Eigen::Vector3d tip = bs.needle.p_NTip();
  double sum = 0.0;
  int n = 0;
  for (const Pose& X_ON : SampleWorkspaceX_ON(bs, 20, 6e-3, 0.3, 11)) {
    JointVector q = bs.robot.q_home_rad;
    if (!SolveIk(bw.robot, bw.tool_link, run.final_result.X_EN, run.final_result.X_WO * X_ON,
                 bs.robot.q_home_rad, &q, bs.ik)
             .converged)
      continue;
    const Pose X_ON_true = world.truth().X_WO.inverse() * bw.robot.FramePose(q, bw.tool_link) * world.truth().X_EN;
    sum += (X_ON * tip - X_ON_true * tip).squaredNorm(), ++n;
  }
  ASSERT_GT(n, 15);
  EXPECT_LT(std::sqrt(sum / n), kTipError_m);
  // the nominal grasp and scanner place, uncalibrated, are millimetres off
  EXPECT_GT(TranslationError(bw.X_WO, world.truth().X_WO), 10 * kTipError_m);
}

// A workcell state where the centre view's pose, asked of the estimated
// grasp, puts the driver's shank through the scanner's head (trial 8 of the
// 25-trial exact-bench calibration study, seed 1 · 1000003 + 8, here at test
// resolution): the desired poses turn about the needle as the first rough
// view saw it, and all 15 are found. Turned about the centre view's
// orientation, the full-resolution trial found 4 in 400 draws; about the
// seen one, this one found 14 in 400 (the draws' budget is now 1000).
TEST(CalibrationProcedure, ACentreViewThatNoLongerPlansTurnsTheViewsAboutTheSeenNeedle) {
  Scenario s = octsuture::testing::ExactBench({});
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 15;
  s.seed = 1 * 1000003ULL + 8;
  WorldOptions wo;
  wo.tissue_placed = false;
  World world(WithCoarseTissue(s), "(test)", wo);
  const CalibrationProcedureOptions o = CalibrationProcedureOptions::FromScenario(world.scenario());
  const CalibrationRun run = RunCalibration(world.arm(), world.scanner(), world.workcell(), world.scenario(), o);
  ASSERT_TRUE(run.ok) << run.message;
  EXPECT_TRUE(run.views_about_seen);
  EXPECT_NE(run.centre_refused.find("scanner_head"), std::string::npos) << run.centre_refused;
  EXPECT_EQ(UsedViews(run).size(), 15u);
}

}  // namespace
}  // namespace octsuture::sim
