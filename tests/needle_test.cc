#include "octsuture/kinematics/needle.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace octsuture {
namespace {

constexpr double kTol = 1e-12;

TEST(Needle, GeometryOfTheFourZeroHalfCircle) {
  const NeedleGeometry g;
  EXPECT_NEAR(g.radius_m(), 13e-3 / std::numbers::pi, kTol);  // ≈ 4.138 mm
  // centreline: a 12 mm arc plus a 1 mm straight tip, ≈ 180° in all
  const double tip_angle = std::atan2(g.tip_length_m, g.radius_m());
  EXPECT_NEAR(g.body_angle_rad() + tip_angle, std::numbers::pi, 0.01);
  // the body lies on the circle about the centre
  for (double s : {0.0, 3e-3, 6e-3, g.body_length_m()})
    EXPECT_NEAR((g.BodyPoint(s) - g.p_NC()).norm(), g.radius_m(), kTol);
  // the tip point lies off the circle: tip and body follow different paths
  EXPECT_NEAR((g.p_NTip() - g.p_NC()).norm(), std::hypot(g.radius_m(), g.tip_length_m), kTol);
  EXPECT_NEAR((g.p_NBody() - g.p_NC()).norm(), g.radius_m(), kTol);
  EXPECT_NEAR((g.p_NTail() - g.BodyPoint(g.body_length_m())).norm(), 0.0, kTol);
  // the frame's axes: x_N is the centreline's direction at the origin
  const Eigen::Vector3d t = (g.BodyPoint(0.0) - g.BodyPoint(1e-9)) / 1e-9;  // error ≈ h / 2r
  EXPECT_NEAR((t - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-6);
}

TEST(Needle, SurfaceCloudLiesOnTheSurface) {
  const NeedleGeometry g;
  const auto cloud = SampleNeedleSurface(g, 20e-6);
  EXPECT_GT(cloud.size(), 20000u);
  const double a = 0.5 * g.width_m;
  int tip = 0;
  for (const auto& p : cloud) {
    EXPECT_NEAR(p.n_N.norm(), 1.0, 1e-12);
    if (p.tip) {
      ++tip;
      // on the cone: radius a (1 − x/L) about the x axis
      const double x = p.p_N.x();
      ASSERT_GE(x, -kTol);
      ASSERT_LE(x, g.tip_length_m + kTol);
      EXPECT_NEAR(std::hypot(p.p_N.y(), p.p_N.z()), a * (1.0 - x / g.tip_length_m), 1e-12);
    } else {
      // on the torus or its end cap: within a of the centreline circle
      const Eigen::Vector3d d = p.p_N - g.p_NC();
      const double in_plane = std::hypot(d.x(), d.y());
      EXPECT_LE(std::hypot(in_plane - g.radius_m(), d.z()), a + 1e-12);
      EXPECT_LE(p.p_N.x(), 1e-12);  // behind the tip
    }
  }
  // the tip's share of the cloud is about its share of the surface (cone vs tube)
  EXPECT_GT(tip, 100);
  EXPECT_LT(tip, static_cast<int>(cloud.size() / 10));
}

TEST(Needle, CapsulesContainTheNeedle) {
  const NeedleGeometry g;
  const auto caps = NeedleCollisionCapsules(g, 24);
  for (const auto& p : SampleNeedleSurface(g, 40e-6)) {
    double inside = INFINITY;
    for (const auto& c : caps) {
      const Eigen::Vector3d ab = c.b_N - c.a_N;
      const double t = std::clamp((p.p_N - c.a_N).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      inside = std::min(inside, (p.p_N - (c.a_N + t * ab)).norm() - c.radius_m);
    }
    EXPECT_LE(inside, 1e-12);
  }
}

TEST(Needle, NominalGraspPutsTheNeedleInTheJaws) {
  const NeedleGeometry g;
  Grasp grasp;
  grasp.arc_position_m = 8e-3;
  const Pose X_DN = GraspToX_DN(g, grasp);
  // the grasped centreline point is D's origin
  EXPECT_LT((X_DN * g.BodyPoint(8e-3)).norm(), kTol);
  // the centre lies r along +y_D, the needle's plane is normal to z_D
  EXPECT_LT((X_DN * g.p_NC() - Eigen::Vector3d(0, g.radius_m(), 0)).norm(), kTol);
  EXPECT_LT(((X_DN.linear() * Eigen::Vector3d::UnitZ()) - Eigen::Vector3d::UnitZ()).norm(), kTol);
  // a tilt turns the needle's plane about y_D by that angle
  grasp.tilt_rad = 0.1;
  const Pose X_DN_tilt = GraspToX_DN(g, grasp);
  EXPECT_NEAR(std::acos((X_DN_tilt.linear() * Eigen::Vector3d::UnitZ()).z()), 0.1, 1e-12);
  EXPECT_LT((X_DN_tilt * g.BodyPoint(8e-3)).norm(), kTol);  // about the grasped point
}

TEST(Needle, RejectsImpossibleGeometry) {
  NeedleGeometry g;
  g.tip_length_m = 20e-3;
  std::string why;
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("needle.tip_length_m"), std::string::npos);
  EXPECT_THROW(SampleNeedleSurface(g, 20e-6), std::invalid_argument);
}

}  // namespace
}  // namespace octsuture
