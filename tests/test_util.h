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

// the exact bench (scenario.h): every error source off but the grasp, the
// arm's repeatability and the tissue's deformation
using ::octsuture::ExactBench;

}  // namespace octsuture::testing
