// The EGM link's cycle: from an EgmRobot arriving to its EgmSensor leaving,
// over the loopback.  A controller stand-in plays ping-pong with the link as
// fast as the link answers (each message's clock 4 ms on from the last, so
// that the link streams one setpoint per message): the round trip, from the
// stand-in's send to the reply's arrival, bounds the link's latency from
// above (both kernels' UDP paths are in it).  The link streams one long
// motion with its supervisor and its cycle log on; the program's
// allocations are counted over the timed cycles (replaced operator new).
//
//   egm_benchmark --benchmark_out=results/bench/egm_benchmark.json --benchmark_out_format=json
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include "hil/egm_arm.h"
#include "hil/egm_stream.h"
#include "octsuture/scenario.h"

#include "count_allocations.h"

namespace octsuture::hil {
namespace {

void BM_EgmCycle(benchmark::State& state) {
  const long cycles = state.range(0);
  const RobotModel model = RobotModel::FromUrdfFile(ProjectPath("models/irb120/irb120_suturing.urdf"));
  EgmLinkOptions l;
  l.local = UdpEndpoint{0x7F000001u, 0};
  l.log_path = (std::filesystem::temp_directory_path() / "octsuture_egm_benchmark.log").string();
  l.safety.watchdog_s = 1.0;  // the stand-in is not clocked
  // a motion of `cycles` setpoints (and the ramps'): joint 1 by 0.5 rad
  const JointVector q0 = (JointVector() << 0.0, 0.2, 0.1, 0.0, 0.6, 0.0).finished();
  JointTrajectory t;
  t.t_s = {0.0, static_cast<double>(cycles) * l.safety.cycle_s};
  t.q_rad = {q0, q0};
  t.q_rad[1][0] += 0.5;
  std::vector<double> rtt_ms;
  rtt_ms.reserve(static_cast<size_t>(cycles) + 2000);
  long allocations = 0;
  for (auto _ : state) {
    EgmArm arm(model, l);
    UdpSocket controller(UdpEndpoint{0x7F000001u, 0});
    const UdpEndpoint link{0x7F000001u, arm.port()};
    EgmCodec codec;
    EgmRobotMessage m;
    m.has_seqno = m.has_tm = m.has_feedback = true;
    m.motors = EgmMotors::kOn, m.mci = EgmMci::kRunning, m.rapid = EgmRapid::kRunning;
    for (int j = 0; j < 6; ++j) m.feedback_deg[j] = RadToEgmDeg(q0[j]);
    uint8_t out[kEgmMaxDatagram], in[kEgmMaxDatagram + 1];
    std::string why;
    why.reserve(256);
    std::atomic<bool> done{false};
    std::thread motion([&] {
      arm.JointPositions();
      arm.Execute(t);
      done = true;
    });
    uint32_t seq = 0;
    long answered = 0, before = 0;
    rtt_ms.clear();
    while (!done) {
      m.seqno = seq++;
      m.tm_ms = m.seqno * 4;
      const size_t n = codec.EncodeRobot(m, out, sizeof out, &why);
      const auto sent = std::chrono::steady_clock::now();
      controller.SendTo(out, n, link);
      const long r = controller.Receive(in, sizeof in, 0.05, nullptr);
      const auto back = std::chrono::steady_clock::now();
      if (r < 0) continue;  // (between motions the link answers every message too)
      EgmSensorMessage s;
      if (!codec.DecodeSensor(in, static_cast<size_t>(r), &s, &why)) state.SkipWithError(why.c_str());
      m.feedback_deg = s.joints_deg;  // an arm that follows exactly
      if (++answered == 1000) before = octsuture::testing::Allocations().load();  // warm: the motion under way
      if (answered > 1000 && rtt_ms.size() < rtt_ms.capacity())
        rtt_ms.push_back(std::chrono::duration<double, std::milli>(back - sent).count());
    }
    allocations = octsuture::testing::Allocations().load() - before;
    motion.join();
  }
  std::sort(rtt_ms.begin(), rtt_ms.end());
  auto q = [&](double f) { return rtt_ms.empty() ? 0.0 : rtt_ms[static_cast<size_t>(f * static_cast<double>(rtt_ms.size() - 1))]; };
  state.counters["cycles_timed"] = static_cast<double>(rtt_ms.size());
  state.counters["round_trip_p50_ms"] = q(0.5);
  state.counters["round_trip_p99_ms"] = q(0.99);
  state.counters["round_trip_p999_ms"] = q(0.999);
  state.counters["round_trip_max_ms"] = rtt_ms.empty() ? 0.0 : rtt_ms.back();
  // the stand-in's part included (it allocates nothing either), the last
  // cycles' motion end and Execute's return included
  state.counters["allocations_in_timed_cycles"] = static_cast<double>(allocations);
}
BENCHMARK(BM_EgmCycle)->Arg(100000)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace octsuture::hil

BENCHMARK_MAIN();
