// The simulated IRB 120 behind the core's Arm interface: a computed-torque
// servo on the MuJoCo arm follows joint trajectories; it refuses what the
// real controller (and the core) would refuse, and it carries the robot's
// repeatability error, which its encoders cannot see.
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "octsuture/kinematics/arm.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/scene.h"

namespace octsuture::sim {

struct SimArmOptions {
  double repeatability_m = 10e-6;   // ISO 9283 pose repeatability at the flange; 0: none
  double servo_bandwidth_rad_s = 120.0;
  double settle_time_s = 0.1;       // held at the last knot before Execute returns
  // then held on until the joints are within rest_tolerance_rad of the last
  // knot and still (their speed under the tolerance times the servo's
  // bandwidth), for at most rest_timeout_s: every move ends at the same rest
  // whatever its course, as a controller's does that holds its reference
  double rest_tolerance_rad = 1e-12;
  double rest_timeout_s = 0.3;
  // an arm come to rest this close to its goal (and slower than this) is
  // put exactly on it (the goal plus the repeatability's offset, still; to
  // the nearest bits whose reading survives degrees and back, as the
  // bench's link reads it), so that a move's end does not depend on its
  // course in the last bits either: a whole trial's views see the same arm,
  // and the procedure reads the same joints, on either backend (the arm as
  // placed at its construction, too)
  double snap_tolerance_rad = 1e-9;
  double snap_speed_rad_s = 1e-6;
  // the controller's following of the streamed path: the reference is the
  // path this much late, through a first-order low-pass of this time
  // constant (0: none); the arm lags a path at speed v by v (latency + τ)
  double latency_s = 0.0;
  double filter_time_s = 0.0;
  std::uint64_t seed = 1;
};

class SimArm : public Arm {
 public:
  // checker may be null (no collision check); it must outlive the arm
  SimArm(Scene* scene, const RobotModel& robot, const CollisionChecker* checker, const SimArmOptions& options);

  // the encoders: the joints as the controller believes them to be
  JointVector JointPositions() override;
  // Refuses (std::runtime_error with the reason) knots outside the joint
  // limits, segments faster than the joint speed limits, and paths the
  // collision checker rejects; otherwise runs to the end.
  void Execute(const JointTrajectory& trajectory) override;
  void Stop() override;

  // Streaming, as a controller follows a reference cycle by cycle (the
  // bench's EGM path on the simulated world): BeginStream starts a move
  // toward q_end over about duration_s (the repeatability's new offset faded
  // in over it; the checks are the caller's), Follow steps the servo dt
  // toward the reference, EndStream ends it (where the arm has come to rest
  // at q_end, exactly there, as Execute's moves end).  The same physics and
  // step callback as Execute.
  void BeginStream(const JointVector& q_end, double duration_s);
  void Follow(const JointVector& q_ref, const JointVector& qd_ref, double dt);
  void EndStream();

  void SetChecker(const CollisionChecker* checker) { checker_ = checker; }
  const CollisionChecker* checker() const { return checker_; }
  // called after every physics step with the simulated time (s)
  void SetStepCallback(std::function<void(double t_s)> cb) { on_step_ = std::move(cb); }
  // the hidden joint offset of the current move (true − encoder), rad
  const JointVector& repeatability_offset() const { return offset_; }
  double time_s() const;
  // how many moves have started (each Execute that passed its checks)
  int moves() const { return moves_; }

 private:
  void Step(const JointVector& q_ref, const JointVector& qd_ref);
  void NewOffset(const JointVector& q);
  bool AtRest(const JointVector& q_ref) const;
  void SnapToRest(const JointVector& q_goal);

  Scene* scene_;
  const RobotModel* robot_;
  const CollisionChecker* checker_;
  SimArmOptions opt_;
  std::mt19937_64 rng_;
  JointVector offset_ = JointVector::Zero();
  bool stop_ = false;
  int moves_ = 0;
  std::function<void(double)> on_step_;
  std::vector<double> M_;  // mass matrix work space, (nv x nv)
  // a stream's offsets and clock
  JointVector stream_from_ = JointVector::Zero(), stream_to_ = JointVector::Zero(), stream_goal_ = JointVector::Zero();
  double stream_t_ = 0.0, stream_T_ = 0.0;
  bool streaming_ = false;
};

}  // namespace octsuture::sim
