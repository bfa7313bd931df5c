#include "sim/trial.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "sim/simulated_bench.h"

namespace octsuture::sim {

const char* TrialOutcomeName(TrialOutcome o) {
  switch (o) {
    case TrialOutcome::kComplete: return "complete";
    case TrialOutcome::kRefused: return "refused";
    case TrialOutcome::kStopped: return "stopped";
    case TrialOutcome::kFailed: return "failed";
  }
  return "failed";
}

namespace {

// the distance from p to the suture, its tails included
double DistanceToSuture(const std::vector<Eigen::Vector3d>& suture, const Eigen::Vector3d& p) {
  if (suture.size() < 2) return NAN;
  const std::vector<Eigen::Vector3d> line = WithSutureTails(suture);
  double best = INFINITY;
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector3d ab = line[i + 1] - line[i];
    const double t = ab.squaredNorm() > 0.0 ? std::clamp((p - line[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
    best = std::min(best, (line[i] + t * ab - p).norm());
  }
  return best;
}

// the procedure's estimates against the world's truth
void Evaluate(const ProcedureRecord& p, World& world, TrialEvaluation* e) {
  e->truth = world.truth();
  e->stitch = world.stitch();
  if (p.calibration.ok) {
    const CalibrationResult& c = p.calibration.final_result;
    e->has_calibration = true;
    e->X_EN_error_m = TranslationError(c.X_EN, e->truth.X_EN);
    e->X_EN_error_rad = RotationError(c.X_EN, e->truth.X_EN);
    e->X_WO_error_m = TranslationError(c.X_WO, e->truth.X_WO);
    e->X_WO_error_rad = RotationError(c.X_WO, e->truth.X_WO);
  }
  if (!p.wound_bscan.voxels.empty()) {
    // where the block was when it was scanned (before any settling)
    const Pose X_WO_seen = world.tissue_settled() ? Pose(world.tissue().X_WT() * world.placed_X_WT().inverse() * e->truth.X_WO)
                                                  : e->truth.X_WO;
    e->true_wound = TrueWoundAlongBscan(world.tissue(), X_WO_seen, p.wound_bscan.pattern);
    if (p.wound.ok && e->true_wound.ok) {
      e->has_keypoints = true;
      e->keypoint_error_m = {(p.wound.start.p_O - e->true_wound.start_O).norm(),
                             (p.wound.end.p_O - e->true_wound.end_O).norm(),
                             e->true_wound.DeepestDistance(p.wound.deepest.p_O, 10e-6)};
    }
  }
  if (p.plan.ok && e->stitch.released && e->stitch.OneTrack()) {
    e->has_crossings = true;
    for (int i = 0; i < 4; ++i) e->truth_error_O[i] = e->stitch.p_O_relaxed[i] - p.plan.points_O[i];
    if (p.grade.ok) {
      e->has_grader_error = true;
      for (int i = 0; i < 4; ++i) {
        e->grader_error_O[i] = p.grade.points_O[i] - e->stitch.p_O_relaxed[i];
        e->grader_off_thread_m[i] = DistanceToSuture(e->stitch.suture_O, p.grade.points_O[i]);
      }
    }
  }
}

}  // namespace

TrialRecord RunTrial(const Scenario& scenario, const std::string& source, const TrialOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  TrialRecord rec;
  rec.s = scenario;
  WorldOptions wo;
  wo.tissue_placed = false;  // the calibration images the bare stage
  World world(rec.s, source, wo);
  ProcedureHooks hooks;
  // the stiffness factorised while the calibration runs, from the start, on
  // a thread of its own (Tissue::PrepareSolver) that shares the two cores
  // with the calibration's threads.  The calibration scans no whole volume
  // at full sampling but where a region is widened, so the factorisation's
  // 0.6 GB and its volumes fit beside each other
  if (rec.s.errors.tissue_deformation) world.tissue().PrepareSolver();
  hooks.place_tissue = [&] { world.PlaceTissue(); };
  hooks.release_needle = [&] { world.ReleaseNeedle(); };
  hooks.open_jaws = [&] { world.OpenJaws(); };
  hooks.close_jaws = [&] { world.CloseJaws(); };
  hooks.on_stage = opt.on_stage;
  if (rec.s.backend == "hil") {
    // the bench's software on this world: the EGM link, the digitizer path
    if (rec.s.hil.world != "simulated")
      throw std::invalid_argument("a trial in the simulated world with backend hil needs hil.world: simulated");
    SimulatedBenchOptions bo;
    bo.log_path = opt.egm_log;
    bo.fake_program = opt.fake_egm_program;
    SimulatedBench bench(world, rec.s, bo);
    rec.estimates = RunProcedure(bench.arm(), bench.scanner(), world.workcell(), rec.s,
                                 ProcedureOptions::FromScenario(rec.s), bench.Hooks(hooks));
  } else {
    rec.estimates = RunProcedure(world.arm(), world.scanner(), world.workcell(), rec.s,
                                 ProcedureOptions::FromScenario(rec.s), hooks);
  }
  Evaluate(rec.estimates, world, &rec.evaluation);
  switch (rec.estimates.outcome) {
    case ProcedureOutcome::kDone:
      rec.outcome = rec.evaluation.has_crossings ? TrialOutcome::kComplete : TrialOutcome::kFailed;
      if (!rec.evaluation.has_crossings) rec.message = "the needle did not cut one track: " + world.stitch().Describe();
      break;
    case ProcedureOutcome::kRefused: rec.outcome = TrialOutcome::kRefused; break;
    case ProcedureOutcome::kStopped: rec.outcome = TrialOutcome::kStopped; break;
    case ProcedureOutcome::kFailed: rec.outcome = TrialOutcome::kFailed; break;
  }
  if (!rec.estimates.ok()) rec.message = rec.estimates.stage + ": " + rec.estimates.message;
  rec.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  rec.factorisation_wait_s = world.tissue().solver_wait_s();
  return rec;
}

ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O) {
  return GradeScriptedStitch(s, plan_offset_O, ProcedureOptions::FromScenario(s).grading);
}

ScriptedGrade GradeScriptedStitch(const Scenario& s, const Eigen::Vector3d& plan_offset_O, SutureGradingOptions o) {
  ScriptedGrade out;
  World world(s, "(scripted stitch)");
  const TrialTruth& truth = world.truth();
  const Pose X_OT = truth.X_WO.inverse() * world.tissue().X_WT();
  const ProcessorConfig processing = ProcessorConfig::FromScenario(s.oct);
  // the wound's B-scan before the stitch (the arm turned away): the plane
  const JointVector away = ParkPose(s, ProcedureOptions::FromScenario(s));
  world.scene().SetJointPositions(away);
  WoundAnalysis before;
  {
    const Eigen::Vector3d c = X_OT * Eigen::Vector3d(world.tissue().wound().CentreX(0.0), 0.0, 0.0);
    const Volume8 v = ScanVolume(world.scanner(),
                                 ScanPattern::Bscan(c.x(), c.z(), 0.0, s.oct.field_of_view_m.x(), s.oct.samples.x()),
                                 processing, truth.X_WO);
    before = AnalyzeWound(v, 0, ProcedureOptions::FromScenario(s).wound);
  }
  if (!before.ok) {
    out.message = "wound analysis: " + before.message;
    return out;
  }
  world.scene().SetJointPositions(s.robot.q_home_rad);
  out.stitch = RunInsertion(world);
  if (!out.stitch.ok) {
    out.message = "stitch: " + out.stitch.message;
    return out;
  }
  world.scene().SetJointPositions(away);
  SuturePlan plan;
  plan.ok = true;
  plan.points_O = out.stitch.account.p_O_relaxed;
  for (auto& p : plan.points_O) p += plan_offset_O;
  plan.centre_O = X_OT * out.stitch.p_TC + plan_offset_O;
  plan.radius_m = std::hypot(s.needle.radius_m(), s.needle.tip_length_m);
  out.volume = ScanVolume(world.scanner(), GradingPattern(plan, before, s.oct, o), processing, truth.X_WO);
  out.plan = plan;
  out.grade = GradeSuture(out.volume, plan, o);
  if (!out.grade.ok) {
    out.message = "grading: " + out.grade.message;
    return out;
  }
  for (int i = 0; i < 4; ++i) out.error_m[i] = (out.grade.points_O[i] - out.stitch.account.p_O_relaxed[i]).norm();
  out.ok = true;
  return out;
}

}  // namespace octsuture::sim
