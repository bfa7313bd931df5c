// Pieces of the ABB Externally Guided Motion (EGM) link that do not need the
// network: the wire's units, and the 4 ms setpoint stream a joint trajectory
// becomes.  (EGM speaks degrees for joints and mm for positions.)
#pragma once

#include <array>
#include <vector>

#include "octsuture/kinematics/arm.h"

namespace octsuture::hil {

constexpr double kEgmCycle_s = 0.004;  // EGM's default sensor cycle (ABB Application manual – EGM)

double RadToEgmDeg(double rad);
double EgmDegToRad(double deg);
double MToEgmMm(double m);
double EgmMmToM(double mm);

// One joint setpoint per cycle from t = 0 to the trajectory's end (the last
// knot included), in degrees, linearly interpolated.  Throws
// std::invalid_argument naming the knot when times do not increase or a
// segment demands more than the given joint speeds (rad/s).
std::vector<std::array<double, 6>> EgmSetpointsDeg(const JointTrajectory& trajectory,
                                                   const std::vector<double>& max_speed_rad_s,
                                                   double cycle_s = kEgmCycle_s);

}  // namespace octsuture::hil
