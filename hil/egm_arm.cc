#include "hil/egm_arm.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "hil/detail.h"
#include "hil/egm_stream.h"

namespace octsuture::hil {

using Clock = std::chrono::steady_clock;

namespace {
double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
using detail::Number;

JointVector ToRad(const std::array<double, 6>& deg) {
  JointVector q;
  for (int j = 0; j < 6; ++j) q[j] = EgmDegToRad(deg[j]);
  return q;
}
}  // namespace

std::vector<JointVector> EgmMotionSetpoints(const JointTrajectory& tr, double cycle_s, double max_accel) {
  const size_t n = tr.t_s.size();
  if (n == 0 || n != tr.q_rad.size())
    throw std::invalid_argument("EGM motion: a trajectory needs as many times as knots, and at least one");
  if (tr.t_s[0] != 0.0) throw std::invalid_argument("EGM motion: knot 0 must be at t = 0");
  if (!(cycle_s > 0.0) || !(max_accel > 0.0)) throw std::invalid_argument("EGM motion: cycle and acceleration must be positive");
  // each segment's joint velocity on the trajectory's own clock τ
  std::vector<JointVector> v(n > 1 ? n - 1 : 0);
  double vpeak = 0.0;
  for (size_t i = 1; i < n; ++i) {
    const double dt = tr.t_s[i] - tr.t_s[i - 1];
    if (!(dt > 0.0) || !std::isfinite(tr.t_s[i]))
      throw std::invalid_argument("EGM motion: knot " + std::to_string(i) + ": times must increase");
    v[i - 1] = (tr.q_rad[i] - tr.q_rad[i - 1]) / dt;
    vpeak = std::max(vpeak, v[i - 1].cwiseAbs().maxCoeff());
  }
  if (n == 1 || vpeak == 0.0) return {tr.q_rad.front()};
  // The clock's speed u = dτ/dt, at most 1 (the trajectory's own timing),
  // changes at most at α = max_accel / vpeak, so that the speed along the
  // path changes no joint faster than the limit; it is 0 at both ends (from
  // rest, to rest).  Where the path turns at a knot, a joint's velocity
  // jumps by u · |v_i − v_{i−1}| within a cycle: the knot's u is held to
  // what the limit allows over a cycle.  Where a cycle still breaks the
  // limit (a turn within a ramp: both in one cycle), the knots about it are
  // slowed further and the clock made again.
  // (the clock planned 0.1 % under the limit: sampled, a ramp through a
  // turning knot comes out a few ppm over what it was planned to)
  const double planned_accel = max_accel * (1.0 - 1e-3);
  const double alpha = planned_accel / vpeak;
  std::vector<double> cap(n, 1.0);
  cap.front() = cap.back() = 0.0;
  for (size_t i = 1; i + 1 < n; ++i) {
    const double jump = (v[i] - v[i - 1]).cwiseAbs().maxCoeff();
    if (jump > 0.0) cap[i] = std::min(1.0, planned_accel * cycle_s / jump);
  }
  const double T = tr.t_s.back();
  std::vector<JointVector> out;
  std::vector<double> at;  // each setpoint's τ
  for (int attempt = 0;; ++attempt) {
    std::vector<double> u = cap;
    auto reach = [&](double from, double length) { return std::sqrt(from * from + 2.0 * alpha * length); };
    for (size_t i = 0; i + 1 < n; ++i) u[i + 1] = std::min(u[i + 1], reach(u[i], tr.t_s[i + 1] - tr.t_s[i]));
    for (size_t i = n - 1; i > 0; --i) u[i - 1] = std::min(u[i - 1], reach(u[i], tr.t_s[i] - tr.t_s[i - 1]));
    // each segment: from u_a up at α to a peak, on at the peak, down at α
    // to u_b — pieces of constant acceleration in time
    struct Piece {
      double t0, tau0, u0, accel;
    };
    std::vector<Piece> pieces;
    double t = 0.0;
    for (size_t i = 0; i + 1 < n; ++i) {
      const double a = u[i], b = u[i + 1], L = tr.t_s[i + 1] - tr.t_s[i];
      const double peak = std::max({a, b, std::min(1.0, std::sqrt(alpha * L + 0.5 * (a * a + b * b)))});
      const double up = (peak * peak - a * a) / (2.0 * alpha), down = (peak * peak - b * b) / (2.0 * alpha);
      const double on = std::max(0.0, L - up - down);
      double tau = tr.t_s[i];
      pieces.push_back({t, tau, a, alpha});
      t += (peak - a) / alpha, tau += up;
      if (on > 0.0) {
        pieces.push_back({t, tau, peak, 0.0});
        t += on / peak, tau += on;
      }
      pieces.push_back({t, tau, peak, -alpha});
      t += (peak - b) / alpha;
    }
    const auto cycles = static_cast<size_t>(std::ceil(t / cycle_s - 1e-9));
    out.clear();
    at.clear();
    out.reserve(cycles + 1);
    size_t piece = 0, seg = 0;
    for (size_t k = 0; k <= cycles; ++k) {
      const double tk = static_cast<double>(k) * cycle_s;
      while (piece + 1 < pieces.size() && pieces[piece + 1].t0 <= tk) ++piece;
      const Piece& p = pieces[piece];
      const double dt = std::max(0.0, tk - p.t0);
      // a decelerating piece ends at its speed's floor: no further
      const double run = p.accel < 0.0 ? std::min(dt, p.u0 / -p.accel) : dt;
      const double s = k == cycles ? T : std::clamp(p.tau0 + p.u0 * run + 0.5 * p.accel * run * run, 0.0, T);
      while (seg + 2 < n && tr.t_s[seg + 1] < s) ++seg;
      const double f = (s - tr.t_s[seg]) / (tr.t_s[seg + 1] - tr.t_s[seg]);
      out.push_back(tr.q_rad[seg] + std::clamp(f, 0.0, 1.0) * (tr.q_rad[seg + 1] - tr.q_rad[seg]));
      at.push_back(s);
    }
    // every cycle's change of step within the limit (from rest, to rest)?
    const double limit = max_accel * cycle_s * cycle_s * (1.0 - 1e-9);
    bool slowed = false;
    for (size_t k = 0; k <= out.size() && attempt < 40; ++k) {
      const JointVector step = k < out.size() ? JointVector(out[k] - out[k == 0 ? 0 : k - 1]) : JointVector::Zero();
      const JointVector before = k >= 2 && k - 1 < out.size() ? JointVector(out[k - 1] - out[k - 2]) : JointVector::Zero();
      if ((step - before).cwiseAbs().maxCoeff() <= limit) continue;
      // the knots within the cycles about it
      const double lo = at[k >= 2 ? k - 2 : 0], hi = at[std::min(k, out.size() - 1)];
      for (size_t i = 1; i + 1 < n; ++i)
        if (tr.t_s[i] >= lo && tr.t_s[i] <= hi && cap[i] > 0.0) cap[i] *= 0.7, slowed = true;
    }
    if (!slowed) break;  // within the limit (or past the tries: the supervisor's check refuses it)
  }
  return out;
}

EgmArm::EgmArm(const RobotModel& model, const EgmLinkOptions& options, TipFunction tip)
    : options_(options), socket_(options.local), supervisor_(model, options.safety, std::move(tip)) {
  std::string why;
  if (!options.safety.IsValid(&why)) throw std::invalid_argument("EGM link: " + why);
  t0_ = Clock::now();
  if (!options.log_path.empty()) log_ = std::make_unique<CycleLogWriter>(options.log_path);
  why_.reserve(512);
  thread_ = std::thread([this] { Loop(); });
}

EgmArm::~EgmArm() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
  if (log_) {
    try {
      log_->Close();
    } catch (...) {
      // the log stays under its .partial name
    }
  }
}

void EgmArm::Log(CycleEvent e, const EgmRobotMessage& m, const JointVector& commanded, uint32_t count,
                 const char* reason) {
  if (!log_) return;
  CycleRecord r;
  r.t_s = Seconds(Clock::now() - t0_);
  r.seqno = m.seqno;
  r.tm_ms = m.tm_ms;
  r.count = count;
  r.event = e;
  r.motors = static_cast<uint8_t>(m.motors);
  r.mci = static_cast<uint8_t>(m.mci);
  r.rapid = static_cast<uint8_t>(m.rapid);
  r.measured_deg = m.feedback_deg;
  for (int j = 0; j < 6; ++j) r.commanded_deg[j] = RadToEgmDeg(commanded[j]);
  if (reason) std::strncpy(r.reason, reason, sizeof r.reason - 1);
  std::lock_guard<std::mutex> lock(log_mutex_);
  log_->Write(r);
}

void EgmArm::Reply(const JointVector& q, const EgmRobotMessage& m) {
  EgmSensorMessage s;
  s.seqno = m.seqno;
  s.tm_ms = m.tm_ms;
  for (int j = 0; j < 6; ++j) s.joints_deg[j] = RadToEgmDeg(q[j]);
  const size_t n = codec_.EncodeSensor(s, out_, sizeof out_, &why_);
  if (n == 0) throw std::logic_error("EGM link: " + why_);  // (the supervisor has checked every value)
  socket_.SendTo(out_, n, controller_);
}

void EgmArm::Fault(CycleEvent e, const EgmRobotMessage& m, const char* reason, bool hold, uint32_t count) {
  const JointVector q = ToRad(m.feedback_deg);
  Log(e, m, q, count, reason);
  if (hold && controller_.port != 0) {
    try {
      Reply(q, m);
      Log(CycleEvent::kHold, m, q, 0, "held at the measured position");
    } catch (const std::exception&) {
      Log(CycleEvent::kError, m, q, 0, "the hold could not be sent");
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (latched_.empty()) latched_ = reason;
  if (motion_) {
    motion_result_ = reason;
    motion_ = nullptr;
  }
  changed_.notify_all();
}

void EgmArm::Loop() {
  const double cycle_ms = options_.safety.cycle_s * 1e3, watchdog = options_.safety.watchdog_s;
  EgmRobotMessage m, last;
  bool have_last = false;
  const std::vector<JointVector>* motion = nullptr;  // the thread's copy of motion_
  size_t k = 0;
  bool first = false;
  {
    const bool rt = TryRealtimeScheduling(options_.realtime_priority);
    std::snprintf(text_, sizeof text_, rt ? "the link's thread under SCHED_FIFO, priority %d"
                                          : "the link's thread under the ordinary scheduler (SCHED_FIFO %d not allowed)",
                  options_.realtime_priority);
    Log(CycleEvent::kNote, m, hold_, 0, text_);
  }
  Clock::time_point last_valid = Clock::now();
  double end_t = 0.0, rest_t = 0.0;  // the controller's clock at the motion's last setpoint, and since the arm rests
  JointVector q_prev = JointVector::Zero();
  bool end_reached = false, latched = false;
  UdpEndpoint from;
  const char* why = nullptr;
  while (!quit_) {
    const Clock::time_point now0 = Clock::now();
    bool pending = false;
    Clock::time_point posted;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending = motion_ != nullptr && !motion_started_;
      posted = posted_;
      latched = !latched_.empty();
    }
    // a motion in progress (or waiting for its first message) is watched:
    // past the deadline without a valid message (none, or only bad or stale
    // ones), the watchdog holds and stops it
    const bool watched = motion || pending;
    const Clock::time_point deadline =
        (motion ? last_valid : std::max(last_valid, posted)) +
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(watchdog));
    if (watched && now0 >= deadline) {
      // the record's count: how late past the deadline the thread woke (µs; the host's scheduling)
      const auto late_us = std::chrono::duration_cast<std::chrono::microseconds>(now0 - deadline).count();
      std::snprintf(text_, sizeof text_, "watchdog: no valid controller message for %.0f ms", watchdog * 1e3);
      Fault(CycleEvent::kWatchdog, last, text_, motion != nullptr && have_last, static_cast<uint32_t>(late_us));
      motion = nullptr;
      continue;
    }
    const double wait = watched ? Seconds(deadline - now0) : 0.05;
    const long n = socket_.Receive(buf_, sizeof buf_, wait, &from);
    const Clock::time_point now = Clock::now();
    if (stop_requested_ && !latched) {
      Fault(CycleEvent::kOperatorStop, last, "the operator stopped the motion", motion != nullptr && have_last);
      motion = nullptr;
      continue;
    }
    if (n < 0) continue;  // (the watchdog's check is the loop's first)
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.messages;
    }
    if (static_cast<size_t>(n) > kEgmMaxDatagram || !codec_.DecodeRobot(buf_, static_cast<size_t>(n), &m, &why_) ||
        !m.has_feedback) {
      if (m.has_feedback == false && why_.empty()) why_ = "an EgmRobot message without feedBack joints";
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++counts_.bad;
      }
      Log(CycleEvent::kBadMessage, last, hold_, 0, why_.c_str());
      why_.clear();
      continue;
    }
    if (latched) continue;  // a stopped link sends nothing more
    uint32_t cycles = 1;
    if (have_last && m.has_seqno && last.has_seqno) {
      const uint32_t ahead = m.seqno - last.seqno;  // modulo 2^32
      if (ahead == 0 || ahead > 0x80000000u) {
        if (last.seqno - m.seqno < 64 && !(m.seqno <= 1 && last.seqno > 1)) {
          {
            std::lock_guard<std::mutex> lock(mutex_);
            ++counts_.stale;
          }
          Log(CycleEvent::kStale, m, hold_, last.seqno - m.seqno, "older than a message answered: not answered");
          continue;
        }
        Fault(CycleEvent::kSequenceReset, m, "the controller's message count started over (a new EGM session)",
              motion != nullptr);
        motion = nullptr;
        last = m;
        continue;
      }
      if (ahead > 1) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          ++counts_.gaps;
          counts_.lost += ahead - 1;
        }
        Log(CycleEvent::kGap, m, hold_, ahead - 1, "messages missing before this one");
      }
      cycles = ahead;
      if (m.has_tm && last.has_tm)
        cycles = static_cast<uint32_t>(std::max(1.0, std::round((m.tm_ms - last.tm_ms) / cycle_ms)));
    }
    controller_ = from;
    last_valid = now;
    const JointVector q_meas = ToRad(m.feedback_deg);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!have_measured_) {
        hold_ = q_meas;
        supervisor_.StartAt(hold_);
      }
      have_measured_ = true;
      measured_ = q_meas;
      if (!motion && motion_ && !motion_started_) {
        motion = motion_;
        motion_started_ = true;
        k = 0;
        first = true;  // the motion's first message is answered with its first setpoint
        end_reached = false;
        supervisor_.StartAt(hold_);
      }
      changed_.notify_all();
    }
    if (!have_last) Log(CycleEvent::kActivate, m, q_meas, 0, "the first message: the command is the measured position");
    have_last = true;
    last = m;
    const bool running = m.motors == EgmMotors::kOn && m.mci == EgmMci::kRunning && m.rapid == EgmRapid::kRunning;
    if (motion && !running) {
      std::snprintf(text_, sizeof text_, "the controller stopped: motors %s, EGM %s, RAPID %s",
                    EgmMotorsName(m.motors), EgmMciName(m.mci), EgmRapidName(m.rapid));
      Fault(CycleEvent::kControllerStop, m, text_, false);
      motion = nullptr;
      continue;
    }
    if (motion && !supervisor_.CheckTracking(q_meas, &why)) {
      Fault(CycleEvent::kTracking, m, why, true);
      motion = nullptr;
      continue;
    }
    JointVector q = hold_;
    uint32_t index = 0;
    if (motion) {
      k = first ? 0 : std::min(k + cycles, motion->size() - 1);
      first = false;
      index = static_cast<uint32_t>(k);
      q = (*motion)[k];
      if (!supervisor_.CheckCommand(q, static_cast<int>(cycles), &why)) {
        Fault(CycleEvent::kRefused, m, why, true);
        motion = nullptr;
        continue;
      }
    }
    try {
      Reply(q, m);
    } catch (const std::exception& e) {
      Fault(CycleEvent::kError, m, e.what(), false);
      motion = nullptr;
      continue;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.answered;
    }
    Log(CycleEvent::kCycle, m, q, index, nullptr);
    // the motion ends once the arm has come to rest after its last setpoint
    // (on the controller's clock): slower than rest_speed for settle_s; a
    // load may hold it off the command (the tracking bound limits by how much)
    const double t_ctrl = m.has_tm ? m.tm_ms * 1e-3 : Seconds(now - t0_);
    const bool moving = (q_meas - q_prev).cwiseAbs().maxCoeff() >
                        options_.rest_speed_rad_s * options_.safety.cycle_s * static_cast<double>(cycles);
    q_prev = q_meas;
    if (motion && k + 1 == motion->size()) {
      if (!end_reached) end_reached = true, end_t = rest_t = t_ctrl;
      if (moving) rest_t = t_ctrl;
      if (t_ctrl - rest_t >= options_.settle_s) {
        Log(CycleEvent::kDone, m, q, index, "the motion's end reached, the arm at rest");
        std::lock_guard<std::mutex> lock(mutex_);
        hold_ = q;
        motion_ = nullptr;
        motion_result_.clear();
        motion = nullptr;
        changed_.notify_all();
      } else if (t_ctrl - end_t > options_.settle_timeout_s) {
        Fault(CycleEvent::kError, m, "the arm did not come to rest at the motion's end in time", true);
        motion = nullptr;
      }
    }
  }
}

JointVector EgmArm::JointPositions() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!changed_.wait_for(lock, std::chrono::duration<double>(options_.connect_timeout_s), [&] { return have_measured_; }))
    throw std::runtime_error("EGM link: no message from the controller on UDP port " + std::to_string(port()) +
                             " in " + Number(options_.connect_timeout_s) + " s");
  return measured_;
}

void EgmArm::Execute(const JointTrajectory& trajectory) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!latched_.empty()) throw std::runtime_error("EGM link: stopped earlier (" + latched_ + "): no further motion");
  }
  std::vector<JointVector> setpoints =
      EgmMotionSetpoints(trajectory, options_.safety.cycle_s, options_.safety.max_accel_rad_s2);
  const JointVector q = JointPositions();
  JointVector hold;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    hold = hold_;
  }
  // the stream starts at the hold command, not at the first knot (the
  // measured joints, which a load on the arm holds off the command): the
  // difference fades out over the motion's first kStartFade_s
  {
    const JointVector d = hold - setpoints.front();
    const double c = options_.safety.cycle_s;
    for (size_t k = 0; k < setpoints.size(); ++k) {
      const double u = std::min(1.0, static_cast<double>(k) * c / kStartFade_s);
      if (u >= 1.0) break;
      setpoints[k] += 0.5 * (1.0 + std::cos(std::numbers::pi * u)) * d;
    }
  }
  std::string why;
  auto refuse = [&](const std::string& reason) {
    EgmRobotMessage none;
    Log(CycleEvent::kRefused, none, hold, 0, reason.c_str());
    throw std::runtime_error("EGM link: motion refused before sending: " + reason);
  };
  const JointVector off = (trajectory.q_rad.front() - q).cwiseAbs();
  int j = 0;
  if (off.maxCoeff(&j) > options_.start_tolerance_rad) {
    std::ostringstream o;
    o << "the motion starts " << off[j] << " rad from where joint " << j + 1 << " is measured (tolerance "
      << options_.start_tolerance_rad << ")";
    refuse(o.str());
  }
  if (!supervisor_.CheckStream(hold, setpoints, &why)) refuse(why);
  std::unique_lock<std::mutex> lock(mutex_);
  motion_ = &setpoints;
  motion_started_ = false;
  motion_result_.clear();
  posted_ = Clock::now();
  changed_.wait(lock, [&] { return motion_ == nullptr; });
  if (!motion_result_.empty()) throw std::runtime_error("EGM link: " + motion_result_);
}

void EgmArm::Stop() { stop_requested_ = true; }

EgmArm::Counts EgmArm::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

std::string EgmArm::latched() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latched_;
}

}  // namespace octsuture::hil
