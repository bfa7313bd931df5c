// One whole trial per material in the simulated world at test resolution
// (volumes of 400 × 1327 × 360, six calibration views): calibration, wound
// analysis, plan, joint path, open-loop stitch, withdrawal and relaxation,
// grading from OCT — each stage checked against the trial's ground truth.
#include <gtest/gtest.h>

#include "trial.h"

namespace octsuture::sim {
namespace {

constexpr double kKeypoint_m = 50e-6;       // the wound analysis's criterion
constexpr double kPlanVsTruth_m = 0.2e-3;   // true crossings against the plan (the paper: 0.200 mm RMSE overall)
// OCT-found against true crossings, 25 µm A-scans: a guard; the grader is
// weakest at the wall crossings of relaxed tracks (this trial: 0.13 mm at the
// phantom's left bite; the full-resolution studies reach 0.3 mm, README)
constexpr double kGraderAtTestResolution_m = 0.2e-3;
constexpr double kCalibration_m = 60e-6;    // X_EN and X_WO translation errors

void RunOne(const std::string& material) {
  Scenario s;
  s.tissue.material = material;
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  const TrialRecord r = RunTrial(StitchScenario(s, 0), "(test)");
  ASSERT_TRUE(r.ok) << material << ": stopped at " << r.stage << ": " << r.message;
  EXPECT_LT(r.X_EN_error_m, kCalibration_m);
  EXPECT_LT(r.X_WO_error_m, kCalibration_m);
  for (int k = 0; k < 3; ++k) EXPECT_LT(r.keypoint_error_m[k], kKeypoint_m) << "keypoint " << k;
  EXPECT_EQ(r.insertion.crossings.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(r.truth_error_O[i].norm(), kPlanVsTruth_m) << material << " " << SuturePointName(i);
    EXPECT_LT(r.grader_error_O[i].norm(), kGraderAtTestResolution_m) << material << " " << SuturePointName(i);
  }
  // the plan's geometry: depth 80 % of the wound's, the path turns right to left
  EXPECT_NEAR(r.plan.suture_depth_m, 0.8 * r.wound.depth_m, 1e-15);
  EXPECT_GT(r.plan.points_O[kRightBite].x(), r.plan.points_O[kLeftExit].x());
  EXPECT_LT(r.path.max_joint_speed_fraction, 1.0);
}

TEST(Trial, PhantomAtTestResolution) { RunOne("phantom"); }
TEST(Trial, PorcineSkinAtTestResolution) { RunOne("porcine_skin"); }

}  // namespace
}  // namespace octsuture::sim
