// octsuture run: whole trials in the simulated world — calibrate, analyse
// the wound, plan, execute open loop, grade from OCT — with a trial record
// and the paper's pictures.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include "common.h"
#include "octsuture/output_file.h"
#include "grading_picture.h"
#include "json_records.h"
#include "octsuture/oct/oct.h"
#include "octsuture/oct/picture.h"
#include "octsuture/progress.h"
#include "sim/trial.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

struct Args {
  CommonArgs common;
  StudyArgs study;
  bool pictures = true;
  bool volumes = false;
};

// O → (column, row) of a B-scan image of the wound analysis
Eigen::Vector2d WoundPixel(const WoundAnalysis& w, const Eigen::Vector3d& p_O) {
  const Eigen::Vector3d d = p_O - w.origin_O;
  return {d.dot(w.along_O) / w.step_m, d.dot(w.depth_O) / w.depth_pixel_m};
}

void WoundPicture(const ProcedureRecord& r, const std::string& path) {
  const std::vector<std::uint8_t> img = BscanImage(r.wound_bscan, 0);
  Picture pic(img.data(), r.wound_bscan.depth, r.wound_bscan.ascans);
  const WoundAnalysis& w = r.wound;
  pic.Polyline(w.path_px, kYellow, 1.0);
  if (w.ok) {
    pic.Dot(w.start.ascan, w.start.depth_px, 5, kGreen);
    pic.Dot(w.end.ascan, w.end.depth_px, 5, kGreen);
    pic.Dot(w.deepest.ascan, w.deepest.depth_px, 5, kRed);
  }
  if (r.plan.ok) {
    auto poly = [&](const std::vector<Eigen::Vector3d>& pts, const Rgb& c) {
      std::vector<Eigen::Vector2d> px;
      for (const auto& p : pts) px.push_back(WoundPixel(w, p));
      pic.Polyline(px, c, 2.0);
    };
    poly(r.plan.inside_O, kRed);
    poly(r.plan.outside_O, kBlue);
    poly(r.plan.tip_O, kGreen);
    for (const auto& p : r.plan.points_O) {
      const Eigen::Vector2d q = WoundPixel(w, p);
      pic.Cross(q.x(), q.y(), 7, kWhite, 2.0);
    }
  }
  pic.Write(path);
}

void PostPicture(const ProcedureRecord& r, const std::string& path) {
  GradingPicture(r.grading_volume, r.grade, r.plan.points_O, nullptr, path);
}

// what the pipeline estimated
json EstimatesJson(const ProcedureRecord& r) {
  json j = {{"outcome", ProcedureOutcomeName(r.outcome)}, {"stage", r.stage}, {"message", r.message},
            {"timings_s", {{"calibrate", r.calibrate_s}, {"analyse", r.analyse_s}, {"plan", r.plan_s},
                           {"execute", r.execute_s}, {"grade", r.grade_s}, {"wall", r.wall_s}}}};
  const CalibrationResult& c = r.calibration.final_result;
  j["calibration"] = {{"ok", r.calibration.ok}, {"message", r.calibration.message}, {"X_EN", PoseJson(c.X_EN)},
                      {"X_WO", PoseJson(c.X_WO)}, {"residual_m", c.residuals.translation_rmse_m},
                      {"residual_rad", c.residuals.rotation_rmse_rad}};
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

json TrialJson(const sim::TrialRecord& r) {
  return {{"seed", r.s.seed}, {"outcome", sim::TrialOutcomeName(r.outcome)}, {"complete", r.complete()},
          {"message", r.message}, {"material", r.s.tissue.material},
          {"wound", {{"shape", r.s.wound.shape}, {"width_m", r.s.wound.width_m}, {"depth_m", r.s.wound.depth_m},
                     {"tilt_rpy_rad", Vec(r.s.scene.tissue_block.rpy_rad)}}},
          {"wall_s", r.wall_s}, {"factorisation_wait_s", r.factorisation_wait_s}, {"estimates", EstimatesJson(r.estimates)}, {"evaluation", EvaluationJson(r.evaluation)}};
}

void Run(const Args& a) {
  Scenario base = LoadFromArgs(a.common);
  ApplyReduced(a.study.reduced, &base);
  const std::string dir = PrepareOutDir(a.common, "run", base);
  json trials = json::array();
  // per point, per axis (X, Y, Z, 3-D): OCT-found − plan, and truth − plan
  std::array<std::array<std::vector<double>, 4>, 4> found, truth;
  int ok = 0;
  std::map<std::string, int> outcomes;
  OutputFile csv_file(dir + "/trials.csv");
  std::ostream& csv = csv_file.stream();
  csv << "trial,seed,material,shape,width_m,depth_m,outcome,stage,message,crossings,wall_s";
  for (int i = 0; i < 4; ++i)
    for (const char* k : {"x", "y", "z", "3d"}) csv << ',' << SuturePointName(i) << "_oct_" << k << "_m";
  for (int i = 0; i < 4; ++i)
    for (const char* k : {"x", "y", "z", "3d"}) csv << ',' << SuturePointName(i) << "_truth_" << k << "_m";
  // evaluation at each true relaxed crossing: the track's angle with the
  // surface, the grader's point's distance from the true thread, and the
  // length of thread next to it that lies within a suture radius of the surface
  for (int i = 0; i < 4; ++i) csv << ',' << SuturePointName(i) << "_track_angle_rad";
  for (int i = 0; i < 4; ++i) csv << ',' << SuturePointName(i) << "_grader_off_thread_m";
  for (int i = 0; i < 4; ++i) csv << ',' << SuturePointName(i) << "_shallow_length_m";
  // the plan's depth (of the wound's) and a regrasp's planned arc (0: none)
  csv << ",depth_fraction,regrasp_arc_m";
  csv << "\n" << std::setprecision(9);
  for (int t = a.study.start; t < a.study.start + a.study.trials; ++t) {
    const Scenario s = TrialScenario(base, a.study, t);
    sim::TrialOptions opt;
    std::cerr << "trial " << t << " (seed " << s.seed << ", " << s.tissue.material << ", " << s.wound.shape << " wound "
              << s.wound.width_m * 1e3 << " x " << s.wound.depth_m * 1e3 << " mm)\n";
    opt.on_stage = [&](const std::string& st) { std::cerr << "  " << st << "...\n"; };
    const sim::TrialRecord r = sim::RunTrial(s, a.common.scenario_path, opt);
    const ProcedureRecord& est = r.estimates;
    const sim::TrialEvaluation& ev = r.evaluation;
    ok += r.complete();
    ++outcomes[sim::TrialOutcomeName(r.outcome)];
    json j = TrialJson(r);
    j["trial"] = t;
    trials.push_back(j);
    csv << t << ',' << s.seed << ',' << CsvField(s.tissue.material) << ',' << CsvField(s.wound.shape) << ','
        << s.wound.width_m << ',' << s.wound.depth_m << ',' << sim::TrialOutcomeName(r.outcome) << ','
        << CsvField(est.stage) << ',' << CsvField(r.message) << ',' << ev.stitch.crossings.size() << ',' << r.wall_s;
    for (int pass = 0; pass < 2; ++pass)
      for (int i = 0; i < 4; ++i) {
        const bool have = pass == 0 ? est.grade.ok : ev.has_crossings;
        const Eigen::Vector3d e = pass == 0 ? est.grade.error_O[i] : ev.truth_error_O[i];
        for (int k = 0; k < 4; ++k) {
          const double v = have ? (k < 3 ? e[k] : e.norm()) : NAN;
          csv << ',' << v;
          if (have && r.complete()) (pass == 0 ? found : truth)[i][k].push_back(v);
        }
      }
    for (int i = 0; i < 4; ++i) csv << ',' << (ev.has_crossings ? ev.stitch.track_angle_rad[i] : NAN);
    for (int i = 0; i < 4; ++i) csv << ',' << (ev.has_grader_error ? ev.grader_off_thread_m[i] : NAN);
    for (int i = 0; i < 4; ++i) csv << ',' << (ev.has_crossings ? ev.stitch.shallow_length_m[i] : NAN);
    csv << ',' << (est.plan.ok ? est.plan.depth_fraction : NAN) << ','
        << (est.path.regrasp.planned ? est.path.regrasp.arc_m : 0.0);
    csv << "\n";
    csv_file.Flush();
    if (a.pictures) {
      if (!est.wound_bscan.voxels.empty()) WoundPicture(est, dir + "/wound_" + std::to_string(t) + ".png");
      if (!est.grading_volume.voxels.empty()) PostPicture(est, dir + "/post_suture_" + std::to_string(t) + ".png");
    }
    if (a.volumes) {  // what the pipeline saw, for `octsuture regrade` and viewers
      std::filesystem::create_directories(dir + "/volumes");
      if (!est.wound_bscan.voxels.empty()) WriteNrrd(dir + "/volumes/wound_" + std::to_string(t) + ".nrrd", est.wound_bscan);
      if (!est.grading_volume.voxels.empty())
        WriteNrrd(dir + "/volumes/grading_" + std::to_string(t) + ".nrrd", est.grading_volume);
    }
    std::cerr << "  " << (r.complete() ? std::string("complete") : std::string(sim::TrialOutcomeName(r.outcome)) + ": " + r.message)
              << " (" << r.wall_s << " s)\n";
  }
  json summary = {{"trials", a.study.trials}, {"complete", ok}, {"outcomes", outcomes}, {"material", base.tissue.material}};
  const char* axes[4] = {"x", "y", "z", "3d"};
  std::cout << ok << " of " << a.study.trials << " trials complete (" << base.tissue.material << ")";
  for (const auto& [k, n] : outcomes)
    if (k != "complete") std::cout << ", " << n << " " << k;
  std::cout << "\n"
            << "RMSE (mm), planned vs found from OCT [vs true relaxed crossings]:   X / Y / Z / 3-D\n";
  for (int i = 0; i < 4; ++i) {
    std::cout << "  " << std::setw(10) << SuturePointName(i) << ":";
    for (int k = 0; k < 4; ++k) {
      summary["rmse_m"]["oct"][SuturePointName(i)][axes[k]] = Rms(found[i][k]);
      summary["rmse_m"]["truth"][SuturePointName(i)][axes[k]] = Rms(truth[i][k]);
      std::cout << std::fixed << std::setprecision(3) << "  " << Rms(found[i][k]) * 1e3 << " [" << Rms(truth[i][k]) * 1e3 << "]";
    }
    std::cout << "\n";
  }
  csv_file.Commit();
  WriteFileAtomically(dir + "/trials.json", trials.dump(1) + "\n");
  WriteFileAtomically(dir + "/summary.json", summary.dump(2) + "\n");
  std::cout << "wrote " << dir << "/trials.{csv,json}, summary.json" << (a.pictures ? ", wound_*.png, post_suture_*.png" : "") << "\n";
}

const Register reg{{"run",
                    "Whole trials in the simulated world: calibrate, analyse the wound, plan, execute, grade from OCT",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddStudyOptions(sub, &a->study, "trial", 1, true, true);
                      sub->add_flag("!--no-pictures", a->pictures, "no PNGs");
                      sub->add_flag("--volumes", a->volumes,
                                    "also write each trial's wound B-scan and grading volume (volumes/*.nrrd, about "
                                    "20 MB a trial): `octsuture regrade` grades them again");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
