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

JointTrajectory Ramp(double duration_s, double dq_rad) {
  JointTrajectory t;
  t.t_s = {0.0, duration_s};
  JointVector b = JointVector::Zero();
  b[0] = dq_rad;
  t.q_rad = {JointVector::Zero(), b};
  return t;
}

const std::vector<double> kSpeeds(6, 4.0);  // rad/s

TEST(EgmStream, OneSetpointPerCycleLinearlyInterpolated) {
  const auto sp = EgmSetpointsDeg(Ramp(0.1, 0.2), kSpeeds);
  ASSERT_EQ(sp.size(), 26u);  // 0, 4, ..., 100 ms
  EXPECT_NEAR(sp[0][0], 0.0, kTol);
  EXPECT_NEAR(sp[10][0], RadToEgmDeg(0.2 * 0.04 / 0.1), 1e-9);
  EXPECT_NEAR(sp.back()[0], RadToEgmDeg(0.2), kTol);  // the last knot exactly
  EXPECT_NEAR(sp[13][1], 0.0, kTol);
}

TEST(EgmStream, RefusesTooFastOrDisorderedTrajectories) {
  try {
    EgmSetpointsDeg(Ramp(0.01, 1.0), kSpeeds);  // 100 rad/s
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("knot 1: joint 1"), std::string::npos) << e.what();
  }
  JointTrajectory t = Ramp(0.1, 0.1);
  t.t_s[1] = 0.0;
  EXPECT_THROW(EgmSetpointsDeg(t, kSpeeds), std::invalid_argument);
  t.t_s = {0.0};
  EXPECT_THROW(EgmSetpointsDeg(t, kSpeeds), std::invalid_argument);
}

}  // namespace
}  // namespace octsuture::hil
