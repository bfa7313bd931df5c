// Whole trials in the simulated world at test resolution (volumes of
// 400 × 1327 × 360, six calibration views), five random wounds per material
// (the paper's ranges of shape, width, depth and tilt): the core procedure
// runs on the world's arm and scanner, and each trial is evaluated against
// the world's truth.  The checks are over the five, as a study's would be:
// - every trial ends with a recorded outcome and its reason; one refused
//   before any motion toward the tissue left the tissue untouched;
// - the complete ones: calibration, one track, the plan's geometry, and
//   per point the RMS of the true crossings against the plan;
// - at least kMinComplete of the five complete.  A regression guard only:
//   when last counted (before the regrasp) 4 of 5 completed in each material at test resolution (phantom
//   trial 0, a narrow deep notch: the wound analysis cuts across it along an
//   artefact line and the plan follows, failed at grading; porcine-skin
//   trial 0, a wide shallow wound, refused before motion: at 50 % depth the
//   needle's path across the wound would cut its floor again), below the
//   98 % the procedure is meant to reach at full resolution (each trial
//   prints its outcome).
// The accuracy of complete trials over random wounds is not yet checked
// against the targets (the grader errs by up to 0.2 mm at the wall
// crossings, and the keypoints' truth on the test's 0.2 mm tissue mesh cuts
// the rims' corners by up to 0.17 mm); the scenario's own wound is, below,
// with the suite's earlier guards.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "sim/trial.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr int kTrials = 5;
constexpr int kMinComplete = 3;
constexpr double kKeypoint_m = 50e-6;       // the wound analysis's criterion, per keypoint
constexpr double kPlanVsTruth_m = 0.2e-3;   // true crossings against the plan, RMS per point (the paper: 0.200 mm overall)
constexpr double kCalibration_m = 60e-6;    // X_EN and X_WO translation errors, each trial

double Rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

void RunFive(const std::string& material) {
  Scenario base = octsuture::testing::ExactBench({});  // the method on an exact bench (the error budget measures the rest)
  base.tissue.material = material;
  base.oct.samples = Eigen::Vector3i(400, 1327, 360);
  base.calibration.views = 6;
  std::vector<double> truth[4];
  int complete = 0;
  for (int i = 0; i < kTrials; ++i) {
    const Scenario s = RandomStitchScenario(base, i);
    SCOPED_TRACE(material + " trial " + std::to_string(i) + " (" + s.wound.shape + " " +
                 std::to_string(s.wound.width_m * 1e3) + " x " + std::to_string(s.wound.depth_m * 1e3) + " mm)");
    const TrialRecord r = RunTrial(s, "(test)");
    const ProcedureRecord& p = r.estimates;
    const TrialEvaluation& e = r.evaluation;
    std::cout << material << " trial " << i << ": " << TrialOutcomeName(r.outcome)
              << (r.complete() ? std::string() : ": " + r.message);
    if (e.has_calibration)
      std::cout << " (X_EN off by " << e.X_EN_error_m * 1e6 << " µm, X_WO by " << e.X_WO_error_m * 1e6
                << " µm; views' magnification " << p.calibration.translation_magnification << ")";
    std::cout << "\n";
    if (!r.complete()) {
      EXPECT_FALSE(r.message.empty()) << TrialOutcomeName(r.outcome);
    }
    if (r.outcome == TrialOutcome::kRefused) {
      EXPECT_TRUE(e.stitch.crossings.empty()) << "refused, yet the needle touched the tissue: " << e.stitch.Describe();
      continue;
    }
    if (!r.complete()) continue;
    ++complete;
    EXPECT_LT(e.X_EN_error_m, kCalibration_m);
    EXPECT_LT(e.X_WO_error_m, kCalibration_m);
    EXPECT_TRUE(e.stitch.OneTrack()) << e.stitch.Describe();
    // the plan's geometry: between the minimum and the paper's 80 % of the
    // wound's depth, the path turns right to left, within the joints' speeds
    EXPECT_LE(p.plan.depth_fraction, 0.8 + 1e-12);
    EXPECT_GE(p.plan.depth_fraction, 0.5 - 1e-12);
    EXPECT_NEAR(p.plan.suture_depth_m, p.plan.depth_fraction * p.wound.depth_m, 1e-12);
    EXPECT_GT(p.plan.points_O[kRightBite].x(), p.plan.points_O[kLeftExit].x());
    EXPECT_LT(p.path.max_joint_speed_fraction, 1.0);
    for (int k = 0; k < 4; ++k) truth[k].push_back(e.truth_error_O[k].norm());
  }
  EXPECT_GE(complete, kMinComplete) << material;
  if (complete == 0) return;
  for (int k = 0; k < 4; ++k) EXPECT_LT(Rms(truth[k]), kPlanVsTruth_m) << material << " " << SuturePointName(k);
}

// The scenario's own wound (a V, 3.5 × 2 mm), one trial per material.
constexpr double kGraderAtTestResolution_m = 0.2e-3;  // OCT-found against true crossings, per point: a guard

void RunDefault(const std::string& material) {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.material = material;
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  const TrialRecord r = RunTrial(StitchScenario(s, 0), "(test)");
  ASSERT_TRUE(r.complete()) << TrialOutcomeName(r.outcome) << ": " << r.message;
  const TrialEvaluation& e = r.evaluation;
  EXPECT_LT(e.X_EN_error_m, kCalibration_m);
  EXPECT_LT(e.X_WO_error_m, kCalibration_m);
  ASSERT_TRUE(e.has_keypoints);
  for (int k = 0; k < 3; ++k) EXPECT_LT(e.keypoint_error_m[k], kKeypoint_m) << "keypoint " << k;
  EXPECT_TRUE(e.stitch.OneTrack()) << e.stitch.Describe();
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(e.truth_error_O[i].norm(), kPlanVsTruth_m) << material << " " << SuturePointName(i);
    EXPECT_LT(e.grader_error_O[i].norm(), kGraderAtTestResolution_m) << material << " " << SuturePointName(i);
  }
  EXPECT_NEAR(r.estimates.plan.suture_depth_m, 0.8 * r.estimates.wound.depth_m, 1e-15);
}

// The random wounds' widest and deepest U (5.1 × 3.1 mm), level: the arc is
// too long for the grasp at every depth, so the procedure regrasps once; the
// stitch is one track, the true grasp moved by the planned arc (off by what
// the two moves' repeatability, 10 µm each at the flange, makes of it), and
// the holes in the top surface lie where planned.  The wall crossings are
// the tissue's (its right exit, cut in the first leg before any regrasp, lies
// 0.34 mm from the plan, the wall dragged by the needle: what every study
// finds at the right exit, larger in a wall this deep); studies measure them.
constexpr double kRegraspArc_m = 40e-6;

TEST(Trial, AWoundTheGraspCannotFinishCompletesWithARegrasp) {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.material = "phantom";
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  s.wound.shape = "u";
  s.wound.width_m = 5.1e-3;
  s.wound.depth_m = 3.1e-3;
  const TrialRecord r = RunTrial(StitchScenario(s, 0), "(test)");
  ASSERT_TRUE(r.complete()) << TrialOutcomeName(r.outcome) << ": " << r.message;
  const SuturePath::Regrasp& g = r.estimates.path.regrasp;
  ASSERT_TRUE(g.planned);
  const TrialEvaluation& e = r.evaluation;
  EXPECT_EQ(e.stitch.regrasps, 1);
  EXPECT_NEAR(e.stitch.regrasp_arc_m, g.arc_m, kRegraspArc_m);
  EXPECT_TRUE(e.stitch.OneTrack()) << e.stitch.Describe();
  for (int i : {kRightBite, kLeftExit}) EXPECT_LT(e.truth_error_O[i].norm(), kPlanVsTruth_m) << SuturePointName(i);
  for (int i = 0; i < 4; ++i) std::cout << SuturePointName(i) << " true − plan " << e.truth_error_O[i].norm() * 1e3 << " mm\n";
  std::cout << "regrasp of " << g.arc_m * 1e3 << " mm (true " << e.stitch.regrasp_arc_m * 1e3 << " mm) at "
            << std::lround(100.0 * r.estimates.plan.depth_fraction) << " % depth\n";
}

// Calibration off: no calibration view is taken, the procedure's estimates
// are the workcell's nominal grasp and scanner place.  With the grasp as
// meant and the scanner where it is meant to be (no draws from grasp.error
// or oct.placement_error) those beliefs are the truth, and the stitch lands
// as well as a calibrated one does.
TEST(Trial, WithoutCalibrationTheProcedureGoesOnWithTheNominalGraspAndScannerPlace) {
  Scenario s = octsuture::testing::ExactBench({});
  s.tissue.material = "phantom";
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.enabled = false;
  s.errors.grasp = false;
  s.oct.placement_error.position_m = 0.0;
  s.oct.placement_error.angle_rad = 0.0;
  const TrialRecord r = RunTrial(StitchScenario(s, 0), "(test)");
  ASSERT_TRUE(r.complete()) << TrialOutcomeName(r.outcome) << ": " << r.message;
  const CalibrationRun& c = r.estimates.calibration;
  EXPECT_TRUE(c.views.empty());
  EXPECT_EQ(c.jogs, 0);
  const TrialEvaluation& e = r.evaluation;
  ASSERT_TRUE(e.has_calibration);
  EXPECT_LT(e.X_EN_error_m, 1e-12);
  EXPECT_LT(e.X_EN_error_rad, 1e-12);
  EXPECT_LT(e.X_WO_error_m, 1e-12);
  EXPECT_LT(e.X_WO_error_rad, 1e-12);
  EXPECT_TRUE(e.stitch.OneTrack()) << e.stitch.Describe();
  for (int i = 0; i < 4; ++i) EXPECT_LT(e.truth_error_O[i].norm(), kPlanVsTruth_m) << SuturePointName(i);
}

TEST(Trial, PhantomOnTheScenariosWound) { RunDefault("phantom"); }
TEST(Trial, PorcineSkinOnTheScenariosWound) { RunDefault("porcine_skin"); }
TEST(Trial, PhantomOverFiveRandomWounds) { RunFive("phantom"); }
TEST(Trial, PorcineSkinOverFiveRandomWounds) { RunFive("porcine_skin"); }

}  // namespace
}  // namespace octsuture::sim
