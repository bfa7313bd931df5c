// octsuture insertions: many scripted stitches in the simulated world, with
// random wounds, tilts and grasps: stability and how far the tissue carries
// the four crossing points.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <numbers>
#include <random>

#include "common.h"
#include "octsuture/output_file.h"
#include "sim/insertion.h"
#include "octsuture/progress.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  StudyArgs study;
  sim::InsertionOptions insertion;
};

void Run(const Args& a) {
  const Scenario base = LoadFromArgs(a.common);
  const std::string dir = PrepareOutDir(a.common, "insertions", base);
  OutputFile csv_file(dir + "/insertions.csv");
  std::ostream& csv = csv_file.stream();
  csv << "i,seed,shape,width_m,depth_m,roll_rad,pitch_rad,ok,finite,message,wall_s,depth_fraction,rim_clearance_m,crossings,max_track_displacement_m,max_force_n,max_untracked_penetration_m,untracked_sigma_m,untracked_time_s,untracked_tip,unconverged_contact_solves";
  const char* names[] = {"right_bite", "right_exit", "left_bite", "left_exit"};
  for (const char* n : names) csv << ",moved_" << n << "_m,vs_rigid_" << n << "_m";
  csv << "\n" << std::setprecision(9);
  std::vector<double> moved[4], vs_rigid[4], walls;
  int ok = 0, finite = 0, made = 0;  // made: a depth was found (else "no stitch", the reason recorded)
  std::map<size_t, int> by_crossings;  // crossings per stitch → stitches
  nlohmann::json stitches = nlohmann::json::array();
  Progress progress("insertions", a.study.trials);
  for (int i = a.study.start; i < a.study.start + a.study.trials; ++i) {
    const Scenario s = TrialScenario(base, a.study, i);
    sim::World world(s, a.common.scenario_path);
    const sim::InsertionResult r = sim::RunInsertion(world, a.insertion);
    // the same stitch in a rigid tissue: where the tip would have crossed
    Scenario rigid_s = s;
    rigid_s.errors.tissue_deformation = false;
    rigid_s.errors.repeatability = false;
    sim::World rigid_world(rigid_s, a.common.scenario_path);
    const sim::InsertionResult rr = sim::RunInsertion(rigid_world, a.insertion);
    const sim::StitchAccount& st = r.account;
    ++by_crossings[st.crossings.size()];
    {
      nlohmann::json cj = nlohmann::json::array();
      for (size_t k = 0; k < st.crossings.size(); ++k) {
        const sim::Crossing& c = st.crossings[k];
        cj.push_back({{"entry", c.entry}, {"time_s", c.time_s}, {"move", st.crossing_move[k]},
                      {"X_T_m", {c.X_T.x(), c.X_T.y(), c.X_T.z()}}, {"p_T_m", {c.p_T.x(), c.p_T.y(), c.p_T.z()}}});
      }
      stitches.push_back({{"i", i}, {"seed", s.seed}, {"ok", r.ok}, {"message", r.message}, {"crossings", cj}});
    }
    ok += r.ok;
    made += r.depth_fraction > 0.0;
    finite += st.finite;
    walls.push_back(r.wall_time_s);
    csv << i << ',' << s.seed << ',' << s.wound.shape << ',' << s.wound.width_m << ',' << s.wound.depth_m << ','
        << s.scene.tissue_block.rpy_rad.x() << ',' << s.scene.tissue_block.rpy_rad.y() << ',' << r.ok << ',' << st.finite
        << ',' << CsvField(r.message) << ',' << r.wall_time_s << ',' << r.depth_fraction << ',' << r.rim_clearance_m << ',' << st.crossings.size() << ','
        << st.max_track_displacement_m << ',' << st.max_force_n << ',' << st.max_untracked_penetration_m
        << ',' << st.untracked_sigma_m << ',' << st.untracked_time_s << ',' << st.untracked_tip << ','
        << st.unconverged_contact_solves;
    for (int k = 0; k < 4; ++k) {
      const bool have = r.ok && rr.ok;
      const double mv = have ? (st.p_O_crossing[k] - st.p_O_relaxed[k]).norm() : NAN;
      const double vr = have ? (st.p_O_relaxed[k] - rr.account.p_O_relaxed[k]).norm() : NAN;
      if (have) moved[k].push_back(mv), vs_rigid[k].push_back(vr);
      csv << ',' << mv << ',' << vr;
    }
    csv << "\n";
    csv_file.Flush();
    progress.Update(i - a.study.start + 1);
  }
  progress.Finish();
  auto stats = [](const std::vector<double>& v) {
    if (v.empty()) return nlohmann::json{{"n", 0}};
    double sum = 0.0, mx = 0.0;
    for (double x : v) sum += x, mx = std::max(mx, x);
    return nlohmann::json{{"n", v.size()}, {"mean_m", sum / static_cast<double>(v.size())}, {"max_m", mx}};
  };
  nlohmann::json j = {{"material", base.tissue.material}, {"trials", a.study.trials}, {"random_wounds", a.study.random_wounds}, {"ok", ok}, {"made", made}, {"finite", finite},
                      {"wall_time_s", stats(walls)}};
  for (const auto& [n, c] : by_crossings) j["stitches_by_crossings"][std::to_string(n)] = c;
  j["stitches"] = stitches;
  for (int k = 0; k < 4; ++k) {
    j["moved_by_the_needle"][names[k]] = stats(moved[k]);
    j["relaxed_vs_rigid"][names[k]] = stats(vs_rigid[k]);
  }
  csv_file.Commit();
  WriteFileAtomically(dir + "/insertions.json", j.dump(2) + "\n");
  std::cout << a.study.trials << " insertions (" << base.tissue.material << "): " << made << " made (the rest: no stitch, "
            << "the reason in the CSV), " << ok << " one track, " << finite
            << " free of NaN/inf; crossings per stitch:";
  for (const auto& [n, c] : by_crossings) std::cout << ' ' << n << " × " << c;
  std::cout << "\n";
  for (int k = 0; k < 4; ++k) {
    const auto sm = stats(moved[k]), sr = stats(vs_rigid[k]);
    if (sm["n"] == 0) continue;
    std::cout << std::fixed << std::setprecision(1) << "  " << std::setw(10) << names[k]
              << ": carried by the needle mean " << sm["mean_m"].get<double>() * 1e6 << " um, max "
              << sm["max_m"].get<double>() * 1e6 << " um; relaxed vs rigid-tissue crossing mean "
              << sr["mean_m"].get<double>() * 1e6 << " um, max " << sr["max_m"].get<double>() * 1e6 << " um\n";
  }
  std::cout << "wrote " << dir << "/insertions.csv and insertions.json\n";
}

const Register reg{{"insertions", "Run many scripted stitches (random wounds, tilts, grasps): stability and crossing-point motion",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddStudyOptions(sub, &a->study, "stitch", 10, true, false);
                      sub->add_option("--depth-fraction", a->insertion.depth_fraction,
                                      "the depth the stitch aims at, as a fraction of the wound's depth (it goes "
                                      "shallower in steps of 0.1, down to planning.plan.min_depth_fraction, where "
                                      "the driver would reach the tissue or the circle would come out too near a rim)")
                          ->default_val(a->insertion.depth_fraction)
                          ->check(CLI::Range(0.3, 1.0));
                      sub->add_flag_callback("--inside-planner-limits", [a] { a->insertion.planner_limits = false; },
                                             "make the stitch however near a rim its circle comes out, and down to "
                                             "30 % depth (a sweep across the planner's margins)");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
