// The bench's Arm: an ABB controller guided over Externally Guided Motion in
// joint mode.  The PC is EGM's UDP server ("sensor"): the controller sends
// an EgmRobot every cycle (4 ms) and each is answered, to its sender, with
// an EgmSensor naming where the joints go.  A thread of the link answers
// every message from the first on: between motions with the hold position
// (where the arm was first measured, then where each motion ended), during
// a motion with the motion's next setpoint, so that the controller's EGM
// session stays alive while the pipeline scans and thinks.
//
// Per message: decode and check (egm_codec.h), count the sequence (a gap is
// logged, an older message is not answered, a count that starts over stops
// the motion), require motors on and EGM and RAPID running, check tracking,
// check the command (safety_supervisor.h), reply.  The watchdog: no valid
// message for safety.watchdog_s during a motion holds (the measured position
// is sent once more) and stops it.  A stop latches: the link refuses every
// later motion, naming why, until it is made anew.  Every cycle and event
// goes to the log (cycle_log.h).  Nothing is allocated in a cycle.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hil/cycle_log.h"
#include "hil/egm_codec.h"
#include "hil/safety_supervisor.h"
#include "hil/udp.h"
#include "octsuture/kinematics/arm.h"

namespace octsuture::hil {

struct EgmLinkOptions {
  UdpEndpoint local{0, 6510};         // where the link listens (0.0.0.0: every interface); EGM's usual port
  double connect_timeout_s = 10.0;    // a motion waits this long for the controller's first message
  double start_tolerance_rad = 0.01;  // a motion's first knot this close to the measured joints
  // its end: after the last setpoint, the measured joints slower than
  // rest_speed_rad_s for settle_s, within settle_timeout_s (the controller's clock)
  double rest_speed_rad_s = 1e-3;
  double settle_s = 0.1;
  double settle_timeout_s = 2.0;
  SafetyLimits safety;
  std::string log_path;  // the cycle log (empty: none)
  // the link's thread under SCHED_FIFO at this priority where the system
  // allows it (0: the ordinary scheduler); the log's first record says which
  int realtime_priority = 40;
};

// The setpoints of a motion, one per cycle (radians): the trajectory's
// joint path, linearly interpolated between knots, on the trajectory's own
// clock, slowed only where it must be so that no joint changes speed faster
// than `max_accel_rad_s2` over a cycle: rising from rest and falling to
// rest, and through a knot where the path turns more sharply than that
// allows (the path is the same; never faster than its knots' times).  A
// stream that still breaks the limit after the tries is the supervisor's to
// refuse.  Throws std::invalid_argument naming the knot on a trajectory
// whose times do not increase.
std::vector<JointVector> EgmMotionSetpoints(const JointTrajectory& trajectory, double cycle_s, double max_accel_rad_s2);

class EgmArm : public Arm {
 public:
  // A motion's stream starts at the hold command; its difference from the
  // first knot (where the arm is measured: a load holds the arm off its
  // command) fades out over this long, on a half cosine.
  static constexpr double kStartFade_s = 0.25;

  // binds the socket (throws naming the endpoint) and starts the link's thread
  EgmArm(const RobotModel& model, const EgmLinkOptions& options, TipFunction tip = {});
  ~EgmArm() override;
  EgmArm(const EgmArm&) = delete;
  EgmArm& operator=(const EgmArm&) = delete;

  uint16_t port() const { return socket_.port(); }

  JointVector JointPositions() override;  // the latest measured (waits for the first message)
  void Execute(const JointTrajectory& trajectory) override;  // throws std::runtime_error with the stop's reason
  void Stop() override;  // the operator's stop (any thread): the motion holds and its Execute throws; latches

  struct Counts {
    long messages = 0, answered = 0, gaps = 0, lost = 0, stale = 0, bad = 0;
  };
  Counts counts() const;
  // why the link stopped (empty while it may move)
  std::string latched() const;

 private:
  void Loop();
  void Reply(const JointVector& q_rad, const EgmRobotMessage& m);
  void Log(CycleEvent e, const EgmRobotMessage& m, const JointVector& commanded, uint32_t count, const char* reason);
  void Fault(CycleEvent e, const EgmRobotMessage& m, const char* reason, bool hold, uint32_t count = 0);

  EgmLinkOptions options_;
  UdpSocket socket_;
  EgmCodec codec_;
  SafetySupervisor supervisor_;
  std::unique_ptr<CycleLogWriter> log_;
  std::mutex log_mutex_;
  std::chrono::steady_clock::time_point t0_;

  // shared with the thread
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  bool have_measured_ = false;
  JointVector measured_ = JointVector::Zero();
  const std::vector<JointVector>* motion_ = nullptr;  // set by Execute, cleared by the thread when it ends
  bool motion_started_ = false;                       // the thread has taken it up
  std::chrono::steady_clock::time_point posted_;     // when Execute posted it
  std::string motion_result_;                         // the motion's end: empty, or why it stopped
  std::string latched_;
  Counts counts_;
  std::atomic<bool> stop_requested_{false}, quit_{false};

  // the thread's own
  UdpEndpoint controller_{};
  JointVector hold_ = JointVector::Zero();
  uint8_t buf_[kEgmMaxDatagram + 1] = {};
  uint8_t out_[kEgmMaxDatagram] = {};
  std::string why_;
  char text_[128] = {};  // a stop's reason, formatted without allocating

  std::thread thread_;
};

}  // namespace octsuture::hil
