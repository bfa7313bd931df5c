// OCT speed: the A-scan processor alone, the synthetic scanner's parts, and
// end-to-end synthetic imaging (ray casting + synthesis + processing), in
// A-scans per second, on the default scene with the needle over the wound.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>

#include "sim/oct_sim.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/oct/oct.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/world.h"

namespace octsuture::sim {
namespace {

WorldOptions Placed(bool tissue) {
  WorldOptions o;
  o.tissue_placed = tissue;
  return o;
}

struct Bench {
  Scenario s;
  bool tissue;
  World world;
  const Workcell& w = world.workcell();
  SimOctScanner* scanner = &world.scanner();
  explicit Bench(bool with_tissue = true) : tissue(with_tissue), world(s, "(bench)", Placed(with_tissue)) {
    Pose X_ON = w.NominalX_ON(s);
    X_ON.translation().y() = 1.5e-3;
    JointVector q;
    SolveIk(w.robot, w.tool_link, world.truth().X_EN, w.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
    world.scene().SetJointPositions(q);
  }
  // the B-scan through the needle's plane, across the wound
  ScanPattern Bscan() const { return ScanPattern::Bscan(5e-3, 5e-3, 0.0, 10e-3, s.oct.samples.x()); }
};

Bench& B() {
  static Bench b;
  return b;
}
// the bare stage, as the calibration's views see it: most beams meet nothing
Bench& Bare() {
  static Bench b(false);
  return b;
}

void ProcessBscan(benchmark::State& state) {
  Bench& b = B();
  const ScanPattern p = b.Bscan();
  std::vector<std::uint16_t> raw;
  b.scanner->Acquire(p, [&](int, const std::uint16_t* sp, int n, const std::uint8_t*) { raw.assign(sp, sp + static_cast<size_t>(n) * b.scanner->sweep().k_samples); });
  ProcessorConfig pc = ProcessorConfig::FromScenario(b.s.oct);
  pc.threads = static_cast<int>(state.range(0));
  AscanProcessor proc(b.scanner->sweep(), pc);
  std::vector<std::uint8_t> out(static_cast<size_t>(p.ascans) * pc.depth_samples);
  for (auto _ : state) {
    proc.Process(raw.data(), p.ascans, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * p.ascans);
  state.counters["ascans_per_s"] = benchmark::Counter(static_cast<double>(state.iterations() * p.ascans), benchmark::Counter::kIsRate);
}
BENCHMARK(ProcessBscan)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// the same B-scan over the bare stage, one thread, with the scanner's
// noise-only flags (the counter: the fraction flagged; the needle, posed
// for the scene with the tissue, lies outside this B-scan): each flagged
// A-scan's floor drawn (1) or transformed (0)
void ProcessBareBscan(benchmark::State& state) {
  Bench& b = Bare();
  const ScanPattern p = b.Bscan();
  std::vector<std::uint16_t> raw;
  std::vector<std::uint8_t> flags;
  b.scanner->Acquire(p, [&](int, const std::uint16_t* sp, int n, const std::uint8_t* f) {
    raw.assign(sp, sp + static_cast<size_t>(n) * b.scanner->sweep().k_samples);
    flags.assign(f, f + n);
  });
  ProcessorConfig pc = ProcessorConfig::FromScenario(b.s.oct);
  pc.threads = 1;
  pc.noise_floor_shortcut = state.range(0) != 0;
  AscanProcessor proc(b.scanner->sweep(), pc);
  std::vector<std::uint8_t> out(static_cast<size_t>(p.ascans) * pc.depth_samples);
  for (auto _ : state) {
    proc.Process(raw.data(), p.ascans, out.data(), flags.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * p.ascans);
  state.counters["noise_only_fraction"] =
      static_cast<double>(std::count(flags.begin(), flags.end(), 1)) / static_cast<double>(flags.size());
  state.counters["ascans_per_s"] = benchmark::Counter(static_cast<double>(state.iterations() * p.ascans), benchmark::Counter::kIsRate);
}
BENCHMARK(ProcessBareBscan)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void TraceAscan(benchmark::State& state) {
  Bench& b = B();
  const ScanPattern p = b.Bscan();
  int a = 0;
  for (auto _ : state) {
    BeamEvents ev = b.scanner->Trace(p.Lateral(a++ % p.ascans, 0));
    benchmark::DoNotOptimize(ev);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(TraceAscan)->Unit(benchmark::kMicrosecond);

void SynthesizeAscan(benchmark::State& state) {
  Bench& b = B();
  const ScanPattern p = b.Bscan();
  std::vector<BeamEvents> evs;
  for (int a = 0; a < p.ascans; ++a) evs.push_back(b.scanner->Trace(p.Lateral(a, 0)));
  SpectrumSynthesizer syn(b.scanner->sweep(), b.s.oct.sweep);
  auto scratch = syn.NewScratch();
  std::vector<std::uint16_t> out(b.scanner->sweep().k_samples);
  int a = 0;
  for (auto _ : state) {
    syn.Synthesize(evs[a % p.ascans], static_cast<std::uint64_t>(a), *scratch, out.data());
    ++a;
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(SynthesizeAscan)->Unit(benchmark::kMicrosecond);

// ray casting + synthesis + processing, 2 threads, B-scan by B-scan: 100
// full-width B-scans (a seventh of the default volume) through the needle and the wound
void EndToEndBscan(benchmark::State& state) {
  Bench& b = B();
  const ScanPattern p = ScanPattern::Region(0.0, 10e-3, 4e-3, 7e-3, b.s.oct.samples.x(), 100);
  const ProcessorConfig pc = ProcessorConfig::FromScenario(b.s.oct);
  b.scanner->set_threads(2);
  for (auto _ : state) {
    const Volume8 v = ScanVolume(*b.scanner, p, pc, b.w.X_WO);
    benchmark::DoNotOptimize(v.voxels.data());
  }
  state.SetItemsProcessed(state.iterations() * p.ascans * p.bscans);
  state.counters["ascans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * p.ascans * p.bscans), benchmark::Counter::kIsRate);
}
BENCHMARK(EndToEndBscan)->Unit(benchmark::kMillisecond)->UseRealTime();

// the scanner alone (ray casting + synthesis, 2 threads), spectra discarded
void AcquireOnly(benchmark::State& state) {
  Bench& b = B();
  const ScanPattern p = ScanPattern::Region(0.0, 10e-3, 4e-3, 7e-3, b.s.oct.samples.x(), 100);
  b.scanner->set_threads(static_cast<int>(state.range(0)));
  for (auto _ : state) b.scanner->Acquire(p, [](int, const std::uint16_t* sp, int, const std::uint8_t*) { benchmark::DoNotOptimize(sp); });
  b.scanner->set_threads(2);
  state.counters["ascans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * p.ascans * p.bscans), benchmark::Counter::kIsRate);
}
BENCHMARK(AcquireOnly)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// a full default volume over the bare stage (as a calibration's
// whole-volume view), 2 threads: noise floors drawn (1) or transformed (0)
void BareVolume(benchmark::State& state) {
  Bench& b = Bare();
  const ScanPattern p = ScanPattern::Volume(b.s.oct);
  ProcessorConfig pc = ProcessorConfig::FromScenario(b.s.oct);
  pc.noise_floor_shortcut = state.range(0) != 0;
  b.scanner->set_threads(2);
  for (auto _ : state) {
    const Volume8 v = ScanVolume(*b.scanner, p, pc, b.w.X_WO);
    benchmark::DoNotOptimize(v.voxels.data());
  }
  state.counters["ascans_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * p.ascans * p.bscans), benchmark::Counter::kIsRate);
}
BENCHMARK(BareVolume)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace octsuture::sim

BENCHMARK_MAIN();
