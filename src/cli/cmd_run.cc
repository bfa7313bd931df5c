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
#include "hil/bench.h"
#include "sim/trial.h"
#include "trial_records.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

struct Args {
  CommonArgs common;
  StudyArgs study;
  bool pictures = true;
  bool volumes = false;
  bool yes = false;  // the operator's steps answered yes (hil)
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

// The real bench (backend hil, hil.world none): one procedure over the EGM
// link and the digitizer, the operator's steps asked at the terminal.
void RunBench(const Args& a, const Scenario& s, const std::string& dir) {
  if (a.study.trials != 1 || a.study.random_wounds)
    throw std::runtime_error("backend hil on the real bench runs one procedure: --trials 1, the scenario's wound");
  const Workcell w = Workcell::FromScenario(s, a.common.scenario_path);
  const bool yes = a.yes || s.hil.yes;
  auto ask = [&](const std::string& what) {
    std::cout << what << (yes ? " [--yes: yes]" : " [y/N] ") << std::flush;
    if (yes) {
      std::cout << "\n";
      return true;
    }
    std::string line;
    if (!std::getline(std::cin, line)) return false;
    return line == "y" || line == "Y" || line == "yes";
  };
  auto step = [&](const std::string& what) {
    if (!ask(what + ": done?")) throw std::runtime_error("the operator did not confirm: " + what);
  };
  hil::BenchOct oct = hil::MakeBenchOct(s);
  const hil::EgmLinkOptions link = hil::LinkOptionsFromScenario(s, dir + "/egm.log");
  hil::EgmArm arm(w.robot, link, hil::NominalTip(w));
  std::cout << "EGM link listening on " << link.local.ToString()
            << "; waiting for the controller (RAPID: EGMRunJoint)\n";
  const OperatorStop stop(&arm);  // Ctrl-C stops the motion
  const JointVector q = arm.JointPositions();
  std::cout << "the arm is at [" << q.transpose() << "] rad; Ctrl-C stops any motion\n";
  if (!ask("The arm jogs the needle under the scanner from where it is, to calibrate. Go"))
    throw std::runtime_error("the operator did not confirm the calibration's jog: nothing moved");
  ProcedureHooks hooks;
  hooks.place_tissue = [&] { step("Place the tissue block on the stage (the arm is parked)"); };
  hooks.approve_plan = [&](const SuturePlan& plan, const SuturePath&, std::string* why) {
    std::cout << std::setprecision(4) << "the plan: bite at (" << plan.points_O[0].transpose() * 1e3 << ") mm, exit at ("
              << plan.points_O[3].transpose() * 1e3 << ") mm in the scanner's frame\n";
    if (ask("Approve the plan: the needle goes into the tissue")) return true;
    *why = "the operator did not approve the plan";
    return false;
  };
  hooks.release_needle = [&] { step("Release the needle from the jaws and pull the suture through"); };
  hooks.open_jaws = [&] { step("Open the jaws (the needle stays in the tissue)"); };
  hooks.close_jaws = [&] { step("Close the jaws on the needle"); };
  hooks.on_stage = [](const std::string& st) { std::cerr << "  " << st << "...\n"; };
  sim::TrialRecord r;
  r.s = s;
  r.estimates = RunProcedure(arm, *oct.scanner, w, s, ProcedureOptions::FromScenario(s), hooks);
  switch (r.estimates.outcome) {
    case ProcedureOutcome::kDone: r.outcome = sim::TrialOutcome::kComplete; break;
    case ProcedureOutcome::kRefused: r.outcome = sim::TrialOutcome::kRefused; break;
    case ProcedureOutcome::kStopped: r.outcome = sim::TrialOutcome::kStopped; break;
    case ProcedureOutcome::kFailed: r.outcome = sim::TrialOutcome::kFailed; break;
  }
  if (!r.estimates.ok()) r.message = r.estimates.stage + ": " + r.estimates.message;
  json j = TrialJson(r);
  j["trial"] = 0;
  j["bench"] = true;  // no truth: the record is the pipeline's alone
  WriteFileAtomically(dir + "/trials.json", json::array({j}).dump(1) + "\n");
  if (a.pictures) {
    if (!r.estimates.wound_bscan.voxels.empty()) WoundPicture(r.estimates, dir + "/wound_0.png");
    if (!r.estimates.grading_volume.voxels.empty()) PostPicture(r.estimates, dir + "/post_suture_0.png");
  }
  std::cout << r.estimates.BriefReport() << "\nwrote " << dir << "/trials.json, egm.log (octsuture egm-log reads it)\n";
  if (!r.estimates.ok()) throw CLI::RuntimeError(1);
}

void Run(const Args& a) {
  Scenario base = LoadFromArgs(a.common);
  ApplyReduced(a.study.reduced, &base);
  const std::string dir = PrepareOutDir(a.common, "run", base);
  if (base.backend == "hil" && base.hil.world == "none") return RunBench(a, base, dir);
  json trials = json::array();
  // per point, per axis (X, Y, Z, 3-D): OCT-found − plan, and truth − plan
  std::array<std::array<std::vector<double>, 4>, 4> found, truth;
  int ok = 0;
  std::map<std::string, int> outcomes;
  OutputFile csv_file(dir + "/trials.csv");
  std::ostream& csv = csv_file.stream();
  csv << TrialCsvHeader() << "\n" << std::setprecision(9);
  for (int t = a.study.start; t < a.study.start + a.study.trials; ++t) {
    const Scenario s = TrialScenario(base, a.study, t);
    sim::TrialOptions opt;
    if (s.backend == "hil") opt.egm_log = dir + "/egm_" + std::to_string(t) + ".log";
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
    csv << TrialCsvRow(t, r) << "\n";
    for (int pass = 0; pass < 2; ++pass)
      for (int i = 0; i < 4; ++i) {
        const bool have = pass == 0 ? est.grade.ok : ev.has_crossings;
        const Eigen::Vector3d e = pass == 0 ? est.grade.error_O[i] : ev.truth_error_O[i];
        for (int k = 0; k < 4; ++k)
          if (have && r.complete()) (pass == 0 ? found : truth)[i][k].push_back(k < 3 ? e[k] : e.norm());
      }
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
                    "Whole trials (the simulated world, or the bench with backend hil): calibrate, analyse the wound, plan, execute, grade from OCT",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      a->common.bench = true;
                      AddStudyOptions(sub, &a->study, "trial", 1, true, true);
                      sub->add_flag("!--no-pictures", a->pictures, "no PNGs");
                      sub->add_flag("--yes", a->yes,
                                    "backend hil: answer the operator's steps yes without asking (unattended runs against fakes)");
                      sub->add_flag("--volumes", a->volumes,
                                    "also write each trial's wound B-scan and grading volume (volumes/*.nrrd, about "
                                    "20 MB a trial): `octsuture regrade` grades them again");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
