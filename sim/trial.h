// One whole trial in the simulated world: the world is built, the core's
// procedure runs on its arm and scanner (the world carries out the
// procedure's hooks: it places the tissue and releases the needle), and the
// result is evaluated against the world's truth.  The record keeps what the
// pipeline estimated (ProcedureRecord) apart from what evaluation found.
#pragma once

#include <array>
#include <functional>
#include <string>

#include "octsuture/procedure/procedure.h"
#include "octsuture/scenario.h"
#include "sim/insertion.h"
#include "sim/truth.h"
#include "sim/world.h"
#include "sim/wound_truth.h"

namespace octsuture::sim {

struct TrialOptions {
  std::function<void(const std::string& stage)> on_stage;  // progress
  std::string egm_log;  // backend hil (hil.world simulated): the EGM link's cycle log (empty: none)
  // and, for hil.egm.fake process, the octsuture executable that runs
  // fake-egm (empty: this process's own, where it is octsuture)
  std::string fake_egm_program;
};

// What evaluation found, from the world's truth.
struct TrialEvaluation {
  TrialTruth truth;
  StitchAccount stitch;                               // the world's account of the needle's track
  TrueWoundProfile true_wound;
  bool has_keypoints = false;
  std::array<double, 3> keypoint_error_m{};           // start, end, deepest against the rest shape
  bool has_calibration = false;
  double X_EN_error_m = 0.0, X_EN_error_rad = 0.0, X_WO_error_m = 0.0, X_WO_error_rad = 0.0;
  bool has_crossings = false;                         // one track: the four true relaxed crossings exist
  std::array<Eigen::Vector3d, 4> truth_error_O{};     // true relaxed crossings − plan
  bool has_grader_error = false;
  std::array<Eigen::Vector3d, 4> grader_error_O{};    // OCT-found − true relaxed crossings
  // the grader's point's distance from the true relaxed suture (its tails
  // included): what the found thread missed by, without the along-track
  // part that a track meeting the surface at a shallow angle magnifies
  std::array<double, 4> grader_off_thread_m{};
};

// complete: graded and one track.  Otherwise the procedure's outcome
// (refused, stopped, failed), or failed when the procedure finished but the
// needle did not cut one track.
enum class TrialOutcome { kComplete, kRefused, kStopped, kFailed };
const char* TrialOutcomeName(TrialOutcome o);  // complete | refused | stopped | failed

struct TrialRecord {
  Scenario s;
  TrialOutcome outcome = TrialOutcome::kFailed;
  std::string message;       // why not complete
  ProcedureRecord estimates;  // the pipeline
  TrialEvaluation evaluation;  // against truth
  double wall_s = 0.0;
  // how long the execution waited for the tissue's factorisation (begun at
  // the trial's start, beside the calibration)
  double factorisation_wait_s = 0.0;
  bool complete() const { return outcome == TrialOutcome::kComplete; }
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
  SuturePlan plan;   // what the grader was told
  Volume8 volume;    // the region volume it graded
  std::array<double, 4> error_m{};  // |found − true relaxed crossing| per point
};
ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O,
                                  SutureGradingOptions options);
// with the scenario's grading options
ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O);

}  // namespace octsuture::sim
