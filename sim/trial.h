// One whole trial in the simulated world (DESIGN.md §1): calibrate on the
// bare stage, place the tissue, analyse the wound in a B-scan, plan the
// suture and its joint path, execute it open loop, withdraw, pull the suture
// through, let the tissue relax, and grade the stitch from OCT.  The pipeline
// sees only the Arm and the OctScanner; the trial's ground truth is read
// afterwards, to grade the estimates and the grader.
#pragma once

#include <array>
#include <functional>
#include <string>

#include "insertion.h"
#include "octsuture/calibration_procedure.h"
#include "octsuture/scenario.h"
#include "octsuture/suture_grading.h"
#include "octsuture/suture_path.h"
#include "octsuture/suture_planner.h"
#include "octsuture/wound_analysis.h"
#include "truth.h"
#include "wound_truth.h"

namespace octsuture::sim {

struct TrialOptions {
  SutureGradingOptions grading;    // group_index is taken from the scenario's material
  SuturePathOptions path;
  WoundAnalysisOptions wound;
  std::function<void(const std::string& stage)> on_stage;  // progress
};

struct TrialRecord {
  bool ok = false;
  std::string stage;    // the stage reached (calibrate, analyse, plan, path, execute, grade, done)
  std::string message;  // why it stopped, when !ok
  Scenario s;
  TrialTruth truth;
  // the pipeline
  CalibrationRun calibration;
  Volume8 wound_bscan;
  WoundAnalysis wound;
  SuturePlan plan;
  SuturePath path;
  InsertionResult insertion;  // the world's account of the stitch (truth)
  Volume8 grading_volume;
  SutureGrade grade;
  // evaluation
  TrueWoundProfile true_wound;
  std::array<double, 3> keypoint_error_m{};           // start, end, deepest against the rest shape
  std::array<Eigen::Vector3d, 4> truth_error_O{};     // true relaxed crossings − plan
  std::array<Eigen::Vector3d, 4> grader_error_O{};    // OCT-found − true relaxed crossings
  double X_EN_error_m = 0.0, X_EN_error_rad = 0.0, X_WO_error_m = 0.0, X_WO_error_rad = 0.0;
  // seconds per stage
  double calibrate_s = 0.0, analyse_s = 0.0, plan_s = 0.0, execute_s = 0.0, grade_s = 0.0, wall_s = 0.0;
};

TrialRecord RunTrial(const Scenario& s, const std::string& scenario_source, const TrialOptions& options = {});

// The grader measured on a stitch whose track is known: the scripted stitch
// of RunInsertion (its path made from the truth, not the planner), then the
// region volume graded against a plan made from that stitch (its circle and
// true relaxed crossings) moved by plan_offset_O, so that the grader has to
// find the thread itself.  With s.errors.tissue_deformation off the suture
// lies on the tip's circle (a known circular track); with it on, on the
// relaxed track.
struct ScriptedGrade {
  bool ok = false;
  std::string message;
  InsertionResult stitch;
  SutureGrade grade;
  std::array<double, 4> error_m{};  // |found − true relaxed crossing| per point
};
ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O,
                                  SutureGradingOptions options = {});

}  // namespace octsuture::sim
