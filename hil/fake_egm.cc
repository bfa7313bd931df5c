#include "hil/fake_egm.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <random>
#include <stdexcept>
#include <thread>

#include "hil/egm_stream.h"

namespace octsuture::hil {

namespace {
constexpr double kPlantRestRad = 1e-12;  // a plant at rest: its servo on the reference, its joints on it and still
}  // namespace

bool FakeEgmOptions::IsValid(std::string* why) const {
  auto bad = [&](const std::string& w) {
    *why = "fake-egm: " + w;
    return false;
  };
  auto fraction = [](double f) { return f >= 0.0 && f <= 1.0; };
  if (!(cycle_s >= 0.001 && cycle_s <= 0.1)) return bad("the cycle must be in [1, 100] ms");
  if (latency_cycles < 0 || latency_cycles > 250) return bad("the latency must be 0 … 250 cycles");
  if (!(filter_tau_s >= 0.0 && filter_tau_s <= 1.0)) return bad("the filter's time constant must be in [0, 1] s");
  if (!(comm_timeout_s > 0.0 && comm_timeout_s <= 60.0)) return bad("the communication timeout must be in (0, 60] s");
  if (!(duration_s >= 0.0 && std::isfinite(duration_s))) return bad("the duration must be 0 (no end) or positive");
  if (!fraction(loss) || !fraction(reorder) || !fraction(duplicate)) return bad("loss, reorder and duplicate are fractions in [0, 1]");
  if (!(jitter_s >= 0.0 && jitter_s <= cycle_s / 2)) return bad("the jitter must be in [0, half a cycle]");
  if (!(silence_s >= 0.0 && silence_s <= 60.0)) return bad("the silence must be in [0, 60] s");
  if (!q0_rad.allFinite() || !max_speed_rad_s.allFinite() || (max_speed_rad_s.array() <= 0.0).any())
    return bad("the start joints must be finite and the speeds positive");
  if ((q0_rad.array() < lower_rad.array()).any() || (q0_rad.array() > upper_rad.array()).any())
    return bad("the start joints must be within the joint limits");
  return true;
}

FakeEgmController::FakeEgmController(const FakeEgmOptions& o) : o_(o), socket_(UdpEndpoint{0x7F000001u, 0}) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  q_ = filtered_ = reference_ = o.q0_rad;
}

JointVector FakeEgmController::joints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return q_;
}
FakeEgmController::Counts FakeEgmController::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}
EgmMotors FakeEgmController::motors() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return motors_;
}
EgmMci FakeEgmController::mci() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return mci_;
}

void FakeEgmController::Run(const std::atomic<bool>& quit) {
  using Clock = std::chrono::steady_clock;
  TryRealtimeScheduling(o_.realtime_priority);
  std::mt19937_64 rng(o_.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Clock::time_point t0 = Clock::now();
  std::deque<JointVector> delay(static_cast<size_t>(o_.latency_cycles), o_.q0_rad);  // commands on their way in
  uint8_t in[kEgmMaxDatagram + 1], out[kEgmMaxDatagram], held[kEgmMaxDatagram];
  size_t held_size = 0;
  std::string why;
  uint32_t seq = 0;
  double last_reply_s = 0.0;
  bool reset_done = false;
  if (plant_) q_ = filtered_ = reference_ = plant_->Measured();
  JointVector servo = q_;  // the plant's reference: the filtered command, speed-clamped
  bool at_rest = true;
  JointVector measured_before = q_, held_reference = reference_;
  double held_since_s = 0.0;
  // unpaced, the cycles keep the plant's pace until the reference has been
  // held kFakePlantHoldS, whether or not the plant has come to rest
  bool held_long = true;
  bool awaiting_reply = false;  // a message sent in the last cycle (lockstep)
  Clock::time_point wall = t0;  // the pace's clock (unpaced: advanced only at rest)
  for (long k = 0; !quit; ++k) {
    const double t = static_cast<double>(k) * o_.cycle_s;
    if (o_.duration_s > 0.0 && t > o_.duration_s) break;
    const double jitter = o_.jitter_s > 0.0 ? (2.0 * u01(rng) - 1.0) * o_.jitter_s : 0.0;
    if (!(plant_ && unpaced_) || held_long) {
      wall = std::max(wall + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.cycle_s)),
                      plant_ && unpaced_ ? Clock::now() : wall);
      std::this_thread::sleep_until(wall + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(jitter)));
    }

    // the link's replies that have come in
    JointVector command = reference_;
    bool got = false;
    UdpEndpoint from;
    long n;
    // unpaced (a plant slower than real time): in lockstep with the link,
    // the reply to the last message awaited before the cycle goes on, so
    // that every command takes effect one cycle after its message whatever
    // the threads' timing
    double wait = plant_ && unpaced_ && awaiting_reply ? 1.0 : 0.0;
    awaiting_reply = false;
    while ((n = socket_.Receive(in, sizeof in, wait, &from)) >= 0) {
      wait = 0.0;
      EgmSensorMessage s;
      std::lock_guard<std::mutex> lock(mutex_);
      if (static_cast<size_t>(n) > kEgmMaxDatagram || !codec_.DecodeSensor(in, static_cast<size_t>(n), &s, &why)) {
        ++counts_.bad;
        continue;
      }
      JointVector q;
      for (int j = 0; j < 6; ++j) q[j] = EgmDegToRad(s.joints_deg[j]);
      if (mci_ != EgmMci::kRunning || motors_ != EgmMotors::kOn) continue;  // not guided now
      if ((q.array() < o_.lower_rad.array()).any() || (q.array() > o_.upper_rad.array()).any()) {
        motors_ = EgmMotors::kOff;  // "input out of bounds"
        mci_ = EgmMci::kError;
        continue;
      }
      ++counts_.commands;
      counts_.last_command_s = t;
      if (counts_.first_command_s < 0.0) counts_.first_command_s = t;
      command = q;
      got = true;
    }
    if (got) last_reply_s = t;

    // the controller's model
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.cycles;
      if (o_.stop_at_s >= 0.0 && t >= o_.stop_at_s) rapid_ = EgmRapid::kStopped, mci_ = EgmMci::kStopped;
      if (mci_ == EgmMci::kRunning && t - last_reply_s > o_.comm_timeout_s) mci_ = EgmMci::kStopped;  // the session ends
      const bool guided = mci_ == EgmMci::kRunning && motors_ == EgmMotors::kOn;
      if (!delay.empty()) {
        delay.push_front(got ? command : delay.front());
        reference_ = delay.back();
        delay.pop_back();
      } else {
        reference_ = command;
      }
      if (!guided) reference_ = q_;  // stopped: the arm holds where it is
      const double a = o_.filter_tau_s > 0.0 ? o_.cycle_s / (o_.filter_tau_s + o_.cycle_s) : 1.0;
      filtered_ = guided ? JointVector(filtered_ + a * (reference_ - filtered_)) : q_;
      if (!guided) servo = q_;
      if (motors_ == EgmMotors::kOn) {
        const JointVector base = plant_ ? servo : q_;
        const JointVector step = (filtered_ - base).cwiseMax(-o_.max_speed_rad_s * o_.cycle_s).cwiseMin(o_.max_speed_rad_s * o_.cycle_s);
        if (plant_) {
          servo += step;
        } else {
          q_ += step;
        }
      }
    }
    if (plant_) {
      // the plant steps unless it rests at an unchanged reference
      const JointVector measured = plant_->Measured();
      // (at rest: the servo's reference on the controller's, the joints on
      // it and still, to far below any encoder's resolution, so that a move
      // ends at the same rest however it went; or, where a load holds the
      // joints off it or keeps them creeping, the reference unchanged for
      // kFakePlantHoldS, as the simulated backend's arm holds its last knot)
      if (reference_ != held_reference) held_reference = reference_, held_since_s = t;
      held_long = t - held_since_s >= kFakePlantHoldS;
      at_rest = held_long || ((servo - reference_).cwiseAbs().maxCoeff() < kPlantRestRad &&
                              (measured - servo).cwiseAbs().maxCoeff() < kPlantRestRad &&
                              (measured - measured_before).cwiseAbs().maxCoeff() < kPlantRestRad);
      measured_before = measured;
      if (!at_rest && motors() == EgmMotors::kOn) plant_->Follow(servo, o_.cycle_s);
      const JointVector now = plant_->Measured();
      std::lock_guard<std::mutex> lock(mutex_);
      q_ = now;
    }
    if (on_joints) on_joints(t, joints());

    // this cycle's message
    if (o_.sequence_reset_at_s >= 0.0 && t >= o_.sequence_reset_at_s && !reset_done) seq = 0, reset_done = true;
    const bool silent = o_.silence_at_s >= 0.0 && t >= o_.silence_at_s && t < o_.silence_at_s + o_.silence_s;
    EgmRobotMessage m;
    m.has_seqno = m.has_tm = true;
    m.seqno = seq++;
    m.tm_ms = static_cast<uint32_t>(std::llround(t * 1e3));
    m.has_feedback = m.has_planned = true;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (int j = 0; j < 6; ++j) m.feedback_deg[j] = RadToEgmDeg(q_[j]), m.planned_deg[j] = RadToEgmDeg(reference_[j]);
      m.motors = motors_;
      m.mci = mci_;
      m.rapid = rapid_;
    }
    m.has_convergence = true;
    m.convergence_met = false;
    const size_t size = codec_.EncodeRobot(m, out, sizeof out, &why);
    if (size == 0) throw std::logic_error("fake-egm: " + why);
    if (silent || u01(rng) < o_.loss) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.lost;
      continue;
    }
    auto send = [&](const uint8_t* b, size_t s) {
      socket_.SendTo(b, s, o_.link);
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.sent;
    };
    if (held_size == 0 && o_.reorder > 0.0 && u01(rng) < o_.reorder) {
      std::copy(out, out + size, held);  // sent after the next one
      held_size = size;
      continue;
    }
    send(out, size);
    awaiting_reply = true;
    if (o_.duplicate > 0.0 && u01(rng) < o_.duplicate) send(out, size);
    if (held_size) send(held, held_size), held_size = 0;
  }
}

}  // namespace octsuture::hil
