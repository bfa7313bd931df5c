// octsuture replan: the wound analysis and the suture planner run again on
// the wound B-scans a `run --volumes` saved, with this scenario's
// wound-analysis and planning keys, beside what each trial recorded.  Only
// the plan in the B-scan is made again (the joint path needs the world):
// planner settings can be studied on the same wounds without running the
// trials again.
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
#include "octsuture/oct/oct.h"
#include "octsuture/perception/wound_analysis.h"
#include "octsuture/procedure/procedure.h"
#include "octsuture/procedure/suture_planner.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

struct Args {
  CommonArgs common;
  RunFolderArgs run;
  bool profiles = false;
};

void Run(const Args& a) {
  const Scenario base = LoadFromArgs(a.common);
  const json trials = ReadTrialRecords(a.run.from);
  const std::string dir = PrepareOutDir(a.common, "replan", base, {a.run.from});
  OutputFile csv_file(dir + "/replan.csv");
  std::ostream& csv = csv_file.stream();
  csv << "trial,material,was_outcome,was_stage,was_depth_fraction,ok,depth_fraction,p_d_x_L_m,"
         "right_rim_clearance_m,left_rim_clearance_m,message\n"
      << std::setprecision(9);
  int planned = 0, ok = 0, was_ok = 0;
  for (const json& t : trials) {
    const int i = t.value("trial", -1);
    if (!a.run.Takes(i)) continue;
    const std::string vol = a.run.from + "/volumes/wound_" + std::to_string(i) + ".nrrd";
    if (!std::filesystem::exists(vol)) continue;
    Scenario s = base;
    s.tissue.material = t.at("material").get<std::string>();
    const ProcedureOptions o = ProcedureOptions::FromScenario(s);
    const Volume8 v = ReadNrrd(vol);
    const WoundAnalysis w = AnalyzeWound(v, 0, o.wound);
    const SuturePlan p = w.ok ? PlanSuture(w, s.needle, o.plan) : SuturePlan{};
    const json& est = t.at("estimates");
    const json& was = est.at("plan");
    const bool was_planned = was.value("ok", false);
    ++planned;
    ok += p.ok;
    was_ok += was_planned;
    const double rr = p.ok ? p.points_L[kRightBite].x() - w.end.p_L.x() : NAN;
    const double rl = p.ok ? w.start.p_L.x() - p.points_L[kLeftExit].x() : NAN;
    const std::string message = !w.ok ? "wound analysis: " + w.message : p.message;
    csv << i << ',' << CsvField(s.tissue.material) << ',' << CsvField(est.value("outcome", "")) << ','
        << CsvField(est.value("stage", "")) << ',' << was.value("depth_fraction", 0.0) << ',' << p.ok << ','
        << p.depth_fraction << ',' << p.deepest_L.x() << ',' << rr << ',' << rl << ',' << CsvField(message) << "\n";
    std::cout << "trial " << i << " (" << s.tissue.material << "): " << std::fixed << std::setprecision(0)
              << (was_planned ? "was planned at " + std::to_string(std::lround(100.0 * was.value("depth_fraction", 0.0))) + " %"
                              : std::string("was not planned"))
              << "; now " << (p.ok ? "planned at " + std::to_string(std::lround(100.0 * p.depth_fraction)) + " %" : "refused: " + message);
    if (p.ok)
      std::cout << std::setprecision(3) << " (rims cleared by " << rr * 1e3 << " / " << rl * 1e3 << " mm)";
    std::cout << "\n";
    if (a.profiles && w.ok) {
      OutputFile prof_file(dir + "/profile_" + std::to_string(i) + ".csv");
      std::ostream& prof = prof_file.stream();
      prof << "x_L_m,height_m\n" << std::setprecision(9);
      for (std::size_t k = 0; k < w.height_m.size(); ++k) prof << w.x0_m + static_cast<double>(k) * w.step_m << ',' << w.height_m[k] << "\n";
      prof << "# start " << w.start.p_L.transpose() << " end " << w.end.p_L.transpose() << " deepest "
           << w.deepest.p_L.transpose() << "\n";
      if (p.ok || p.centre_L != Eigen::Vector2d::Zero()) {
        prof << "# centre " << p.centre_L.transpose() << " radius " << p.radius_m;
        for (int k = 0; k < 4; ++k) prof << ' ' << SuturePointName(k) << ' ' << p.points_L[k].transpose();
        prof << "\n";
      }
      prof_file.Commit();
    }
  }
  if (planned == 0) throw std::runtime_error(a.run.from + ": no trial with a wound volume (volumes/wound_<trial>.nrrd; run with --volumes)");
  csv_file.Commit();
  std::cout << ok << " of " << planned << " planned now (" << was_ok << " were)\nwrote " << dir << "/replan.csv\n";
}

const Register reg{{"replan",
                    "Analyse the wounds of a `run --volumes` folder again from their saved wound B-scans and plan "
                    "(this scenario's wound-analysis and planning keys)",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddRunFolderOptions(sub, &a->run);
                      sub->add_flag("--profiles", a->profiles, "write each wound's levelled layer and plan (profile_<trial>.csv)");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
