// A fake ABB controller on EGM, for the link's tests and for bringing the
// bench's software up without a robot (`octsuture fake-egm`): every cycle it
// sends an EgmRobot to the link's address and reads the link's EgmSensor
// replies; its joints follow the commanded ones through a controller model —
// the command takes effect `latency_cycles` later, through a first-order
// low-pass, and each joint moves no faster than its speed limit.  It keeps
// the motors', EGM's and RAPID's states: no reply for comm_timeout_s ends
// the EGM session (EGM stopped); a command outside the joint limits switches
// the motors off (EGM in error), as ABB's "input out of bounds" does.
//
// Faults, each by its option: messages lost, sent off their cycle (jitter),
// sent after the next one (reordering), sent twice; silence for a while; the
// RAPID program stopping mid-path; the message count starting over.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

#include "hil/egm_codec.h"
#include "hil/udp.h"
#include "octsuture/kinematics/robot_model.h"

namespace octsuture::hil {

struct FakeEgmOptions {
  UdpEndpoint link{0x7F000001u, 6510};  // where the link listens
  double cycle_s = 0.004;
  JointVector q0_rad = JointVector::Zero();
  JointVector max_speed_rad_s = JointVector::Constant(4.0);
  JointVector lower_rad = JointVector::Constant(-3.0), upper_rad = JointVector::Constant(3.0);
  int latency_cycles = 3;         // a command takes effect this many cycles after it arrives
  double filter_tau_s = 0.008;    // and through a low-pass of this time constant
  double comm_timeout_s = 0.5;    // no reply for this long: the EGM session ends
  double duration_s = 0.0;        // runs this long (0: until told to quit)
  // faults
  double loss = 0.0;        // fraction of messages never sent
  double jitter_s = 0.0;    // each message sent up to this far off its cycle
  double reorder = 0.0;     // fraction of messages held back and sent after the next one
  double duplicate = 0.0;   // fraction sent twice
  double silence_at_s = -1.0, silence_s = 0.0;  // from then, nothing sent for that long
  double stop_at_s = -1.0;            // then the RAPID program stops (EGM with it)
  double sequence_reset_at_s = -1.0;  // then the message count starts over from 0
  uint64_t seed = 1;
  int realtime_priority = 40;  // its thread under SCHED_FIFO where allowed (0: not)
  bool IsValid(std::string* why) const;  // false with *why naming the option
};

// A plant (below) is stepped until its joints rest on the reference, or
// until the reference has been unchanged this long (s of the controller's
// clock), whichever comes first; then it is left alone until the reference
// changes.  A link that must see the plant no longer stepped when a motion
// ends waits at least this long after it.
constexpr double kFakePlantHoldS = 0.4;

// What the fake controller moves, where not its own model of the arm: a
// plant stepped each cycle toward the controller's reference (the
// simulated world's arm, so that a whole trial runs over real UDP).
class FakeEgmPlant {
 public:
  virtual ~FakeEgmPlant() = default;
  virtual JointVector Measured() = 0;                                // the encoders
  virtual void Follow(const JointVector& reference, double dt) = 0;  // one cycle toward it
};

class FakeEgmController {
 public:
  explicit FakeEgmController(const FakeEgmOptions& options);  // binds a free port; throws on bad options
  // cycles until `quit` (or duration_s); blocking
  void Run(const std::atomic<bool>& quit);
  // Moves `plant` instead of its own model (set before Run).  unpaced: the
  // cycles run as fast as the plant steps while it moves (a simulated world
  // is not real-time: its clock is the controller's), and at the wall
  // clock's pace while it rests at its reference.
  void SetPlant(FakeEgmPlant* plant, bool unpaced) { plant_ = plant, unpaced_ = unpaced; }
  // each cycle with the controller's time and joints (a simulated arm follows)
  std::function<void(double t_s, const JointVector& q_rad)> on_joints;

  JointVector joints() const;
  struct Counts {
    long cycles = 0, sent = 0, lost = 0, commands = 0, bad = 0;
    double last_command_s = -1.0;  // the controller's time of the last valid command
    double first_command_s = -1.0;
  };
  Counts counts() const;
  EgmMotors motors() const;
  EgmMci mci() const;

 private:
  FakeEgmOptions o_;
  UdpSocket socket_;
  EgmCodec codec_;
  FakeEgmPlant* plant_ = nullptr;
  bool unpaced_ = false;
  mutable std::mutex mutex_;
  JointVector q_, filtered_, reference_;
  EgmMotors motors_ = EgmMotors::kOn;
  EgmMci mci_ = EgmMci::kRunning;
  EgmRapid rapid_ = EgmRapid::kRunning;
  Counts counts_;
};

}  // namespace octsuture::hil
