// Speed of the trial's image work: wound analysis of one full-size B-scan
// (800 A-scans × 1327 depth pixels, the paper's) by AMAL and by the shortest
// path, pinned to one core (the scanner delivers 125 B-scans a second).
#include <benchmark/benchmark.h>

#include <sched.h>

#include "octsuture/perception/wound_analysis.h"
#include "sim/world.h"

namespace octsuture::sim {
namespace {

// The default scenario's wound, one B-scan across the middle of the field,
// the arm turned away.
struct WoundBscan {
  Scenario s;
  Volume8 v;
  WoundBscan() {
    World world(s, "(benchmark)");
    JointVector q = s.robot.q_home_rad;
    q[0] += 1.0;
    world.scene().SetJointPositions(q);
    const auto& fov = s.oct.field_of_view_m;
    v = ScanVolume(world.scanner(), ScanPattern::Bscan(0.5 * fov.x(), 0.5 * fov.z(), 0.0, fov.x(), s.oct.samples.x()),
                   ProcessorConfig::FromScenario(s.oct), world.workcell().X_WO);
  }
};

const WoundBscan& TheBscan() {
  static const WoundBscan b;
  return b;
}

void PinToOneCore() {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  sched_setaffinity(0, sizeof set, &set);
}

void BM_AnalyzeWound(benchmark::State& state) {
  const WoundBscan& b = TheBscan();
  PinToOneCore();
  WoundAnalysisOptions o;
  o.search = state.range(0) == 0 ? LayerSearch::kAmal : LayerSearch::kShortestPath;
  int settled = 0;
  bool ok = true;
  for (auto _ : state) {
    const WoundAnalysis r = AnalyzeWound(b.v, 0, o);
    settled = r.settled_nodes;
    ok = ok && r.ok;
    benchmark::DoNotOptimize(r.depth_m);
  }
  state.SetLabel(std::string(LayerSearchName(o.search)) + (ok ? "" : " (no wound found)"));
  state.counters["settled_nodes"] = settled;
  state.counters["bscans_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AnalyzeWound)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace octsuture::sim

BENCHMARK_MAIN();
