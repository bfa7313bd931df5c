// Wall time of one whole trial of the default scenario (scenarios/default.yaml,
// full resolution, the error sources it switches on) per material, on every core, with
// the per-stage split as counters in seconds: calibration (and, within it,
// the views' scans, segmentation and registration, the jog's scans, the
// planning and the arm's moves), the wound scan and
// analysis, the plan and joint path, the execution (and, within it, the
// wait for the tissue's factorisation), the grading scan and grade. The stages run once per material (a trial takes about a minute).
// The second argument 0 switches off the error sources beyond the grasp,
// the arm's repeatability and the tissue's deformation (the arm's kinematic
// accuracy, the servo's tracking, the scanner's geometry, the tissue's group
// index, the needle's manufacture and its load, the tissue's settling, the
// wound's variation); 1 keeps the default scenario's, every one on at its
// documented magnitude: the cost of the imperfect bench.
#include <benchmark/benchmark.h>

#include "sim/trial.h"

namespace octsuture::sim {
namespace {

void BM_Trial(benchmark::State& state) {
  Scenario s = LoadScenario(OCTSUTURE_SOURCE_DIR "/scenarios/default.yaml");
  s.tissue.material = state.range(0) == 0 ? "phantom" : "porcine_skin";
  if (state.range(1) == 0) s = ExactBench(s);
  TrialRecord r;
  for (auto _ : state) {
    r = RunTrial(s, "scenarios/default.yaml");
    if (!r.complete()) state.SkipWithError(("the trial did not complete: " + r.message).c_str());
  }
  const ProcedureRecord& e = r.estimates;
  double scan = 0.0, segment = 0.0, icp = 0.0;
  long ascans = 0;
  for (const CalibrationViewRecord& v : e.calibration.views) {
    scan += v.scan_s, segment += v.segment_s, icp += v.icp_s;
    if (!v.scan_reused) ascans += static_cast<long>(v.pattern.ascans) * v.pattern.bscans;  // (the last pattern scanned)
  }
  state.SetLabel(s.tissue.material + (state.range(1) == 1 ? ", every error source on" : ", the bench's added sources off"));
  state.counters["calibrate_s"] = e.calibrate_s;
  state.counters["calibrate_views_scan_s"] = scan;
  state.counters["calibrate_views_segment_s"] = segment;
  state.counters["calibrate_views_icp_s"] = icp;
  state.counters["calibrate_views_ascans"] = static_cast<double>(ascans);
  state.counters["calibrate_jog_s"] = e.calibration.jog_s;
  state.counters["calibrate_jog_ascans"] = static_cast<double>(e.calibration.jog_ascans);
  state.counters["calibrate_plan_s"] = e.calibration.plan_s;
  state.counters["calibrate_move_s"] = e.calibration.move_s;
  state.counters["analyse_s"] = e.analyse_s;
  state.counters["plan_s"] = e.plan_s;
  state.counters["execute_s"] = e.execute_s;
  state.counters["execute_factorisation_wait_s"] = r.factorisation_wait_s;
  state.counters["grade_s"] = e.grade_s;
  state.counters["procedure_s"] = e.wall_s;
}
BENCHMARK(BM_Trial)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

}  // namespace
}  // namespace octsuture::sim

BENCHMARK_MAIN();
