#include "trial_records.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "common.h"
#include "json_records.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

// what the pipeline estimated
json EstimatesJson(const ProcedureRecord& r) {
  json j = {{"outcome", ProcedureOutcomeName(r.outcome)}, {"stage", r.stage}, {"message", r.message},
            {"timings_s", {{"calibrate", r.calibrate_s}, {"analyse", r.analyse_s}, {"plan", r.plan_s},
                           {"execute", r.execute_s}, {"grade", r.grade_s}, {"wall", r.wall_s}}}};
  const CalibrationResult& c = r.calibration.final_result;
  j["calibration"] = {{"ok", r.calibration.ok}, {"message", r.calibration.message}, {"X_EN", PoseJson(c.X_EN)},
                      {"X_WO", PoseJson(c.X_WO)}, {"residual_m", c.residuals.translation_rmse_m},
                      {"residual_rad", c.residuals.rotation_rmse_rad}};
  if (std::isfinite(r.calibration.translation_magnification))  // (0 where no final solve was reached)
    j["calibration"]["translation_magnification"] = r.calibration.translation_magnification;
  const WoundAnalysis& w = r.wound;
  j["wound_analysis"] = {{"ok", w.ok}, {"message", w.message}, {"search", LayerSearchName(w.search)},
                         {"start_O", Vec(w.start.p_O)}, {"end_O", Vec(w.end.p_O)}, {"deepest_O", Vec(w.deepest.p_O)},
                         {"depth_m", w.depth_m}, {"width_m", w.width_m}, {"level_angle_rad", w.level_angle_rad}};
  const SuturePlan& p = r.plan;
  j["plan"] = {{"ok", p.ok}, {"message", p.message}, {"attempts", r.plan_attempts}, {"radius_m", p.radius_m},
               {"suture_depth_m", p.suture_depth_m}, {"depth_fraction", p.depth_fraction},
               {"extrapolated", p.extrapolated}, {"rho_m", p.rho_m}, {"plane_tilt_rad", p.plane_tilt_rad}, {"deepest_L", Vec2(p.deepest_L)},
               {"centre_O", Vec(p.centre_O)},
               {"centre_L", Vec2(p.centre_L)}, {"rejected_centre_L", Vec2(p.rejected_centre_L)}};
  for (int i = 0; i < 4; ++i) {
    j["plan"]["points_O"][SuturePointName(i)] = Vec(p.points_O[i]);
    j["plan"]["points_L"][SuturePointName(i)] = Vec2(p.points_L[i]);
  }
  j["path"] = {{"ok", r.path.ok}, {"message", r.path.message}, {"milestones", r.path.milestones.size()},
               {"stitch_s", r.path.stitch.t_s.empty() ? 0.0 : r.path.stitch.t_s.back()},
               {"approach_knots", r.path.approach.q_rad.size()},
               {"max_joint_speed_fraction", r.path.max_joint_speed_fraction},
               {"min_clearance_m", r.path.min_clearance_m}, {"milestones_cut_past_exit", r.path.truncated}};
  if (const SuturePath::Regrasp& g = r.path.regrasp; g.planned)
    j["path"]["regrasp"] = {{"at_milestone", g.at_milestone}, {"arc_m", g.arc_m}, {"milestones_after", g.milestones.size()},
                            {"slide_s", g.slide.t_s.back()}, {"stitch_s", g.stitch.t_s.back()}};
  j["grade"] = {{"ok", r.grade.ok}, {"message", r.grade.message}, {"thread_points", r.grade.thread_points},
                {"fit_rms_m", r.grade.fit_rms_m}};
  if (r.grade.ok)
    for (int i = 0; i < 4; ++i) {
      j["grade"]["points_O"][SuturePointName(i)] = Vec(r.grade.points_O[i]);
      j["grade"]["error_vs_plan_O"][SuturePointName(i)] = Vec(r.grade.error_O[i]);
    }
  return j;
}

// what evaluation against the world's truth found
json EvaluationJson(const sim::TrialEvaluation& e) {
  const sim::StitchAccount& st = e.stitch;
  json j = {{"truth", {{"X_EN", PoseJson(e.truth.X_EN)}, {"X_WO", PoseJson(e.truth.X_WO)}}},
            {"stitch", {{"released", st.released}, {"crossings", st.crossings.size()}, {"one_track", st.OneTrack()},
                        {"describe", st.Describe()}, {"max_force_n", st.max_force_n},
                        {"max_track_displacement_m", st.max_track_displacement_m}, {"finite", st.finite},
                        {"unconverged_contact_solves", st.unconverged_contact_solves},
                        {"regrasps", st.regrasps}, {"regrasp_arc_m", st.regrasp_arc_m}}}};
  // the drawn sources that are not poses (only where they are on)
  if (e.truth.needle.set_radius_m > 0.0)
    j["truth"]["needle"] = {{"radius_m", e.truth.needle.radius_m()}, {"arc_length_m", e.truth.needle.arc_length_m}};
  if (!e.truth.tissue_settle_T.isZero()) j["truth"]["tissue_settle_T"] = Vec(e.truth.tissue_settle_T);
  if (st.max_needle_bend_rad > 0.0)
    j["stitch"]["needle_load"] = {{"max_bend_rad", st.max_needle_bend_rad}, {"slip_rad", st.needle_slip_rad}};
  // each crossing of the tip: into or out of the tissue, the material
  // point at rest and where it was when crossed (T), when, in which move
  json cj = json::array();
  for (size_t k = 0; k < st.crossings.size(); ++k) {
    const auto& c = st.crossings[k];
    cj.push_back({{"entry", c.entry}, {"rest_T", Vec(c.X_T)}, {"at_T", Vec(c.p_T)}, {"time_s", c.time_s},
                  {"move", k < st.crossing_move.size() ? st.crossing_move[k] : -1}});
  }
  j["stitch"]["crossing_list"] = cj;
  if (e.has_calibration)
    j["calibration_error"] = {{"X_EN_m", e.X_EN_error_m}, {"X_EN_rad", e.X_EN_error_rad},
                              {"X_WO_m", e.X_WO_error_m}, {"X_WO_rad", e.X_WO_error_rad}};
  if (e.has_keypoints)
    j["keypoint_error_m"] = {{"start", e.keypoint_error_m[0]}, {"end", e.keypoint_error_m[1]},
                             {"deepest", e.keypoint_error_m[2]}};
  for (int i = 0; i < 4; ++i) {
    const std::string n = SuturePointName(i);
    if (e.has_crossings) {
      j["truth_relaxed_O"][n] = Vec(st.p_O_relaxed[i]);
      j["truth_error_vs_plan_O"][n] = Vec(e.truth_error_O[i]);
      j["truth_relaxed_normal_O"][n] = Vec(st.n_O_relaxed[i]);
      j["track_angle_rad"][n] = st.track_angle_rad[i];
      j["shallow_length_m"][n] = st.shallow_length_m[i];
    }
    if (e.has_grader_error) {
      j["grader_error_vs_truth_O"][n] = Vec(e.grader_error_O[i]);
      j["grader_off_thread_m"][n] = e.grader_off_thread_m[i];
    }
  }
  return j;
}

}  // namespace

json TrialJson(const sim::TrialRecord& r) {
  return {{"seed", r.s.seed}, {"outcome", sim::TrialOutcomeName(r.outcome)}, {"complete", r.complete()},
          {"message", r.message}, {"material", r.s.tissue.material},
          {"wound", {{"shape", r.s.wound.shape}, {"width_m", r.s.wound.width_m}, {"depth_m", r.s.wound.depth_m},
                     {"tilt_rpy_rad", Vec(r.s.scene.tissue_block.rpy_rad)}}},
          {"wall_s", r.wall_s}, {"factorisation_wait_s", r.factorisation_wait_s}, {"estimates", EstimatesJson(r.estimates)}, {"evaluation", EvaluationJson(r.evaluation)}};
}

std::string TrialCsvHeader() {
  std::ostringstream out;
  out << "trial,seed,material,shape,width_m,depth_m,outcome,stage,message,crossings,wall_s";
  for (int i = 0; i < 4; ++i)
    for (const char* k : {"x", "y", "z", "3d"}) out << ',' << SuturePointName(i) << "_oct_" << k << "_m";
  for (int i = 0; i < 4; ++i)
    for (const char* k : {"x", "y", "z", "3d"}) out << ',' << SuturePointName(i) << "_truth_" << k << "_m";
  // evaluation at each true relaxed crossing: the track's angle with the
  // surface, the grader's point's distance from the true thread, and the
  // length of thread next to it that lies within a suture radius of the surface
  for (int i = 0; i < 4; ++i) out << ',' << SuturePointName(i) << "_track_angle_rad";
  for (int i = 0; i < 4; ++i) out << ',' << SuturePointName(i) << "_grader_off_thread_m";
  for (int i = 0; i < 4; ++i) out << ',' << SuturePointName(i) << "_shallow_length_m";
  // the plan's depth (of the wound's) and a regrasp's planned arc (0: none)
  out << ",depth_fraction,regrasp_arc_m";
  return out.str();
}

std::string TrialCsvRow(int trial, const sim::TrialRecord& r) {
  const Scenario& s = r.s;
  const ProcedureRecord& est = r.estimates;
  const sim::TrialEvaluation& ev = r.evaluation;
  std::ostringstream out;
  out << std::setprecision(9);
  out << trial << ',' << s.seed << ',' << CsvField(s.tissue.material) << ',' << CsvField(s.wound.shape) << ','
      << s.wound.width_m << ',' << s.wound.depth_m << ',' << sim::TrialOutcomeName(r.outcome) << ','
      << CsvField(est.stage) << ',' << CsvField(r.message) << ',' << ev.stitch.crossings.size() << ',' << r.wall_s;
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < 4; ++i) {
      const bool have = pass == 0 ? est.grade.ok : ev.has_crossings;
      const Eigen::Vector3d e = pass == 0 ? est.grade.error_O[i] : ev.truth_error_O[i];
      for (int k = 0; k < 4; ++k) {
        const double v = have ? (k < 3 ? e[k] : e.norm()) : NAN;
        out << ',' << v;
      }
    }
  for (int i = 0; i < 4; ++i) out << ',' << (ev.has_crossings ? ev.stitch.track_angle_rad[i] : NAN);
  for (int i = 0; i < 4; ++i) out << ',' << (ev.has_grader_error ? ev.grader_off_thread_m[i] : NAN);
  for (int i = 0; i < 4; ++i) out << ',' << (ev.has_crossings ? ev.stitch.shallow_length_m[i] : NAN);
  out << ',' << (est.plan.ok ? est.plan.depth_fraction : NAN) << ','
      << (est.path.regrasp.planned ? est.path.regrasp.arc_m : 0.0);
  return out.str();
}

}  // namespace octsuture::cli
