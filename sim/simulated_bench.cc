#include "sim/simulated_bench.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hil/bench.h"

extern char** environ;

namespace octsuture::sim {

// the world's arm as the fake controller's plant
class SimulatedBench::Plant : public hil::FakeEgmPlant {
 public:
  Plant(World& w, std::mutex& m) : w_(w), m_(m) {}
  JointVector Measured() override {
    std::lock_guard<std::mutex> lock(m_);
    return w_.arm().JointPositions();
  }
  void Follow(const JointVector& reference, double dt) override {
    std::lock_guard<std::mutex> lock(m_);
    const JointVector qd = have_last_ ? JointVector((reference - last_) / dt) : JointVector::Zero();
    w_.arm().Follow(reference, qd, dt);
    last_ = reference;
    have_last_ = true;
  }

 private:
  World& w_;
  std::mutex& m_;
  JointVector last_ = JointVector::Zero();
  bool have_last_ = false;
};

// the core's arm: the link, each motion a move of the world's arm (its
// repeatability drawn, its collision model checked as the simulated arm's
// own Execute does)
class SimulatedBench::StreamingArm : public Arm {
 public:
  StreamingArm(hil::EgmArm& link, World& w, std::mutex& m, SimulatedBench& bench) : link_(link), w_(w), m_(m), bench_(bench) {}
  JointVector JointPositions() override {
    try {
      return link_.JointPositions();
    } catch (const std::exception& e) {
      throw std::runtime_error(e.what() + bench_.FakeTrouble());
    }
  }
  void Execute(const JointTrajectory& t) override {
    {
      std::lock_guard<std::mutex> lock(m_);
      if (const CollisionChecker* c = w_.arm().checker()) {
        const PathCollisionReport r = c->CheckPath(t.q_rad);
        if (r.collision)
          throw std::runtime_error("the simulated world: the path collides on segment " + std::to_string(r.first_segment) +
                                   " (" + r.at_first.closest.body_a + " / " + r.at_first.closest.body_b + ")");
      }
      w_.arm().BeginStream(t.q_rad.back(), t.t_s.back());
    }
    try {
      link_.Execute(t);
    } catch (const std::exception& e) {
      {
        std::lock_guard<std::mutex> lock(m_);
        w_.arm().EndStream();
      }
      const std::string trouble = bench_.FakeTrouble();
      if (trouble.empty()) throw;
      throw std::runtime_error(e.what() + trouble);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      w_.arm().EndStream();
      throw;
    }
    JointVector rest;
    {
      std::lock_guard<std::mutex> lock(m_);
      w_.arm().EndStream();  // (which puts an arm at rest exactly on its goal)
      rest = w_.arm().JointPositions();
    }
    // the motion ends once the link reads the arm where the world holds it
    // (in the controller's degrees), so that what the procedure reads next
    // is the world as it now is, as on the simulated backend
    for (int j = 0; j < 6; ++j) rest[j] = JointDegToRad(JointRadToDeg(rest[j]));
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (JointPositions() != rest) {
      if (std::chrono::steady_clock::now() > give_up)
        throw std::runtime_error("the simulated world: the EGM link does not read the world's arm at its rest in 2 s" +
                                 bench_.FakeTrouble());
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  void Stop() override { link_.Stop(); }

 private:
  hil::EgmArm& link_;
  World& w_;
  std::mutex& m_;
  SimulatedBench& bench_;
};

// the world's scanner under the world's lock
class SimulatedBench::LockedScanner : public OctScanner {
 public:
  LockedScanner(OctScanner& inner, std::mutex& m) : inner_(inner), m_(m) {}
  const SweepModel& sweep() const override { return inner_.sweep(); }
  void Acquire(const ScanPattern& p, const RawSink& sink) override {
    std::lock_guard<std::mutex> lock(m_);
    inner_.Acquire(p, sink);
  }
  const RawSums* DeliveredSums() const override { return inner_.DeliveredSums(); }

 private:
  OctScanner& inner_;
  std::mutex& m_;
};

namespace {

constexpr double kWorldRestSpeed = 2.5e-10;  // rad/s: 1e-12 rad a 4 ms cycle
constexpr double kWorldHoldMarginS = 0.05;   // beyond the fake's hold: its latency's cycles and more

std::string Number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string& DefaultFakeProgram() {
  static std::string path;
  return path;
}

std::string FakeProgram(const std::string& given) {
  if (!given.empty()) return given;
  if (!DefaultFakeProgram().empty()) return DefaultFakeProgram();
  throw std::invalid_argument(
      "hil.egm.fake process: no octsuture executable was named to run fake-egm (set hil.egm.fake: thread, or name the program)");
}

}  // namespace

void SetFakeEgmProgram(const std::string& path) { DefaultFakeProgram() = path; }

SimulatedBench::SimulatedBench(World& world, const Scenario& s, const SimulatedBenchOptions& o) {
  const Workcell& w = world.workcell();
  hil::EgmLinkOptions l = hil::LinkOptionsFromScenario(s, o.log_path);
  l.local = hil::UdpEndpoint{0x7F000001u, 0};  // the loopback, a free port
  // a motion ends where the world's arm is still to far below an encoder's
  // resolution, and once the fake has stopped stepping the world (it does
  // where the arm rests on its reference, or after holding a loaded arm
  // kFakePlantHoldS, as the simulated backend's arm ends its moves): the
  // scans then see the world as the simulated backend's do, however the two
  // moves went, and nothing steps it while the procedure goes on
  l.rest_speed_rad_s = std::min(l.rest_speed_rad_s, kWorldRestSpeed);
  l.settle_s = std::max(l.settle_s, hil::kFakePlantHoldS + kWorldHoldMarginS);
  link_ = std::make_unique<hil::EgmArm>(w.robot, l, hil::NominalTip(w));
  plant_ = std::make_unique<Plant>(world, mutex_);
  hil::PlantDescription arm;
  arm.q_rad = plant_->Measured();
  for (int j = 0; j < 6; ++j) {
    arm.lower_rad[j] = w.robot.limits()[j].lower_rad;
    arm.upper_rad[j] = w.robot.limits()[j].upper_rad;
    arm.max_speed_rad_s[j] = w.robot.limits()[j].max_speed_rad_s;
  }
  std::vector<std::string> args;  // fake-egm's, out of this process
  if (s.hil.egm.fake == "thread") {
    hil::FakeEgmOptions f;
    f.link = hil::UdpEndpoint{0x7F000001u, link_->port()};
    f.q0_rad = arm.q_rad;
    f.lower_rad = arm.lower_rad;
    f.upper_rad = arm.upper_rad;
    f.max_speed_rad_s = arm.max_speed_rad_s;
    f.latency_cycles = s.hil.egm.fake_latency_cycles;
    f.filter_tau_s = s.hil.egm.fake_filter_s;
    // the world's steps can outlast the session's timeout in wall time
    f.comm_timeout_s = 60.0;
    f.seed = s.seed;
    controller_ = std::make_unique<hil::FakeEgmController>(f);
    controller_->SetPlant(plant_.get(), true);
  } else {
    wire_ = std::make_unique<hil::PlantServer>(*plant_, arm, static_cast<uint16_t>(s.hil.egm.world_port));
    args = {
        "fake-egm", "--link-port", std::to_string(link_->port()), "--world-port", std::to_string(wire_->port()),
        "--latency-cycles", std::to_string(s.hil.egm.fake_latency_cycles), "--filter-ms",
        Number(s.hil.egm.fake_filter_s * 1e3), "--seed", std::to_string(s.seed)};
  }
  arm_ = std::make_unique<StreamingArm>(*link_, world, mutex_, *this);
  source_ = std::make_unique<LockedScanner>(world.scanner(), mutex_);
  galvo_ = hil::MakeGalvo(s);
  hil::SourceBoardOptions b;
  b.sweep_rate_hz = 0.0;    // the world's pace
  b.wait_for_host = true;   // and never ahead of the host
  board_ = std::make_unique<hil::SourceBoard>(source_.get(), galvo_.get(), b);
  hil::DigitizerScannerOptions d;
  d.buffer_timeout_s = std::max(s.hil.digitizer.buffer_timeout_s, 60.0);  // a synthesised B-scan takes the world's time
  d.posted_buffers = s.hil.digitizer.posted_buffers;
  scanner_ = std::make_unique<hil::DigitizerScanner>(board_.get(), galvo_.get(), world.scanner().sweep(), d);
  // the fake's process last, once nothing here can fail
  if (s.hil.egm.fake == "process") {
    const std::string program = FakeProgram(o.fake_program);
    child_output_ = !o.fake_output.empty() ? o.fake_output : o.log_path.empty() ? "/dev/null" : o.log_path + ".fake-egm.txt";
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, child_output_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, program.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0)
      throw std::runtime_error("hil.egm.fake process: cannot start " + program + " fake-egm: " + std::strerror(rc));
    child_ = pid;
  } else if (s.hil.egm.fake == "external") {
    std::cerr << "the simulated bench waits " << s.hil.egm.connect_timeout_s
              << " s (hil.egm.connect_timeout_s) for its fake controller; start it with\n  octsuture";
    for (const std::string& a : args) std::cerr << " " << a;
    std::cerr << std::endl;
  }
  if (controller_) {
    thread_ = std::thread([this] {
      try {
        controller_->Run(quit_);
      } catch (const std::exception& e) {
        std::cerr << "simulated bench: the fake controller stopped: " << e.what() << "\n";
      }
    });
  } else {
    const double accept_s = s.hil.egm.connect_timeout_s;
    thread_ = std::thread([this, accept_s] {
      std::string ended;
      try {
        ended = wire_->Serve(quit_, accept_s);
      } catch (const std::exception& e) {
        ended = e.what();
      }
      std::lock_guard<std::mutex> lock(trouble_mutex_);
      wire_ended_ = ended.empty() ? "the fake controller closed the plant's wire" : ended;
    });
  }
}

SimulatedBench::~SimulatedBench() {
  // the fake's process told to end first, while the wire still answers it,
  // so that it ends between two cycles
  if (child_ > 0) {
    ::kill(child_, SIGTERM);
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (::waitpid(child_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(child_, SIGKILL);
        ::waitpid(child_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  quit_ = true;
  if (thread_.joinable()) thread_.join();
}

std::string SimulatedBench::FakeTrouble() {
  std::string out;
  if (child_ > 0) {
    int status = 0;
    if (::waitpid(child_, &status, WNOHANG) == child_) {
      out += " (the fake controller, octsuture fake-egm, pid " + std::to_string(child_) +
             (WIFEXITED(status) ? ", exited with status " + std::to_string(WEXITSTATUS(status))
                                : ", ended by signal " + std::to_string(WTERMSIG(status))) +
             "; its output: " + child_output_ + ")";
      child_ = -1;
    }
  }
  std::lock_guard<std::mutex> lock(trouble_mutex_);
  if (!wire_ended_.empty()) out += " (the plant's wire: " + wire_ended_ + ")";
  return out;
}

Arm& SimulatedBench::arm() { return *arm_; }

ProcedureHooks SimulatedBench::Hooks(const ProcedureHooks& base) {
  ProcedureHooks h = base;
  auto locked = [this](std::function<void()> f) -> std::function<void()> {
    if (!f) return {};
    return [this, f] {
      std::lock_guard<std::mutex> lock(mutex_);
      f();
    };
  };
  h.place_tissue = locked(base.place_tissue);
  h.release_needle = locked(base.release_needle);
  h.open_jaws = locked(base.open_jaws);
  h.close_jaws = locked(base.close_jaws);
  return h;
}

}  // namespace octsuture::sim
