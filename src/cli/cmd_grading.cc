// octsuture grading: the OCT grader measured on scripted stitches whose track
// is known (sim::GradeScriptedStitch): per stitch the four crossings found
// from the region volume against the true relaxed crossings.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>

#include "common.h"
#include "octsuture/output_file.h"
#include "grading_picture.h"
#include "sim/insertion.h"
#include "octsuture/progress.h"
#include "sim/trial.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  StudyArgs study;
  bool rigid = false;
  std::vector<double> plan_offset_um{80.0, -56.0, 24.0};
  double tolerance_m = 30e-6;
  int pictures = 0;
};

void Run(const Args& a) {
  const Scenario base = LoadFromArgs(a.common);
  const std::string dir = PrepareOutDir(a.common, "grading", base);
  const Eigen::Vector3d offset(a.plan_offset_um[0] * 1e-6, a.plan_offset_um[1] * 1e-6, a.plan_offset_um[2] * 1e-6);
  OutputFile csv_file(dir + "/grading.csv");
  std::ostream& csv = csv_file.stream();
  csv << "i,seed,material,shape,width_m,depth_m,roll_rad,pitch_rad,ok,message,thread_points_right,thread_points_left";
  for (int k = 0; k < 4; ++k) {
    const std::string n = SuturePointName(k);
    csv << ",error_" << n << "_m,error_" << n << "_x_m,error_" << n << "_y_m,error_" << n << "_z_m";
  }
  csv << "\n" << std::setprecision(9);
  std::vector<double> errors[4];
  int ok = 0;
  Progress progress("grading", a.study.trials);
  for (int i = a.study.start; i < a.study.start + a.study.trials; ++i) {
    Scenario s = TrialScenario(base, a.study, i);
    if (a.rigid) s.errors.tissue_deformation = false;
    SutureGradingOptions grading = ProcedureOptions::FromScenario(s).grading;  // the scenario's beliefs
    const sim::ScriptedGrade r = sim::GradeScriptedStitch(s, offset, grading);
    ok += r.ok;
    csv << i << ',' << s.seed << ',' << s.tissue.material << ',' << s.wound.shape << ',' << s.wound.width_m << ','
        << s.wound.depth_m << ',' << s.scene.tissue_block.rpy_rad.x() << ',' << s.scene.tissue_block.rpy_rad.y() << ','
        << r.ok << ',' << CsvField(r.message) << ',' << r.grade.thread_points[0] << ',' << r.grade.thread_points[1];
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d e = r.ok ? Eigen::Vector3d(r.grade.points_O[k] - r.stitch.account.p_O_relaxed[k])
                                     : Eigen::Vector3d::Constant(NAN);
      if (r.ok) errors[k].push_back(e.norm());
      csv << ',' << e.norm() << ',' << e.x() << ',' << e.y() << ',' << e.z();
    }
    csv << "\n";
    csv_file.Flush();
    if (i - a.study.start < a.pictures && r.volume.ascans > 0)
      GradingPicture(r.volume, r.grade, r.plan.points_O, r.stitch.ok ? &r.stitch.account.p_O_relaxed : nullptr,
                     dir + "/grading_" + std::to_string(i) + ".png");
    progress.Update(i - a.study.start + 1);
  }
  progress.Finish();
  auto stats = [&](const std::vector<double>& v) {
    if (v.empty()) return nlohmann::json{{"n", 0}};
    double mx = 0.0;
    int over = 0;
    for (double x : v) mx = std::max(mx, x), over += x > a.tolerance_m;
    return nlohmann::json{{"n", v.size()}, {"rms_m", Rms(v)}, {"max_m", mx}, {"over_tolerance", over}};
  };
  std::vector<double> all;
  for (const auto& e : errors) all.insert(all.end(), e.begin(), e.end());
  nlohmann::json j = {{"material", base.tissue.material}, {"trials", a.study.trials}, {"ok", ok},
                      {"random_wounds", a.study.random_wounds}, {"rigid", a.rigid}, {"plan_offset_um", a.plan_offset_um},
                      {"tolerance_m", a.tolerance_m}, {"local_reach_m", base.grading.options.local_reach_m}, {"all_points", stats(all)}};
  for (int k = 0; k < 4; ++k) j["points"][SuturePointName(k)] = stats(errors[k]);
  csv_file.Commit();
  WriteFileAtomically(dir + "/grading.json", j.dump(2) + "\n");
  const auto sa = stats(all);
  std::cout << a.study.trials << " graded stitches (" << base.tissue.material << (a.rigid ? ", rigid tissue" : "") << "): " << ok
            << " graded\n";
  if (sa["n"] != 0)
    std::cout << std::fixed << std::setprecision(1) << "  grader against the truth, " << sa["n"].get<int>()
              << " points: RMS " << sa["rms_m"].get<double>() * 1e6 << " um, max " << sa["max_m"].get<double>() * 1e6
              << " um, " << sa["over_tolerance"].get<int>() << " above " << a.tolerance_m * 1e6 << " um\n";
  std::cout << "wrote " << dir << "/grading.csv and grading.json\n";
}

const Register reg{{"grading", "Measure the OCT grader on scripted stitches whose track is known",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddStudyOptions(sub, &a->study, "stitch", 10, true, false);
                      sub->add_flag("--rigid", a->rigid, "the tissue does not deform: the suture lies on the tip's circle (a known circular track)");
                      sub->add_option("--plan-offset", a->plan_offset_um, "the plan the grader is told, moved from the true track by X,Y,Z (um, O)")
                          ->expected(3)->delimiter(',')->capture_default_str();
                      sub->add_option("--pictures", a->pictures,
                                      "write grading_<i>.png for the first N stitches: the thread found (cyan), circles and the line across the gap (orange), "
                                      "planned (white), found (magenta), true (green)")
                          ->capture_default_str()
                          ->check(CLI::NonNegativeNumber);
                      sub->add_option("--tolerance", a->tolerance_m, "count points farther off than this (m)")->capture_default_str()
                          ->check(CLI::PositiveNumber);
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
