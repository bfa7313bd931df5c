#include "hil/egm_stream.h"

#include "octsuture/kinematics/arm.h"

namespace octsuture::hil {

double RadToEgmDeg(double rad) { return JointRadToDeg(rad); }
double EgmDegToRad(double deg) { return JointDegToRad(deg); }
double MToEgmMm(double m) { return m * 1e3; }
double EgmMmToM(double mm) { return mm * 1e-3; }

}  // namespace octsuture::hil
