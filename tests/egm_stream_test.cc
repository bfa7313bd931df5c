#include "hil/egm_stream.h"

#include <cmath>

#include <gtest/gtest.h>

namespace octsuture::hil {
namespace {

constexpr double kTol = 1e-12;

TEST(EgmUnits, DegreesAndMillimetres) {
  EXPECT_NEAR(RadToEgmDeg(M_PI), 180.0, kTol);
  EXPECT_NEAR(EgmDegToRad(RadToEgmDeg(0.123)), 0.123, kTol);
  EXPECT_NEAR(MToEgmMm(0.302), 302.0, kTol);
  EXPECT_NEAR(EgmMmToM(MToEgmMm(1.5e-5)), 1.5e-5, kTol);
}

}  // namespace
}  // namespace octsuture::hil
