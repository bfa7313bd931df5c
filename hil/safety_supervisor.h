// The bench's safety supervisor: checks in front of the EGM link that know
// nothing of the planner.  Every command is checked before it is sent (the
// whole setpoint stream of a motion before the motion starts, and each
// command again as it goes), and every controller message as it comes.
// A refusal says which check, which joint or point, and by how much.
//
// Checks:
//  - a command: finite; within the joint limits less a margin; its step from
//    the last command within the speed limit over the cycles between them;
//    its change of step within the acceleration limit; the needle's tip
//    (through the kinematics the pipeline believes) inside a workspace box;
//  - a controller message: the measured joints within a tracking bound of
//    the command sent `lag_cycles` before (the controller's latency);
//  - the watchdog and the operator's stop are the link's (egm_arm.h): the
//    supervisor holds their limits.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/kinematics/robot_model.h"
#include "octsuture/scenario.h"

namespace octsuture::hil {

struct SafetyLimits : SafetySettings {
  // the needle tip's workspace in W (m): a box; empty (lo > hi) checks nothing
  Eigen::Vector3d tip_box_lo_W = Eigen::Vector3d::Constant(1.0), tip_box_hi_W = Eigen::Vector3d::Constant(-1.0);
  double cycle_s = 0.004;
  // false with *why naming the limit when one is out of range
  bool IsValid(std::string* why) const;
};

// The tip's place in W for joints q (the pipeline's kinematics and grasp).
using TipFunction = std::function<Eigen::Vector3d(const JointVector& q)>;

class SafetySupervisor {
 public:
  // limits of `model` less the margin; tip may be empty (no workspace check)
  SafetySupervisor(const RobotModel& model, const SafetyLimits& limits, TipFunction tip = {});

  const SafetyLimits& limits() const { return limits_; }

  // The whole stream of a motion (radians, one per cycle), from the arm's
  // measured position: every check but tracking.  False with *why naming
  // the setpoint.  May allocate (before the motion).
  bool CheckStream(const JointVector& from, const std::vector<JointVector>& setpoints, std::string* why) const;

  // One command as it goes, after the last one sent `cycles` cycles before
  // (1 each cycle; more after lost messages): finite, limits, speed,
  // acceleration.  False with *why (a fixed buffer's text: no allocation).
  bool CheckCommand(const JointVector& q, int cycles, const char** why);
  // The first command of a motion (the measured position): its history.
  void StartAt(const JointVector& q);
  // A controller message's measured joints against the commands' history.
  bool CheckTracking(const JointVector& measured, const char** why);

 private:
  bool Limits(const JointVector& q, std::string* why) const;
  SafetyLimits limits_;
  JointVector lower_, upper_, speed_;
  TipFunction tip_;
  // the last commands, newest first (tracking_lag_cycles + 1 of them)
  std::vector<JointVector> history_;
  int filled_ = 0;
  JointVector last_step_ = JointVector::Zero();  // the last command's mean step per cycle
  int last_cycles_ = 1;                          // over this many cycles
  char why_[160] = {};
};

}  // namespace octsuture::hil
