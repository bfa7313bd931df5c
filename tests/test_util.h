// Shared helpers of the tests: named tolerances, random configurations.
#pragma once

#include <random>
#include <string>

#include "octsuture/kinematics/robot_model.h"
#include "octsuture/scenario.h"

namespace octsuture::testing {

inline std::string DefaultUrdf() { return ProjectPath("models/irb120/irb120_suturing.urdf"); }

// uniform within the joint limits (joint 6 to ±π: the rest repeats)
inline JointVector RandomConfiguration(const RobotModel& m, std::mt19937_64& rng) {
  JointVector q;
  for (int i = 0; i < 6; ++i) {
    const double lo = std::max(m.limits()[i].lower_rad, -3.2), hi = std::min(m.limits()[i].upper_rad, 3.2);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

// The bench exact but for the grasp, the arm's repeatability and the
// tissue's deformation: every other error source of the simulated world off
// (the arm's accuracy, the servo, the scanner's geometry, the tissue's group
// index, the needle's manufacture and load, the tissue's settling, the
// wound's variation). For tests whose figures are those of the method on an
// exact bench; each source has its own test against an analytic case, and
// the error-budget campaign measures them together.
inline Scenario ExactBench(Scenario s) {
  s.errors.robot_accuracy = false;
  s.errors.servo_tracking = false;
  s.errors.scanner_geometry = false;
  s.errors.group_index = false;
  s.errors.needle_manufacture = false;
  s.errors.needle_load = false;
  s.errors.tissue_settling = false;
  s.errors.wound_variation = false;
  return s;
}

}  // namespace octsuture::testing
