// The whole calibration procedure in the simulated world at test resolution
// (volumes of 400 × 1327 × 360, all artefacts on, grasp and scanner errors
// drawn): it succeeds, and the calibrated tip lands where the needle is.
#include <cmath>

#include <gtest/gtest.h>

#include "calibration_bench.h"
#include "octsuture/calibration_procedure.h"
#include "octsuture/ik.h"

namespace octsuture::sim {
namespace {

// at 25 µm A-scan spacing (twice the paper's) the calibrated tip must land
// within 40 µm (the target at full resolution is 50 µm)
constexpr double kTipError_m = 40e-6;
constexpr double kResidualTranslation_m = 40e-6;

TEST(CalibrationProcedure, CalibratesTheNeedleTipAtTestResolution) {
  Scenario s;
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  CalibrationBench bench(s, "(test)");
  const CalibrationProcedureOptions o = CalibrationProcedureOptions::FromScenario(bench.s);
  const CalibrationRun run = RunCalibration(bench.arm, bench.scanner, bench.w, bench.s, o);
  ASSERT_TRUE(run.ok) << run.message;
  EXPECT_EQ(UsedViews(run).size(), 6u);
  EXPECT_LT(run.final_result.residuals.translation_rmse_m, kResidualTranslation_m);
  // the tip where the calibration believes it, at poses across the volume,
  // against where it is
  const Eigen::Vector3d tip = bench.s.needle.p_NTip();
  double sum = 0.0;
  int n = 0;
  for (const Pose& X_ON : SampleWorkspaceX_ON(bench.s, 20, 6e-3, 0.3, 11)) {
    JointVector q = bench.s.robot.q_home_rad;
    if (!SolveIk(bench.w.robot, bench.w.tool_link, run.final_result.X_EN, run.final_result.X_WO * X_ON,
                 bench.s.robot.q_home_rad, &q, bench.s.ik)
             .converged)
      continue;
    const Pose X_ON_true = bench.truth.X_WO.inverse() * bench.w.robot.FramePose(q, bench.w.tool_link) * bench.truth.X_EN;
    sum += (X_ON * tip - X_ON_true * tip).squaredNorm(), ++n;
  }
  ASSERT_GT(n, 15);
  EXPECT_LT(std::sqrt(sum / n), kTipError_m);
  // the nominal grasp and scanner place, uncalibrated, are millimetres off
  EXPECT_GT(TranslationError(bench.w.X_WO, bench.truth.X_WO), 10 * kTipError_m);
}

}  // namespace
}  // namespace octsuture::sim
