// Wall time of one full scripted insertion (approach, stitch, withdrawal,
// relaxation) per material, on the default tissue mesh, the world's set-up included.
// For the one-core figure run it with OPENBLAS_NUM_THREADS=1.
#include <benchmark/benchmark.h>

#include "sim/insertion.h"

namespace octsuture::sim {
namespace {

void BM_FullInsertion(benchmark::State& state) {
  Scenario s;
  s.tissue.material = state.range(0) == 0 ? "phantom" : "porcine_skin";
  int crossings = 0, nodes = 0;
  for (auto _ : state) {
    World world(s, "(defaults)");
    const InsertionResult r = RunInsertion(world);
    if (!r.ok) state.SkipWithError(r.message.c_str());
    crossings = static_cast<int>(r.account.crossings.size());
    nodes = world.tissue().grid().num_nodes();
  }
  state.SetLabel(s.tissue.material);
  state.counters["crossings"] = crossings;
  state.counters["fem_nodes"] = nodes;
}
BENCHMARK(BM_FullInsertion)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
}  // namespace octsuture::sim

BENCHMARK_MAIN();
