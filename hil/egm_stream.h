// The ABB Externally Guided Motion (EGM) link's units: EGM speaks degrees
// for joints and mm for positions, on a 4 ms cycle.  (The setpoint stream a
// trajectory becomes is the link's: EgmMotionSetpoints, hil/egm_arm.h.)
#pragma once

namespace octsuture::hil {

constexpr double kEgmCycle_s = 0.004;  // EGM's default sensor cycle (ABB Application manual – EGM)

// (the core's JointRadToDeg / JointDegToRad, which the simulated world shares)
double RadToEgmDeg(double rad);
double EgmDegToRad(double deg);
double MToEgmMm(double m);
double EgmMmToM(double mm);

}  // namespace octsuture::hil
