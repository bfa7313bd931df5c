// A whole trial over the bench's path — the EGM link over UDP on the
// loopback to `octsuture fake-egm` in a process of its own, moving the
// simulated world's arm over the plant's wire, and the digitizer path on a
// board fed by the world's scanner — against the same seed on the simulated
// backend, at test resolution on the exact bench; and the fake in its own
// process moving the world's arm as the fake on a thread does.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "hil/cycle_log.h"
#include "sim/simulated_bench.h"
#include "sim/trial.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

// the four points' true crossings against the plan: the bench path's RMS
// difference from the simulated backend's, over the four (the bound)
constexpr double kSameTrial_m = 20e-6;
// one motion's end, over the bench's path (either fake) and on the simulated
// backend: the arm at rest is put on its goal to the last bits that the
// controller's degrees carry (a few roundings from the goal), the same bits
// whichever moved it
constexpr double kAtGoal_rad = 1e-14;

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
  b.hil.egm.fake = "process";
  b.hil.safety.watchdog_s = 30.0;  // the simulated world is not real-time: a step may take seconds of wall time
  TrialOptions opt;
  opt.egm_log = std::string(OCTSUTURE_BINARY_DIR) + "/simulated_bench_trial.log";
  opt.fake_egm_program = OCTSUTURE_CLI;
  std::filesystem::remove(opt.egm_log);
  std::filesystem::remove(opt.egm_log + ".fake-egm.txt");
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
  // and the controller was the fake-egm process, on the world's arm
  std::ifstream fake(opt.egm_log + ".fake-egm.txt");
  const std::string said((std::istreambuf_iterator<char>(fake)), std::istreambuf_iterator<char>());
  EXPECT_NE(said.find("moving the simulated world's arm at 127.0.0.1:"), std::string::npos) << said;
}

// The same motion with the fake controller on a thread, as a process of its
// own, and on the simulated backend's arm: the world's arm rests at the same
// place to the last bit, the motion's goal, whichever moved it, and reads
// the same in the controller's degrees (so that the scans after it see the
// same world, and the procedure reads the same joints, on either backend)
TEST(SimulatedBench, AMotionEndsAtTheSameRestOnEitherBackendWithEitherFake) {
  Scenario s = octsuture::testing::ExactBench({});
  s.backend = "hil";
  s.hil.world = "simulated";
  s.hil.safety.watchdog_s = 30.0;
  const char* how[3] = {"thread", "process", "the simulated backend"};
  JointVector end[3];
  for (int k = 0; k < 3; ++k) {
    WorldOptions wo;
    wo.tissue_placed = false;
    World world(s, "(test)", wo);
    JointTrajectory t;
    t.t_s = {0.0, 0.4};
    t.q_rad = {world.arm().JointPositions(), world.arm().JointPositions()};
    t.q_rad[1][0] += 0.05;
    t.q_rad[1][4] -= 0.05;
    if (k < 2) {
      s.hil.egm.fake = how[k];
      SimulatedBenchOptions o;
      o.fake_program = OCTSUTURE_CLI;
      SimulatedBench bench(world, s, o);
      bench.arm().Execute(t);
      EXPECT_EQ(bench.FakeTrouble(), "") << how[k];
    } else {
      world.arm().Execute(t);
    }
    end[k] = world.arm().JointPositions();
    EXPECT_LT((end[k] - t.q_rad[1]).cwiseAbs().maxCoeff(), kAtGoal_rad) << how[k];
    for (int j = 0; j < 6; ++j) EXPECT_EQ(JointDegToRad(JointRadToDeg(end[k][j])), end[k][j]) << how[k] << ", joint " << j + 1;
  }
  for (int k = 1; k < 3; ++k) {
    std::cout << "the world's arm after the motion, " << how[k] << " against the fake on a thread: "
              << (end[k] - end[0]).cwiseAbs().maxCoeff() << " rad apart at most\n";
    EXPECT_TRUE(end[k] == end[0]) << std::setprecision(17) << "thread " << end[0].transpose() << "\n"
                                  << how[k] << " " << end[k].transpose();
  }
}

// a fake controller's process that ends at once: the link's error names it
// and its exit, and the wire that no controller came to
TEST(SimulatedBench, AFakeProcessThatExitsIsNamedInTheLinksError) {
  Scenario s = octsuture::testing::ExactBench({});
  s.backend = "hil";
  s.hil.world = "simulated";
  s.hil.egm.connect_timeout_s = 0.5;
  WorldOptions wo;
  wo.tissue_placed = false;
  World world(s, "(test)", wo);
  SimulatedBenchOptions o;
  o.fake_program = "/bin/false";
  SimulatedBench bench(world, s, o);
  try {
    bench.arm().JointPositions();
    ADD_FAILURE() << "the link found a controller";
  } catch (const std::runtime_error& e) {
    const std::string said = e.what();
    EXPECT_NE(said.find("exited with status 1"), std::string::npos) << said;
  }
  // a program that is not there
  o.fake_program = "/nonexistent/octsuture";
  EXPECT_THROW(SimulatedBench(world, s, o), std::runtime_error);
}

}  // namespace
}  // namespace octsuture::sim
