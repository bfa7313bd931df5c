// The EGM link against the fake controller over UDP on the loopback: a
// motion completes, and each fault ends in a safe stop that the cycle log
// explains.
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include "hil/cycle_log.h"
#include "hil/egm_arm.h"
#include "hil/fake_egm.h"
#include "test_util.h"

namespace octsuture::hil {
namespace {

const JointVector kStart = (JointVector() << 0.0, 0.2, 0.1, 0.0, 0.6, 0.0).finished();
constexpr double kCycle = 0.004;

// a move of joint 1 by `dq` over `duration` (two knots)
JointTrajectory Move(const JointVector& from, double dq, double duration) {
  JointTrajectory t;
  t.t_s = {0.0, duration};
  JointVector to = from;
  to[0] += dq;
  t.q_rad = {from, to};
  return t;
}

// This host is a container on a shared machine: under load (ctest runs
// the trials beside these tests) it wakes even a SCHED_FIFO thread up to
// ~35 ms late, and a lost message or two more set off the default 40 ms
// watchdog.  The tests of the other faults run with a 200 ms watchdog; the
// watchdog's own test sets its own (and accounts for the lateness).
EgmLinkOptions TestLink() {
  EgmLinkOptions l;
  l.safety.watchdog_s = 0.2;
  return l;
}

struct Bench {
  // the controller's joints as fast as the URDF says, times speed_scale
  // (plant: what the fake moves instead of its own model, unpaced)
  explicit Bench(const std::string& name, FakeEgmOptions f = {}, EgmLinkOptions l = TestLink(), double speed_scale = 1.0,
                 FakeEgmPlant* plant = nullptr)
      : model(RobotModel::FromUrdfFile(testing::DefaultUrdf())) {
    log = std::string(OCTSUTURE_BINARY_DIR) + "/egm_link_" + name + ".log";
    std::filesystem::remove(log);
    l.local = UdpEndpoint{0x7F000001u, 0};
    l.log_path = log;
    arm = std::make_unique<EgmArm>(model, l);
    f.link = UdpEndpoint{0x7F000001u, arm->port()};
    f.q0_rad = kStart;
    for (int j = 0; j < 6; ++j) {
      f.lower_rad[j] = model.limits()[j].lower_rad, f.upper_rad[j] = model.limits()[j].upper_rad;
      f.max_speed_rad_s[j] = model.limits()[j].max_speed_rad_s * speed_scale;
    }
    fake = std::make_unique<FakeEgmController>(f);
    if (plant) fake->SetPlant(plant, true);
    thread = std::thread([this] { fake->Run(quit); });
  }
  ~Bench() { Close(); }
  void Close() {
    quit = true;
    if (thread.joinable()) thread.join();
    arm.reset();  // the log closed
  }
  std::vector<CycleRecord> Records() {
    Close();
    return ReadCycleLog(log);
  }
  RobotModel model;
  std::string log;
  std::unique_ptr<EgmArm> arm;
  std::unique_ptr<FakeEgmController> fake;
  std::atomic<bool> quit{false};
  std::thread thread;
};

std::string ExecuteError(EgmArm& arm, const JointTrajectory& t) {
  try {
    arm.Execute(t);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

long CountOf(const std::vector<CycleRecord>& r, CycleEvent e) {
  return std::count_if(r.begin(), r.end(), [&](const CycleRecord& x) { return x.event == e; });
}
const CycleRecord* FirstOf(const std::vector<CycleRecord>& r, CycleEvent e) {
  for (const CycleRecord& x : r)
    if (x.event == e) return &x;
  return nullptr;
}

TEST(EgmLink, StreamingAMotionReachesItsEnd) {
  Bench b("motion");
  const JointVector q0 = b.arm->JointPositions();
  EXPECT_LT((q0 - kStart).cwiseAbs().maxCoeff(), 1e-9);  // the controller's degrees, back in radians
  b.arm->Execute(Move(q0, 0.2, 0.6));
  EXPECT_NEAR(b.fake->joints()[0], kStart[0] + 0.2, 1e-4);  // at rest at its end
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kActivate), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kDone), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kRefused) + CountOf(r, CycleEvent::kWatchdog), 0);
  EXPECT_GT(CountOf(r, CycleEvent::kCycle), 0.6 / kCycle);
}

// a plant that goes half-way to its reference each cycle, and that a load
// pushes on in joint 1: by `push_rad` a cycle (it comes still 2 · push_rad
// off its reference, as the arm does with the needle held in tissue), or
// creeping, by `push_rad` more each cycle (it never comes still)
class LoadedPlant : public FakeEgmPlant {
 public:
  LoadedPlant(double push_rad, bool creeping) : push_(push_rad), creeping_(creeping) {}
  JointVector Measured() override {
    std::lock_guard<std::mutex> lock(m_);
    return q_;
  }
  void Follow(const JointVector& reference, double dt) override {
    std::lock_guard<std::mutex> lock(m_);
    q_ += 0.5 * (reference - q_);
    q_[0] += creeping_ ? push_ * static_cast<double>(++cycles_) : push_;
    time_s_ += dt;
  }
  double time_s() {
    std::lock_guard<std::mutex> lock(m_);
    return time_s_;
  }

 private:
  std::mutex m_;
  JointVector q_ = kStart;
  double push_;
  bool creeping_;
  long cycles_ = 0;
  double time_s_ = 0.0;
};

// The fake steps a plant only while it moves: at rest on its held reference
// it is not stepped again, so that a simulated world stands still between
// motions as the simulated backend's does; a plant that a load holds off its
// reference, or keeps creeping, is stepped until the reference has been held
// kFakePlantHoldS (of the controller's clock), then no longer.  A link that
// waits for the joints to be still to 1e-12 rad a cycle for longer than that
// (as on the simulated world) returns only once the stepping has ended.
TEST(FakeEgm, APlantIsSteppedUntilItRestsOrItsReferenceHasLongBeenHeld) {
  struct Case {
    const char* name;
    double push;
    bool creeping;
    double filter_s;  // the controller's low-pass (0: its servo is on each command at once)
  };
  for (const Case& c : {Case{"free", 0.0, false, 0.008}, Case{"free-unfiltered", 0.0, false, 0.0},
                        Case{"loaded", 1e-7, false, 0.008}, Case{"creeping", 1e-9, true, 0.008}}) {
    LoadedPlant plant(c.push, c.creeping);
    EgmLinkOptions l = TestLink();
    l.rest_speed_rad_s = 2.5e-10;
    l.settle_s = kFakePlantHoldS + 0.05;
    FakeEgmOptions f;
    f.filter_tau_s = c.filter_s;
    Bench b(c.name, f, l, 1.0, &plant);
    b.arm->Execute(Move(b.arm->JointPositions(), 0.1, 0.4));
    const double moved_s = plant.time_s();
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // 100 cycles at the wall clock's pace
    EXPECT_EQ(plant.time_s(), moved_s) << c.name << ": the plant was stepped after the motion's end";
    // how long the plant was stepped after the motion's setpoints (their
    // 0.4 s and the ramps to and from rest; a setpoint a cycle)
    const auto r = b.Records();
    ASSERT_EQ(CountOf(r, CycleEvent::kDone), 1) << c.name;
    uint32_t last = 0;
    for (const CycleRecord& x : r)
      if (x.event == CycleEvent::kCycle) last = std::max(last, x.count);
    const double after_s = moved_s - (last + 1) * kCycle;
    std::cout << c.name << ": stepped " << after_s << " s after the motion's setpoints\n";
    if (c.push == 0.0) {
      // (still to 1e-12 a cycle, the servo on its reference to 1e-12: within a few of them of its rest)
      EXPECT_LT(std::abs(plant.Measured()[0] - (kStart[0] + 0.1)), 5e-12) << c.name;
      EXPECT_LT(after_s, kFakePlantHoldS) << c.name << ": came to rest, yet was held on";
    } else {
      if (!c.creeping) {
        EXPECT_LT(std::abs(plant.Measured()[0] - (kStart[0] + 0.1 + 2.0 * c.push)), 5e-12) << c.name;
      }
      // (a few cycles either way: the first setpoint, where the plant already is, and the controller's latency)
      EXPECT_GE(after_s, kFakePlantHoldS - 3 * kCycle) << c.name << ": let go before its reference had been held";
      EXPECT_LE(after_s, kFakePlantHoldS + 3 * kCycle) << c.name << ": stepped on after its reference had been held";
    }
  }
}

TEST(EgmLink, FivePercentLossAndTwoMillisecondsOfJitterStillComplete) {
  FakeEgmOptions f;
  f.loss = 0.05;
  f.jitter_s = 0.002;
  f.seed = 7;
  Bench b("loss", f);
  const JointVector q0 = b.arm->JointPositions();
  b.arm->Execute(Move(q0, 0.3, 0.8));
  EXPECT_NEAR(b.fake->joints()[0], kStart[0] + 0.3, 1e-4);
  const EgmArm::Counts c = b.arm->counts();
  EXPECT_GT(c.lost, 0);
  const auto r = b.Records();
  EXPECT_GT(CountOf(r, CycleEvent::kGap), 0);
  EXPECT_EQ(CountOf(r, CycleEvent::kTracking), 0);
  EXPECT_EQ(CountOf(r, CycleEvent::kDone), 1);
}

// A motion's setpoint stream: one per cycle on the trajectory's path, from
// its first knot to its last exactly, every joint's change of step within
// the acceleration limit (the ramps from and to rest, and the turns of the
// path at its knots, taken slower) and its step within the trajectory's own
// top speed, so that the supervisor's check of the whole stream passes.
TEST(EgmMotion, TheStreamFollowsThePathFromKnotToKnotWithinTheAcceleration) {
  constexpr double kAccel = 40.0, kOnPath_rad = 1e-12;
  JointTrajectory t;  // joint 1 at 1 rad/s through a middle knot
  t.t_s = {0.0, 0.3, 0.5};
  JointVector mid = kStart, end = kStart;
  mid[0] += 0.3;
  end[0] += 0.5;
  t.q_rad = {kStart, mid, end};
  const std::vector<JointVector> sp = EgmMotionSetpoints(t, kCycle, kAccel);
  ASSERT_GE(sp.size(), 0.5 / kCycle);
  EXPECT_EQ(sp.front(), kStart);
  EXPECT_EQ(sp.back(), end);
  for (size_t k = 0; k < sp.size(); ++k) {
    JointVector others = sp[k] - kStart;
    others[0] = 0.0;
    EXPECT_LT(others.cwiseAbs().maxCoeff(), kOnPath_rad) << "setpoint " << k << " is off the path";
    if (k == 0) continue;
    const JointVector step = sp[k] - sp[k - 1];
    EXPECT_LE(step.cwiseAbs().maxCoeff(), 1.0 * kCycle * (1.0 + 1e-9)) << "setpoint " << k;
    const JointVector before = k >= 2 ? JointVector(sp[k - 1] - sp[k - 2]) : JointVector::Zero();
    EXPECT_LE((step - before).cwiseAbs().maxCoeff(), kAccel * kCycle * kCycle * (1.0 + 1e-6)) << "setpoint " << k;
  }
  // to rest at the end: the last step within one cycle's deceleration
  EXPECT_LE((sp.back() - sp[sp.size() - 2]).cwiseAbs().maxCoeff(), kAccel * kCycle * kCycle * (1.0 + 1e-6));

  // a corner: joint 1 stops at the middle knot as joint 5 starts, each at
  // 1 rad/s; and a path of many knots turning a little at each (joint 2
  // along a parabola against joint 1), as the planner's paths do
  JointVector corner = mid;
  corner[4] += 0.2;
  JointTrajectory bend;
  for (int i = 0; i <= 40; ++i) {
    const double x = i / 40.0;
    JointVector q = kStart;
    q[0] += 0.4 * x;
    q[1] += 0.3 * x * x;
    bend.t_s.push_back(0.8 * x);
    bend.q_rad.push_back(q);
  }
  t.q_rad = {kStart, mid, corner};
  const RobotModel model = RobotModel::FromUrdfFile(testing::DefaultUrdf());
  SafetyLimits limits;
  limits.max_accel_rad_s2 = kAccel;
  SafetySupervisor supervisor(model, limits);
  for (const JointTrajectory* path : {&t, &bend}) {
    const std::vector<JointVector> turning = EgmMotionSetpoints(*path, kCycle, kAccel);
    std::string why;
    EXPECT_TRUE(supervisor.CheckStream(kStart, turning, &why)) << why;
    EXPECT_EQ(turning.back(), path->q_rad.back());
    // never faster than the path's own times: at least as long
    EXPECT_GE(static_cast<double>(turning.size() - 1) * kCycle, path->t_s.back() - 1e-12);
  }
  // the corner's stream on its two legs: joint 1 moving with joint 5 at its start, or joint 5 with joint 1 at the knot
  for (const JointVector& q : EgmMotionSetpoints(t, kCycle, kAccel))
    EXPECT_TRUE(std::abs(q[4] - kStart[4]) < kOnPath_rad || std::abs(q[0] - mid[0]) < kOnPath_rad) << q.transpose();

  t.t_s[2] = 0.3;
  try {
    EgmMotionSetpoints(t, kCycle, kAccel);
    ADD_FAILURE() << "times that do not increase were taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("knot 2: times must increase"), std::string::npos) << e.what();
  }
  t.t_s = {0.1, 0.2, 0.3};
  EXPECT_THROW(EgmMotionSetpoints(t, kCycle, kAccel), std::invalid_argument);
}

// The supervisor's acceleration check across lost messages: a motion that
// ramps at exactly the acceleration limit passes with one or two messages
// lost before any of its commands (the mean step over a gap is centred half
// the gap before its end, so the next step is compared over the two
// intervals' half-lengths), and one that ramps a quarter faster is refused
// with or without a loss.  The commands go as the link sends them: the
// setpoint `cycles` on from the last, held at the last setpoint.
std::string StreamRefusal(const std::vector<JointVector>& sp, size_t lost_at, int lost) {
  const RobotModel model = RobotModel::FromUrdfFile(testing::DefaultUrdf());
  SafetySupervisor s(model, SafetyLimits{});
  s.StartAt(sp.front());
  const char* why = nullptr;
  size_t k = 0;
  for (size_t message = 0; message < sp.size() + 5; ++message) {
    const int cycles = message == 0 ? 1 : message == lost_at ? lost + 1 : 1;
    if (message > 0) k = std::min(k + cycles, sp.size() - 1);
    if (!s.CheckCommand(sp[k], cycles, &why)) return "message " + std::to_string(message) + ": " + why;
  }
  return "";
}

// joint 1 from rest to rest, each step `accel` · cycle² more than the last
// for 12 cycles, on for 200, and less again
std::vector<JointVector> Ramped(double accel) {
  std::vector<double> steps;
  for (int k = 1; k <= 12; ++k) steps.push_back(k * accel * kCycle * kCycle);
  for (int k = 0; k < 200; ++k) steps.push_back(steps[11]);
  for (int k = 12; k >= 1; --k) steps.push_back(k * accel * kCycle * kCycle);
  std::vector<JointVector> sp = {kStart};
  for (double d : steps) {
    sp.push_back(sp.back());
    sp.back()[0] += d;
  }
  return sp;
}

TEST(SafetySupervisor, AMotionAtTheAccelerationLimitPassesWhereverMessagesAreLost) {
  const double limit = SafetyLimits{}.max_accel_rad_s2;
  const std::vector<JointVector> at_limit = Ramped(limit);
  ASSERT_GT(at_limit.size(), 200u);
  EXPECT_EQ(StreamRefusal(at_limit, 0, 0), "");
  for (int lost = 1; lost <= 2; ++lost)
    for (size_t at = 1; at < at_limit.size() + 2; ++at) {
      const std::string why = StreamRefusal(at_limit, at, lost);
      EXPECT_EQ(why, "") << lost << " lost before message " << at;
      if (!why.empty()) return;
    }
  const std::vector<JointVector> faster = Ramped(1.25 * limit);
  EXPECT_NE(StreamRefusal(faster, 0, 0).find("faster than the acceleration limit"), std::string::npos);
  EXPECT_NE(StreamRefusal(faster, 2, 1).find("faster than the acceleration limit"), std::string::npos);
}

// This host (a container on a shared machine) wakes even a SCHED_FIFO thread
// up to tens of milliseconds late under load; the link records how late it
// woke past the watchdog's deadline, and its own part — deadline to hold —
// is held to a cycle.
TEST(EgmLink, SilenceMidMotionHoldsWithinACycleOfTheWatchdog) {
  FakeEgmOptions f;
  f.silence_at_s = 0.5, f.silence_s = 0.1;
  EgmLinkOptions l;
  l.safety.watchdog_s = 0.06;
  Bench b("silence", f, l);
  const JointVector q0 = b.arm->JointPositions();
  const std::string e = ExecuteError(*b.arm, Move(q0, 0.5, 2.0));
  EXPECT_NE(e.find("watchdog"), std::string::npos) << e;
  EXPECT_NE(b.arm->latched().find("watchdog"), std::string::npos);
  EXPECT_NE(ExecuteError(*b.arm, Move(b.fake->joints(), 0.01, 0.2)).find("stopped earlier"), std::string::npos);
  const auto r = b.Records();
  const CycleRecord* dog = FirstOf(r, CycleEvent::kWatchdog);
  const CycleRecord* hold = FirstOf(r, CycleEvent::kHold);
  ASSERT_TRUE(dog && hold);
  double last_cycle = 0.0;
  for (const CycleRecord& x : r)
    if (x.event == CycleEvent::kCycle && x.t_s < dog->t_s) last_cycle = x.t_s;
  // the last answered message, then the watchdog's time, then within a cycle the hold
  const double late = dog->count * 1e-6;
  EXPECT_GT(last_cycle, f.silence_at_s - 0.05);  // the silence, not an earlier stall, set it off
  EXPECT_GE(hold->t_s - last_cycle, l.safety.watchdog_s);
  EXPECT_LE(hold->t_s - last_cycle - late, l.safety.watchdog_s + kCycle) << "woke " << late * 1e3 << " ms late";
  // nothing answered after the hold
  for (const CycleRecord& x : r)
    if (x.t_s > hold->t_s) {
      EXPECT_NE(x.event, CycleEvent::kCycle);
    }
}

TEST(EgmLink, TheControllerStoppingMidPathGetsNoFurtherCommands) {
  FakeEgmOptions f;
  f.stop_at_s = 0.5;
  Bench b("stop", f);
  const JointVector q0 = b.arm->JointPositions();
  const std::string e = ExecuteError(*b.arm, Move(q0, 0.5, 2.0));
  EXPECT_NE(e.find("the controller stopped: motors on, EGM stopped, RAPID stopped"), std::string::npos) << e;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const FakeEgmController::Counts c = b.fake->counts();
  EXPECT_LE(c.last_command_s, f.stop_at_s + kCycle);  // (the answer to the last message before the stop)
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kControllerStop), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kHold), 0);
}

TEST(EgmLink, ACountStartingOverStopsTheMotion) {
  FakeEgmOptions f;
  f.sequence_reset_at_s = 0.5;
  Bench b("reset", f);
  const JointVector q0 = b.arm->JointPositions();
  const std::string e = ExecuteError(*b.arm, Move(q0, 0.5, 2.0));
  EXPECT_NE(e.find("started over"), std::string::npos) << e;
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kSequenceReset), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kHold), 1);
}

TEST(EgmLink, ACommandOutsideTheLimitsOrNotFiniteIsRefusedBeforeSending) {
  Bench b("refused");
  const JointVector q0 = b.arm->JointPositions();
  JointTrajectory nan = Move(q0, 0.1, 0.5);
  nan.q_rad[1][2] = std::numeric_limits<double>::quiet_NaN();
  JointTrajectory far = Move(q0, 0.0, 0.5);
  far.q_rad[1][4] = b.model.limits()[4].upper_rad - 0.01;  // inside the URDF's limits, not its margin
  const std::string e1 = ExecuteError(*b.arm, nan), e2 = ExecuteError(*b.arm, far);
  EXPECT_NE(e1.find("refused before sending"), std::string::npos) << e1;
  EXPECT_NE(e1.find("joint 3 is not finite"), std::string::npos) << e1;
  EXPECT_NE(e2.find("joint 5"), std::string::npos) << e2;
  EXPECT_NE(e2.find("outside its limits less the margin"), std::string::npos) << e2;
  EXPECT_TRUE(b.arm->latched().empty());  // a refusal before motion does not latch
  b.arm->Execute(Move(q0, 0.05, 0.3));    // and the link still moves
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kRefused), 2);
  for (const CycleRecord& x : r)
    for (const double v : x.commanded_deg) EXPECT_TRUE(std::isfinite(v));
}

TEST(EgmLink, AnArmThatCannotFollowIsStoppedAtTheTrackingBound) {
  // the controller's joints a hundredth as fast as the URDF says: it falls behind
  Bench b("tracking", {}, TestLink(), 0.01);
  const JointVector q0 = b.arm->JointPositions();
  const std::string e = ExecuteError(*b.arm, Move(q0, 0.5, 0.5));
  EXPECT_NE(e.find("tracking: joint 1"), std::string::npos) << e;
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kTracking), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kHold), 1);
}

TEST(EgmLink, TheOperatorsStopHoldsTheMotion) {
  Bench b("operator");
  const JointVector q0 = b.arm->JointPositions();
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    b.arm->Stop();
  });
  const std::string e = ExecuteError(*b.arm, Move(q0, 0.5, 2.0));
  stopper.join();
  EXPECT_NE(e.find("the operator stopped the motion"), std::string::npos) << e;
  const auto r = b.Records();
  EXPECT_EQ(CountOf(r, CycleEvent::kOperatorStop), 1);
  EXPECT_EQ(CountOf(r, CycleEvent::kHold), 1);
}

TEST(EgmLink, TheLogReaderRefusesACutOrForeignFile) {
  Bench b("reader");
  b.arm->Execute(Move(b.arm->JointPositions(), 0.02, 0.2));
  const auto r = b.Records();
  ASSERT_GT(r.size(), 10u);
  const std::string cut = b.log + ".cut";
  std::filesystem::copy_file(b.log, cut, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(cut, std::filesystem::file_size(cut) - 5);
  for (const auto& [path, says] : std::vector<std::pair<std::string, std::string>>{
           {cut, "do not make a whole record"}, {testing::DefaultUrdf(), "not an EGM log"}}) {
    try {
      ReadCycleLog(path);
      ADD_FAILURE() << path;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  const std::string csv = CycleLogCsv(r);
  EXPECT_EQ(csv.rfind("t_s,event,seqno", 0), 0u);
  EXPECT_EQ(static_cast<size_t>(std::count(csv.begin(), csv.end(), '\n')), r.size() + 1);
}

}  // namespace
}  // namespace octsuture::hil
