#include "hil/egm_stream.h"

#include <numbers>

namespace octsuture::hil {

double RadToEgmDeg(double rad) { return rad * 180.0 / std::numbers::pi; }
double EgmDegToRad(double deg) { return deg * std::numbers::pi / 180.0; }
double MToEgmMm(double m) { return m * 1e3; }
double EgmMmToM(double mm) { return mm * 1e-3; }

}  // namespace octsuture::hil
