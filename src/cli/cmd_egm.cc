// octsuture fake-egm: a fake IRB 120 controller on EGM, in its own process,
// for the bench's software without a robot (hil/fake_egm.h).
// octsuture egm-log: the EGM link's cycle log, summarised or as CSV.
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <iomanip>
#include <iostream>
#include <map>
#include <thread>

#include "common.h"
#include "hil/cycle_log.h"
#include "hil/egm_stream.h"
#include "hil/fake_egm.h"
#include "hil/plant_wire.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/output_file.h"

namespace octsuture::cli {
namespace {

std::atomic<bool> g_quit{false};
extern "C" void OnSignal(int) { g_quit = true; }

struct FakeArgs {
  std::string scenario = ProjectPath("scenarios/default.yaml");
  std::string host = "127.0.0.1";
  int port = 6510;
  std::string world_host = "127.0.0.1";
  int world_port = 0;  // 0: its own model of the arm
  bool comm_timeout_given = false;
  double speed_scale = 1.0;
  double filter_ms = 8.0, jitter_ms = 0.0, silence_ms = 0.0;
  hil::FakeEgmOptions o;
};

int RunFake(FakeArgs a) {
  hil::FakeEgmOptions o = a.o;
  o.link = hil::ParseUdpEndpoint(a.host, a.port, "--link-host/--link-port");
  std::unique_ptr<hil::RemotePlant> world;
  std::string arm;
  if (a.world_port > 0) {
    // the simulated world's arm, from the arm's side of the wire: where it
    // is, its limits; the world steps as fast as it can, not in real time
    const hil::UdpEndpoint at = hil::ParseUdpEndpoint(a.world_host, a.world_port, "--world-host/--world-port");
    world = std::make_unique<hil::RemotePlant>(at, 10.0, 120.0);
    const hil::PlantDescription d = world->Describe();
    o.q0_rad = d.q_rad;
    o.lower_rad = d.lower_rad;
    o.upper_rad = d.upper_rad;
    o.max_speed_rad_s = d.max_speed_rad_s * a.speed_scale;
    if (!a.comm_timeout_given) o.comm_timeout_s = 60.0;  // the world's steps can outlast the session's timeout
    arm = "the simulated world's arm at " + at.ToString();
  } else {
    const Scenario s = LoadScenario(a.scenario);
    const Workcell w = Workcell::FromScenario(s, a.scenario);
    o.q0_rad = s.robot.q_home_rad;
    for (int j = 0; j < 6; ++j) {
      o.lower_rad[j] = w.robot.limits()[j].lower_rad;
      o.upper_rad[j] = w.robot.limits()[j].upper_rad;
      o.max_speed_rad_s[j] = w.robot.limits()[j].max_speed_rad_s * a.speed_scale;
    }
    arm = "its own model of the arm (" + w.robot.source() + ") at home";
  }
  o.filter_tau_s = a.filter_ms * 1e-3;
  o.jitter_s = a.jitter_ms * 1e-3;
  o.silence_s = a.silence_ms * 1e-3;
  hil::FakeEgmController fake(o);
  if (world) fake.SetPlant(world.get(), true);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::cout << "fake-egm: the IRB 120's controller, moving " << arm << ", sending EgmRobot every " << o.cycle_s * 1e3
            << " ms to " << o.link.ToString() << "; Ctrl-C ends it" << std::endl;
  int rc = 0;
  std::atomic<bool> done{false};
  std::thread run([&] {
    try {
      fake.Run(g_quit);
    } catch (const hil::PlantWireClosed&) {
      std::cout << "fake-egm: the simulated world ended the wire (its trial is over)" << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "fake-egm: " << e.what() << "\n";
      rc = 1;
    }
    done = true;
  });
  while (!done) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const auto c = fake.counts();
    const JointVector q = fake.joints();
    std::cout << std::fixed << std::setprecision(2) << "  t " << static_cast<double>(c.cycles) * o.cycle_s << " s: sent " << c.sent
              << ", lost " << c.lost << ", commands " << c.commands << ", bad " << c.bad << "; motors "
              << hil::EgmMotorsName(fake.motors()) << ", EGM " << hil::EgmMciName(fake.mci()) << "; q (deg) [";
    for (int j = 0; j < 6; ++j) std::cout << (j ? " " : "") << hil::RadToEgmDeg(q[j]);
    std::cout << "]" << std::endl;
  }
  run.join();
  return rc;
}

const Register fake_reg{
    {"fake-egm", "A fake IRB 120 controller on EGM over UDP (for the bench's software without a robot), with fault injection",
     [](CLI::App* sub) {
       auto a = std::make_shared<FakeArgs>();
       sub->add_option("--scenario", a->scenario, "the robot (URDF) and its home pose from this scenario (without --world-port)")
           ->capture_default_str();
       sub->add_option("--link-host", a->host, "the EGM link's address (the PC)")->capture_default_str();
       sub->add_option("--link-port", a->port, "and port")->capture_default_str()->check(CLI::Range(1, 65535));
       sub->add_option("--world-host", a->world_host, "the simulated world's arm, served by a trial (hil.egm.fake process or external)")
           ->capture_default_str();
       sub->add_option("--world-port", a->world_port, "on this TCP port: the fake moves that arm instead of its own model (0: its own)")
           ->capture_default_str()->check(CLI::Range(0, 65535));
       sub->add_option("--duration", a->o.duration_s, "stop after this long (s; 0: at Ctrl-C)")->check(CLI::Range(0.0, 1e6));
       sub->add_option("--latency-cycles", a->o.latency_cycles, "a command takes effect this many cycles late")
           ->capture_default_str()->check(CLI::Range(0, 250));
       sub->add_option("--filter-ms", a->filter_ms, "through a low-pass of this time constant (ms)")
           ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
       sub->add_option("--speed-scale", a->speed_scale, "the joints' speed limits, times this")
           ->capture_default_str()->check(CLI::Range(0.001, 1.0));
       sub->add_option("--comm-timeout", a->o.comm_timeout_s, "no reply this long ends the EGM session (s; 60 with --world-port)")
           ->capture_default_str()->check(CLI::Range(0.001, 60.0))
           ->each([a](const std::string&) { a->comm_timeout_given = true; });
       sub->add_option("--loss", a->o.loss, "fault: this fraction of messages never sent")->check(CLI::Range(0.0, 1.0));
       sub->add_option("--jitter-ms", a->jitter_ms, "fault: each message up to this far off its cycle (ms, at most half a cycle)")
           ->check(CLI::Range(0.0, 2.0));
       sub->add_option("--reorder", a->o.reorder, "fault: this fraction sent after the next one")->check(CLI::Range(0.0, 1.0));
       sub->add_option("--duplicate", a->o.duplicate, "fault: this fraction sent twice")->check(CLI::Range(0.0, 1.0));
       sub->add_option("--silence-at", a->o.silence_at_s, "fault: silent from this time (s)")->check(CLI::Range(0.0, 1e6));
       sub->add_option("--silence-ms", a->silence_ms, "for this long (ms)")->check(CLI::Range(0.0, 60000.0));
       sub->add_option("--stop-at", a->o.stop_at_s, "fault: the RAPID program stops at this time (s)")->check(CLI::Range(0.0, 1e6));
       sub->add_option("--sequence-reset-at", a->o.sequence_reset_at_s, "fault: the message count starts over at this time (s)")
           ->check(CLI::Range(0.0, 1e6));
       sub->add_option("--seed", a->o.seed, "the faults' random seed")->capture_default_str();
       sub->callback([a] {
         const int rc = RunFake(*a);
         if (rc != 0) throw CLI::RuntimeError(rc);
       });
     }}};

struct LogArgs {
  std::string path, csv;
};

const Register log_reg{
    {"egm-log", "Read an EGM link's cycle log: a summary of its events and stops, and --csv FILE for every record",
     [](CLI::App* sub) {
       auto a = std::make_shared<LogArgs>();
       sub->add_option("log", a->path, "the cycle log (hil.log_path of a bench run)")->required();
       sub->add_option("--csv", a->csv, "write every record to this CSV file");
       sub->callback([a] {
         const auto records = hil::ReadCycleLog(a->path);
         std::map<std::string, long> counts;
         for (const auto& r : records) ++counts[hil::CycleEventName(r.event)];
         std::cout << a->path << ": " << records.size() << " records";
         if (!records.empty()) std::cout << " over " << records.back().t_s << " s";
         std::cout << "\n";
         for (const auto& [name, n] : counts) std::cout << "  " << name << ": " << n << "\n";
         for (const auto& r : records) {
           if (r.event == hil::CycleEvent::kCycle || r.event == hil::CycleEvent::kGap || r.event == hil::CycleEvent::kStale)
             continue;
           std::cout << "  " << std::fixed << std::setprecision(4) << r.t_s << " s  " << hil::CycleEventName(r.event)
                     << (r.reason[0] ? ": " : "") << r.reason << "\n";
         }
         if (!a->csv.empty()) {
           WriteFileAtomically(a->csv, hil::CycleLogCsv(records));
           std::cout << "wrote " << a->csv << "\n";
         }
       });
     }}};

}  // namespace
}  // namespace octsuture::cli
