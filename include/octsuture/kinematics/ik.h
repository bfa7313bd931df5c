// Numerical inverse kinematics on SE(3) with joint limits.
#pragma once

#include <string>

#include "octsuture/kinematics/robot_model.h"

namespace octsuture {

struct IkOptions {
  int max_iterations = 60;             // per attempt
  int max_restarts = 8;                // extra attempts from perturbed seeds
  double position_tolerance_m = 1e-10;
  double rotation_tolerance_rad = 1e-10;
  double rotation_weight_m = 0.1;      // length that makes 1 rad cost like this many m
  double restart_spread_rad = 0.5;     // half-width of the seed perturbation on restart
  unsigned restart_seed = 1;           // restarts are deterministic
  // For an arm with a spherical wrist (the axes of joints 4–6 meet in one
  // point, as on the IRB 120), (q4 ± π, −q5, q6 ± π) gives the same flange
  // pose: restarts alternate between the seed's wrist and the flipped one.
  bool wrist_flip = true;
  // solutions this far inside every joint's limits: the bench's safety
  // supervisor refuses a setpoint within hil.safety.joint_margin_rad (2°)
  // of a limit, so that a pose the simulated arm reaches the bench refuses
  // unless the planner keeps at least that clear of them
  double joint_margin_rad = 0.035;
  bool IsValid(std::string* error) const;
};

struct IkSummary {
  bool converged = false;
  double position_residual_m = 0.0;    // |p_WT(q) − p_WT*|
  double rotation_residual_rad = 0.0;  // angle of R_WT(q)ᵀ R_WT*
  int iterations = 0;                  // over all attempts
  int restarts = 0;
  std::string message;                 // why it stopped
};

// Finds q with X_WF(q) · X_FT = X_WT_target and q within the joint limits,
// by Levenberg–Marquardt on the error [p* − p; Log(R* Rᵀ)] with the
// geometric Jacobian, starting from q_seed (clamped into the limits).
// T is a tool frame fixed in link F.  On failure q holds the best attempt.
IkSummary SolveIk(const RobotModel& model, int link_F, const Pose& X_FT, const Pose& X_WT_target,
                  const JointVector& q_seed, JointVector* q, const IkOptions& options = {});

}  // namespace octsuture
