// The one interface through which the core moves the robot (docs/design.md §2).
// Implementations: the simulated arm (sim/) and the ABB EGM link (hil/).
#pragma once

#include <numbers>
#include <vector>

#include "octsuture/kinematics/robot_model.h"

namespace octsuture {

// A joint trajectory: knots q_i (rad) reached at times t_i (s), t_0 = 0,
// strictly increasing; the arm interpolates linearly between knots.
struct JointTrajectory {
  std::vector<double> t_s;
  std::vector<JointVector> q_rad;
};

// A joint angle in degrees and back, as a controller's interface carries
// joints (EGM's): the one conversion the bench's link and the simulated
// world share, so that a reading that survives the trip is the same bits on
// either backend.
inline double JointRadToDeg(double rad) { return rad * 180.0 / std::numbers::pi; }
inline double JointDegToRad(double deg) { return deg * std::numbers::pi / 180.0; }

class Arm {
 public:
  virtual ~Arm() = default;
  // measured joint positions (rad)
  virtual JointVector JointPositions() = 0;
  // runs the trajectory to its end, or throws if the arm refuses or faults
  virtual void Execute(const JointTrajectory& trajectory) = 0;
  // stops as soon as possible, holding position
  virtual void Stop() = 0;
};

}  // namespace octsuture
