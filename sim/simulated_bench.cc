#include "sim/simulated_bench.h"

#include <iostream>
#include <stdexcept>

#include "hil/bench.h"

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
  StreamingArm(hil::EgmArm& link, World& w, std::mutex& m) : link_(link), w_(w), m_(m) {}
  JointVector JointPositions() override { return link_.JointPositions(); }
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
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      w_.arm().EndStream();
      throw;
    }
    std::lock_guard<std::mutex> lock(m_);
    w_.arm().EndStream();
  }
  void Stop() override { link_.Stop(); }

 private:
  hil::EgmArm& link_;
  World& w_;
  std::mutex& m_;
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

 private:
  OctScanner& inner_;
  std::mutex& m_;
};

SimulatedBench::SimulatedBench(World& world, const Scenario& s, const std::string& log_path) {
  const Workcell& w = world.workcell();
  hil::EgmLinkOptions l = hil::LinkOptionsFromScenario(s, log_path);
  l.local = hil::UdpEndpoint{0x7F000001u, 0};  // the loopback, a free port
  link_ = std::make_unique<hil::EgmArm>(w.robot, l, hil::NominalTip(w));
  plant_ = std::make_unique<Plant>(world, mutex_);
  hil::FakeEgmOptions f;
  f.link = hil::UdpEndpoint{0x7F000001u, link_->port()};
  f.q0_rad = plant_->Measured();
  for (int j = 0; j < 6; ++j) {
    f.lower_rad[j] = w.robot.limits()[j].lower_rad;
    f.upper_rad[j] = w.robot.limits()[j].upper_rad;
    f.max_speed_rad_s[j] = w.robot.limits()[j].max_speed_rad_s;
  }
  f.latency_cycles = s.hil.egm.fake_latency_cycles;
  f.filter_tau_s = s.hil.egm.fake_filter_s;
  // the world's steps can outlast the session's timeout in wall time
  f.comm_timeout_s = 60.0;
  f.seed = s.seed;
  controller_ = std::make_unique<hil::FakeEgmController>(f);
  controller_->SetPlant(plant_.get(), true);
  arm_ = std::make_unique<StreamingArm>(*link_, world, mutex_);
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
  thread_ = std::thread([this] {
    try {
      controller_->Run(quit_);
    } catch (const std::exception& e) {
      std::cerr << "simulated bench: the fake controller stopped: " << e.what() << "\n";
    }
  });
}

SimulatedBench::~SimulatedBench() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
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
