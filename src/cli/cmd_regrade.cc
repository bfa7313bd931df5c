// octsuture regrade: the OCT grader run again on the grading volumes a
// `run --volumes` saved, with this scenario's grading keys, against the plan
// each trial recorded; where the record holds the true relaxed crossings
// (the simulated world's evaluation), the grader's error against them.
// Grading settings can be studied this way without running the trials again.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <stdexcept>

#include "common.h"
#include "octsuture/output_file.h"
#include "json_records.h"
#include "grading_picture.h"
#include "octsuture/oct/oct.h"
#include "octsuture/perception/suture_grading.h"
#include "octsuture/procedure/procedure.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

struct Args {
  CommonArgs common;
  RunFolderArgs run;
  bool pictures = false;
};

Eigen::Vector3d Vec3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw std::runtime_error(where + ": not a 3-vector");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

void Run(const Args& a) {
  const Scenario base = LoadFromArgs(a.common);
  const std::string record = a.run.from + "/trials.json";
  const json trials = ReadTrialRecords(a.run.from);
  const std::string dir = PrepareOutDir(a.common, "regrade", base, {a.run.from});
  OutputFile csv_file(dir + "/regrade.csv");
  std::ostream& csv = csv_file.stream();
  csv << "trial,material,ok,message";
  for (int k = 0; k < 4; ++k) csv << ',' << SuturePointName(k) << "_vs_truth_m";
  for (int k = 0; k < 4; ++k) csv << ',' << SuturePointName(k) << "_was_vs_truth_m";
  csv << "\n" << std::setprecision(9);
  std::vector<double> now[4], was[4];
  int graded = 0, ok = 0;
  for (const json& t : trials) {
    const int i = t.value("trial", -1);
    if (!a.run.Takes(i)) continue;
    const std::string vol = a.run.from + "/volumes/grading_" + std::to_string(i) + ".nrrd";
    if (!std::filesystem::exists(vol)) continue;
    const std::string where = record + ": trial " + std::to_string(i);
    const json& p = t.at("estimates").at("plan");
    SuturePlan plan;
    plan.ok = p.at("ok").get<bool>();
    plan.radius_m = p.at("radius_m").get<double>();
    plan.centre_O = Vec3(p.at("centre_O"), where + ": plan.centre_O");
    for (int k = 0; k < 4; ++k)
      plan.points_O[k] = Vec3(p.at("points_O").at(SuturePointName(k)), where + ": plan.points_O");
    Scenario s = base;
    s.tissue.material = t.at("material").get<std::string>();
    const SutureGradingOptions o = ProcedureOptions::FromScenario(s).grading;
    const Volume8 v = ReadNrrd(vol);
    const SutureGrade g = GradeSuture(v, plan, o);
    ++graded;
    ok += g.ok;
    const json& ev = t.at("evaluation");
    const bool truth = ev.contains("truth_relaxed_O");
    const json& old = t.at("estimates").at("grade");
    csv << i << ',' << CsvField(s.tissue.material) << ',' << g.ok << ',' << CsvField(g.message);
    std::cout << "trial " << i << " (" << s.tissue.material << "): " << (g.ok ? "graded" : "FAILED: " + g.message);
    std::array<double, 4> e_now, e_was;
    std::array<Eigen::Vector3d, 4> truth_O;
    for (int k = 0; k < 4; ++k) {
      e_now[k] = e_was[k] = NAN;
      if (!truth) continue;
      const Eigen::Vector3d tr = Vec3(ev["truth_relaxed_O"].at(SuturePointName(k)), where + ": truth_relaxed_O");
      truth_O[k] = tr;
      if (g.ok) e_now[k] = (g.points_O[k] - tr).norm();
      if (old.value("ok", false)) e_was[k] = (Vec3(old.at("points_O").at(SuturePointName(k)), where) - tr).norm();
      if (std::isfinite(e_now[k])) now[k].push_back(e_now[k]);
      if (std::isfinite(e_was[k])) was[k].push_back(e_was[k]);
    }
    for (double e : e_now) csv << ',' << e;
    for (double e : e_was) csv << ',' << e;
    csv << "\n";
    if (truth) {
      std::cout << "; vs the true crossings (um), now [recorded]:";
      for (int k = 0; k < 4; ++k)
        std::cout << ' ' << std::fixed << std::setprecision(0) << e_now[k] * 1e6 << " [" << e_was[k] * 1e6 << "]";
    }
    std::cout << "\n";
    if (a.pictures)
      GradingPicture(v, g, plan.points_O, truth ? &truth_O : nullptr, dir + "/post_suture_" + std::to_string(i) + ".png");
  }
  if (graded == 0) throw std::runtime_error(a.run.from + ": no trial with a grading volume (volumes/grading_<trial>.nrrd; run with --volumes)");
  std::cout << ok << " of " << graded << " graded; RMS vs the true crossings (um), now [recorded]:";
  for (int k = 0; k < 4; ++k)
    std::cout << "  " << SuturePointName(k) << ' ' << std::fixed << std::setprecision(1) << Rms(now[k]) * 1e6 << " ["
              << Rms(was[k]) * 1e6 << "]";
  csv_file.Commit();
  std::cout << "\nwrote " << dir << "/regrade.csv\n";
}

const Register reg{{"regrade",
                    "Grade the trials of a `run --volumes` folder again from their saved grading volumes (this scenario's "
                    "grading keys)",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddRunFolderOptions(sub, &a->run);
                      sub->add_flag("--pictures", a->pictures, "a post-suture picture per trial");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
