// A whole trial over the bench's path — the EGM link over UDP on the
// loopback to the fake controller moving the simulated world's arm, and the
// digitizer path on a board fed by the world's scanner — against the same
// seed on the simulated backend, at test resolution on the exact bench.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>

#include "hil/cycle_log.h"
#include "sim/trial.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

// the four points' true crossings against the plan: the bench path's RMS
// difference from the simulated backend's, over the four (the bound)
constexpr double kSameTrial_m = 20e-6;

TEST(SimulatedBench, AWholeTrialOverTheBenchPathMatchesTheSimulatedBackend) {
  Scenario s = octsuture::testing::ExactBench({});
  s.oct.samples = Eigen::Vector3i(400, 1327, 360);
  s.calibration.views = 6;
  s = StitchScenario(s, 0);
  const TrialRecord sim = RunTrial(s, "(test)");
  ASSERT_TRUE(sim.complete()) << TrialOutcomeName(sim.outcome) << ": " << sim.message;

  Scenario b = s;
  b.backend = "hil";
  b.hil.world = "simulated";
  b.hil.safety.watchdog_s = 30.0;  // the simulated world is not real-time: a step may take seconds of wall time
  TrialOptions opt;
  opt.egm_log = std::string(OCTSUTURE_BINARY_DIR) + "/simulated_bench_trial.log";
  std::filesystem::remove(opt.egm_log);
  const TrialRecord bench = RunTrial(b, "(test)", opt);
  ASSERT_TRUE(bench.complete()) << TrialOutcomeName(bench.outcome) << ": " << bench.message;

  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d d = bench.evaluation.truth_error_O[i] - sim.evaluation.truth_error_O[i];
    std::cout << SuturePointName(i) << ": simulated backend " << sim.evaluation.truth_error_O[i].norm() * 1e3
              << " mm, bench path " << bench.evaluation.truth_error_O[i].norm() * 1e3 << " mm, apart "
              << d.norm() * 1e3 << " mm\n";
    sum += d.squaredNorm();
  }
  EXPECT_LT(std::sqrt(sum / 4.0), kSameTrial_m);
  // the procedure's motions went over the link: its log holds them, each ended at its end
  const auto log = hil::ReadCycleLog(opt.egm_log);
  long done = 0, cycles = 0, stops = 0;
  for (const auto& r : log) {
    done += r.event == hil::CycleEvent::kDone;
    cycles += r.event == hil::CycleEvent::kCycle;
    stops += r.event == hil::CycleEvent::kWatchdog || r.event == hil::CycleEvent::kRefused ||
             r.event == hil::CycleEvent::kTracking || r.event == hil::CycleEvent::kControllerStop;
  }
  EXPECT_GT(done, 10);
  EXPECT_GT(cycles, 1000);
  EXPECT_EQ(stops, 0);
}

}  // namespace
}  // namespace octsuture::sim
