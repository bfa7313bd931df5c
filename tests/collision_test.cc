#include "octsuture/kinematics/collision.h"

#include <random>

#include <gtest/gtest.h>

#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {
namespace {

constexpr double kTol = 1e-12;
constexpr double kSearchTol = 1e-12;  // the segment–box distance is exact but for rounding

// brute force: the segment sampled finely
double SampledSegmentBoxDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Box& box) {
  double best = INFINITY;
  for (int i = 0; i <= 20000; ++i) best = std::min(best, PointBoxDistance(a + (b - a) * (i / 20000.0), box));
  return best;
}

TEST(Primitives, SegmentSegmentAnalyticCases) {
  // crossing skew lines 1 apart
  EXPECT_NEAR(SegmentSegmentDistance({-1, 0, 0}, {1, 0, 0}, {0, -1, 1}, {0, 1, 1}), 1.0, kTol);
  // parallel, overlapping, 2 apart
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {0.5, 2, 0}, {3, 2, 0}), 2.0, kTol);
  // collinear, end to end with a gap of 0.5
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {1.5, 0, 0}, {3, 0, 0}), 0.5, kTol);
  // degenerate: point to segment
  EXPECT_NEAR(SegmentSegmentDistance({0, 3, 0}, {0, 3, 0}, {-1, 0, 0}, {1, 0, 0}), 3.0, kTol);
  // endpoint regions: closest points at the ends, distance √2
  EXPECT_NEAR(SegmentSegmentDistance({0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {2, 5, 0}), std::sqrt(2.0), kTol);
}

TEST(Primitives, PointAndSegmentToBox) {
  Box box;
  box.X_WB = PoseFromXyzRpy({1, 2, 3}, {0.3, -0.2, 0.9});
  box.half_size_m = {0.1, 0.2, 0.3};
  // a point on the box's +x face, pushed out along the face normal by 0.25
  const Eigen::Vector3d n = box.X_WB.linear().col(0);
  const Eigen::Vector3d on_face = box.X_WB * Eigen::Vector3d(0.1, 0.05, -0.1);
  EXPECT_NEAR(PointBoxDistance(on_face + 0.25 * n, box), 0.25, kTol);
  EXPECT_NEAR(PointBoxDistance(box.X_WB.translation(), box), 0.0, kTol);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector3d a = box.X_WB.translation() + Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d b = box.X_WB.translation() + Eigen::Vector3d(u(rng), u(rng), u(rng));
    EXPECT_NEAR(SegmentBoxDistance(a, b, box), SampledSegmentBoxDistance(a, b, box), 2e-4 + kSearchTol);
    EXPECT_LE(SegmentBoxDistance(a, b, box), SampledSegmentBoxDistance(a, b, box) + kSearchTol);
  }
}

TEST(Primitives, SegmentBoxAnalyticCases) {
  Box box;
  box.X_WB = PoseFromXyzRpy({0.2, -0.1, 0.4}, {0.5, 0.1, -0.7});
  box.half_size_m = {1.0, 1.0, 1.0};
  auto W = [&](double x, double y, double z) { return Eigen::Vector3d(box.X_WB * Eigen::Vector3d(x, y, z)); };
  // through the box
  EXPECT_EQ(SegmentBoxDistance(W(-3, 0.2, 0.1), W(3, -0.4, 0.3), box), 0.0);
  // beside an edge, parallel to it, the edge (1, 1, ·) √2 away
  EXPECT_NEAR(SegmentBoxDistance(W(2, 2, -5), W(2, 2, 5), box), std::sqrt(2.0), kTol);
  // across a corner's region: x + y = 3 at z = 2, nearest at (1.5, 1.5, 2), (0.5, 0.5, 1) outside
  EXPECT_NEAR(SegmentBoxDistance(W(3, 0, 2), W(0, 3, 2), box), std::sqrt(1.5), kTol);
  // pointing away: the nearer end
  EXPECT_NEAR(SegmentBoxDistance(W(5, 0, 0), W(2, 0, 0), box), 1.0, kTol);
  // a point
  EXPECT_NEAR(SegmentBoxDistance(W(1, 4, 1), W(1, 4, 1), box), 3.0, kTol);
}

TEST(Primitives, ClearanceIsSurfaceToSurface) {
  const Capsule c1{{0, 0, 0}, {1, 0, 0}, 0.1}, c2{{0.5, 0.5, 0}, {0.5, 0.5, 1}, 0.15};
  EXPECT_NEAR(Clearance(c1, c2), 0.5 - 0.25, kTol);
  Box box;
  box.half_size_m = {0.5, 0.5, 0.5};
  const Capsule above{{-1, 0, 0.8}, {1, 0, 0.8}, 0.1};
  EXPECT_NEAR(Clearance(above, box), 0.3 - 0.1, kSearchTol);
}

class WorkcellCollisionTest : public ::testing::Test {
 protected:
  Scenario s = LoadScenario("");
  Workcell w = Workcell::FromScenario(s, "(defaults)");
  CollisionChecker checker = w.MakeChecker(w.X_EN_nominal);

  // configuration that puts the needle frame at X_ON (nominal orientation)
  JointVector NeedleAt(const Eigen::Vector3d& p_ON) {
    Pose X_ON = w.NominalX_ON(s);
    X_ON.translation() = p_ON;
    JointVector q;
    const IkSummary r = SolveIk(w.robot, w.tool_link, w.X_EN_nominal, w.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
    EXPECT_TRUE(r.converged) << r.message;
    return q;
  }
  // depth of the tissue's top face below O's origin
  double SurfaceDepth() const {
    const Box& t = w.obstacles[2].box;
    const Eigen::Vector3d top_W = t.X_WB * Eigen::Vector3d(0, 0, t.half_size_m.z());
    return (w.X_WO.inverse() * top_W).y();
  }
  static bool HasContact(const CollisionReport& r, const std::string& a, const std::string& b) {
    for (const auto& c : r.contacts)
      if ((c.body_a.rfind(a, 0) == 0 && c.body_b.rfind(b, 0) == 0) || (c.body_a.rfind(b, 0) == 0 && c.body_b.rfind(a, 0) == 0))
        return true;
    return false;
  }
};

TEST_F(WorkcellCollisionTest, HomeIsFree) {
  const CollisionReport r = checker.Check(s.robot.q_home_rad);
  EXPECT_FALSE(r.collision) << r.closest.body_a << " / " << r.closest.body_b;
  EXPECT_GT(r.min_clearance_m, 1e-3);
}

TEST_F(WorkcellCollisionTest, NeedleTipOneMillimetreInsideTheTissue) {
  ASSERT_EQ(w.obstacles[2].name, "tissue");
  const double depth = SurfaceDepth();
  EXPECT_NEAR(depth, 2.5e-3, 1e-12);  // the default scenario's tissue top is 2.5 mm below O's origin
  // the tip (1 mm ahead of N along +y_O, downward) 1 mm below the surface
  const double tip = s.needle.tip_length_m;
  const JointVector q_in = NeedleAt({5e-3, depth + 1e-3 - tip, 5e-3});
  const CollisionReport in = checker.Check(q_in);
  EXPECT_TRUE(in.collision);
  EXPECT_TRUE(HasContact(in, "needle/", "tissue"));
  // the same pose 1 mm above the surface: the tip capsule's clearance is 1 mm minus its radius
  const JointVector q_out = NeedleAt({5e-3, depth - 1e-3 - tip, 5e-3});
  const CollisionReport out = checker.Check(q_out);
  EXPECT_FALSE(out.collision);
  EXPECT_NEAR(out.min_clearance_m, 1e-3 - 0.5 * s.needle.width_m, 1e-8);
  EXPECT_EQ(out.closest.body_b, "tissue");
  // allowed during a stitch
  CollisionOptions stitch = w.collision;
  stitch.allow_needle_in_tissue = true;
  const CollisionChecker stitching = w.MakeChecker(w.X_EN_nominal, stitch);
  EXPECT_FALSE(stitching.Check(q_in).collision);
}

TEST_F(WorkcellCollisionTest, DriverAgainstTheScannerHead) {
  // the head's underside is 30 mm above O's origin: lift the needle 35 mm
  const CollisionReport r = checker.Check(NeedleAt({5e-3, -35e-3, 5e-3}));
  EXPECT_TRUE(r.collision);
  EXPECT_TRUE(HasContact(r, "driver/", "scanner_head"));
  // 20 mm above O's origin everything is clear of the head
  const CollisionReport below = checker.Check(NeedleAt({5e-3, -20e-3, 5e-3}));
  EXPECT_FALSE(below.collision) << below.closest.body_a << " / " << below.closest.body_b;
}

// the least clearance between a driver capsule and the scanner's head, among
// the contacts of a check whose arm padding takes in every arm link
double DriverHeadClearance(const CollisionReport& r) {
  double least = INFINITY;
  for (const Contact& c : r.contacts)
    if (c.body_a.rfind("driver/", 0) == 0 && c.body_b == "scanner_head") least = std::min(least, c.clearance_m);
  return least;
}

TEST_F(WorkcellCollisionTest, TheScannerHeadMovesWithTheScannersPlace) {
  const JointVector q = NeedleAt({5e-3, -20e-3, 5e-3});
  CollisionOptions all = w.collision;
  all.arm_padding_m = 0.05;  // every arm link within 50 mm of an obstacle is a contact
  const double before = DriverHeadClearance(w.MakeChecker(w.X_EN_nominal, all).Check(q));
  ASSERT_LT(before, 0.02);
  // the scanner raised by 1 mm (−y_O): the driver, below the head's flat
  // underside, stands 1 mm farther from it
  Workcell raised = w;
  Pose X_WO = w.X_WO;
  X_WO.translation() += X_WO.linear() * Eigen::Vector3d(0.0, -1e-3, 0.0);
  raised.PlaceScannerHead(X_WO);
  EXPECT_NEAR(DriverHeadClearance(raised.MakeChecker(w.X_EN_nominal, all).Check(q)), before + 1e-3, 1e-9);
  EXPECT_TRUE(raised.X_WO.isApprox(w.X_WO, 0.0));  // the scenario's place is kept
}

TEST_F(WorkcellCollisionTest, TheArmsPaddingHoldsItsLinksNotTheNeedleAndLetsAPathLeave) {
  const JointVector q = NeedleAt({5e-3, -20e-3, 5e-3});
  CollisionOptions all = w.collision;
  all.arm_padding_m = 0.05;
  const CollisionReport wide = w.MakeChecker(w.X_EN_nominal, all).Check(q);
  const double c = DriverHeadClearance(wide);
  ASSERT_LT(c, 0.02);
  EXPECT_LE(wide.arm_clearance_m, c);
  const double step = 0.1e-3;
  CollisionOptions tight = w.collision, loose = w.collision;
  tight.arm_padding_m = c + step;   // the driver stands inside it
  loose.arm_padding_m = c - step;   // and outside this one
  const CollisionChecker inside = w.MakeChecker(w.X_EN_nominal, tight);
  const CollisionReport in = inside.Check(q);
  EXPECT_TRUE(in.collision);
  EXPECT_TRUE(HasContact(in, "driver/", "scanner_head"));
  EXPECT_NEAR(DriverHeadClearance(in), c, 1e-12);
  EXPECT_FALSE(HasContact(w.MakeChecker(w.X_EN_nominal, loose).Check(q), "driver/", "scanner_head"));
  // the needle keeps its own padding: 1 mm above the tissue, 0.78 mm clear,
  // it is no contact under an arm padding of 2 mm
  CollisionOptions two = w.collision;
  two.arm_padding_m = 2e-3;
  const JointVector above = NeedleAt({5e-3, SurfaceDepth() - 1e-3 - s.needle.tip_length_m, 5e-3});
  EXPECT_FALSE(HasContact(w.MakeChecker(w.X_EN_nominal, two).Check(above), "needle/", "tissue"));
  // a path that starts inside the arm's padding may leave (lower, away from
  // the head), not come closer, nor end inside it from outside
  const JointVector lower = NeedleAt({5e-3, -15e-3, 5e-3}), higher = NeedleAt({5e-3, -20.5e-3, 5e-3});
  ASSERT_GT(DriverHeadClearance(w.MakeChecker(w.X_EN_nominal, all).Check(lower)), c + 2.0 * step);
  EXPECT_FALSE(inside.CheckPath({q, lower}).collision);
  const PathCollisionReport back = inside.CheckPath({lower, q});
  EXPECT_TRUE(back.collision);
  EXPECT_TRUE(HasContact(back.at_first, "driver/", "scanner_head"));
  EXPECT_TRUE(inside.CheckPath({q, higher}).collision);
}

TEST_F(WorkcellCollisionTest, FoldedArmHitsItself) {
  // forearm down (q3 = +70°), wrist bent back (q5 = +120°): the driver swings into the upper arm
  JointVector q = JointVector::Zero();
  q[2] = w.robot.limits()[2].upper_rad;
  q[4] = w.robot.limits()[4].upper_rad;
  const CollisionReport r = checker.Check(q);
  EXPECT_TRUE(r.collision);
  EXPECT_TRUE(HasContact(r, "link_2/upper_arm", "driver/shank"));
  // independent check: the shank's axis passes within the upper arm's radius of its axis
  std::vector<Pose> X_WL;
  w.robot.LinkPoses(q, &X_WL);
  const Pose& X_WD = X_WL[w.robot.LinkIndex("driver")];
  const Eigen::Vector3d a = X_WD * Eigen::Vector3d(0.0022, 0, 0), b = X_WD * Eigen::Vector3d(0.0022, 0, 0.095);
  const double d = SegmentSegmentDistance(a, b, {0, 0, 0.29}, {0, 0, 0.56});
  EXPECT_LT(d, 0.05 + 0.0014);
  // and the unfolded arm is free
  EXPECT_FALSE(checker.Check(JointVector::Zero()).collision);
}

TEST_F(WorkcellCollisionTest, PathCheckFindsTheFirstCollision) {
  const double depth = SurfaceDepth();
  const JointVector above = NeedleAt({5e-3, depth - 2e-3 - s.needle.tip_length_m, 5e-3});
  const JointVector inside = NeedleAt({5e-3, depth + 2e-3 - s.needle.tip_length_m, 5e-3});
  const PathCollisionReport free_path = checker.CheckPath({s.robot.q_home_rad, above});
  EXPECT_FALSE(free_path.collision);
  EXPECT_GT(free_path.samples_checked, 2);
  const PathCollisionReport hit = checker.CheckPath({s.robot.q_home_rad, above, inside});
  ASSERT_TRUE(hit.collision);
  EXPECT_EQ(hit.first_segment, 1);
  // the needle travels 4 mm from 2 mm above to 2 mm below: contact begins about halfway
  // (when the tip capsule, radius 0.224 mm, reaches the surface)
  EXPECT_NEAR(hit.first_fraction, (2e-3 - 0.5 * s.needle.width_m) / 4e-3, 0.05);
}

TEST_F(WorkcellCollisionTest, DenseSamplingBoundsTheMotion) {
  // turning joint 1 by 1 rad moves the needle tip along an arc of length
  // 1 rad × its distance from the joint's axis: the samples must be at most
  // path_resolution_m apart along it
  JointVector b = s.robot.q_home_rad;
  b[0] -= 1.0;  // away from the scanner head
  const PathCollisionReport r = checker.CheckPath({s.robot.q_home_rad, b});
  ASSERT_FALSE(r.collision) << r.at_first.closest.body_a << " / " << r.at_first.closest.body_b;
  const Eigen::Vector3d p_W = w.robot.FramePose(s.robot.q_home_rad, w.tool_link) * w.X_EN_nominal * w.needle.p_NTip();
  const double arc_m = 1.0 * std::hypot(p_W.x(), p_W.y());
  EXPECT_GE(r.samples_checked - 1, static_cast<int>(arc_m / w.collision.path_resolution_m));
}

}  // namespace
}  // namespace octsuture
