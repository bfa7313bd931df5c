// The stitch's joint path on the default workcell: a wide, deep U wound whose
// stitch brings the driver's jaws down to the tissue before the tip is out,
// refused without a regrasp and completed with one; the regrasp's geometry
// (the new grasp, the slide retracing the first leg, the second leg's
// needle on the plan) checked against forward kinematics.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "octsuture/kinematics/ik.h"
#include "octsuture/procedure/procedure.h"
#include "octsuture/procedure/suture_path.h"
#include "octsuture/procedure/suture_planner.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/scenario.h"

namespace octsuture {
namespace {

constexpr double kIkTol_m = 1e-8;     // the IK converges to 1e-10 m; room for the products
constexpr double kIkTol_rad = 1e-8;   // and to 1e-10 rad
constexpr double kExact = 1e-9;

// the U wound (depth D·sqrt(1 − u²), half width hw) in a B-scan across the
// middle of the field, on the tissue block's top face (the default bench:
// the block level, its top at this depth in O)
struct Bench {
  Scenario s = LoadScenario(ProjectPath("scenarios/default.yaml"));
  Workcell w = Workcell::FromScenario(s, "scenarios/default.yaml");
  double surface_depth_m() const {
    for (const Obstacle& ob : w.obstacles)
      if (ob.name == "tissue") {
        // the box's face nearest the scanner: the centre, up by the half size along O's −y
        const Eigen::Vector3d up_W = w.X_WO.linear() * Eigen::Vector3d(0, -1, 0);
        const Eigen::Matrix3d R = ob.box.X_WB.linear();
        double h = 0.0;
        for (int a = 0; a < 3; ++a) h += std::abs(R.col(a).dot(up_W)) * ob.box.half_size_m[a];
        return (w.X_WO.inverse() * (ob.box.X_WB.translation() + h * up_W)).y();
      }
    ADD_FAILURE() << "no tissue obstacle";
    return 0.0;
  }
  WoundAnalysis UWound(double width, double depth) const {
    WoundAnalysis a;
    a.ok = true;
    a.step_m = 10e-6;
    a.x0_m = -4.9e-3;
    const double hw = 0.5 * width;
    for (double x = a.x0_m; x <= 4.9e-3 + 1e-12; x += a.step_m) {
      const double u = x / hw;
      a.height_m.push_back(std::abs(u) < 1.0 ? -depth * std::sqrt(1.0 - u * u) : 0.0);
    }
    a.smooth_m = a.height_m;
    a.start.p_L = {-hw, 0.0};
    a.end.p_L = {hw, 0.0};
    a.deepest.p_L = {0.0, -depth};
    a.depth_m = depth;
    a.width_m = width;
    const Eigen::Vector3d fov = s.oct.field_of_view_m;
    a.origin_O = Eigen::Vector3d(0.0, 0.0, 0.5 * fov.z());
    a.level_origin_m = Eigen::Vector2d(0.5 * fov.x(), surface_depth_m());
    return a;
  }
};

struct Planned {
  SuturePlan plan;
  SuturePath path;
  std::vector<std::string> attempts;
};

Planned Plan(const Bench& b, const WoundAnalysis& wound, bool regrasp) {
  const ProcedureOptions o = ProcedureOptions::FromScenario(b.s);
  SuturePlanOptions po = o.plan;
  SuturePathOptions qo = o.path;
  if (!regrasp) qo.regrasp_max_m = 0.0, po.regrasp_arc_m = 0.0;
  CollisionOptions in_tissue = b.w.collision;
  in_tissue.allow_needle_in_tissue = true;
  const CollisionChecker checker = b.w.MakeChecker(b.w.X_EN_nominal, in_tissue);
  Planned out;
  auto check = [&](const SuturePlan& p, std::string* why, bool* shallower_may) {
    out.path = PlanSuturePath(p, wound, b.w, b.w.X_WO, b.w.X_EN_nominal, b.s.robot.q_home_rad, checker, b.s.ik, qo);
    *why = out.path.message;
    *shallower_may = out.path.collides_before_exit;
    return out.path.ok;
  };
  out.plan = PlanSuture(wound, b.s.needle, po, check, &out.attempts);
  return out;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

TEST(SuturePath, TheGraspMovesBackAlongTheNeedleByTheArc) {
  const NeedleGeometry g;
  const Bench b;
  const double before = GraspArcPosition(g, b.w.X_ED, b.w.X_EN_nominal);
  EXPECT_NEAR(before, b.s.grasp.nominal.arc_position_m, kExact);
  const Pose after = RegraspedX_EN(g, b.w.X_EN_nominal, 1.2e-3);
  EXPECT_NEAR(GraspArcPosition(g, b.w.X_ED, after) - before, 1.2e-3, kExact);
  // the needle turned in its own plane about its own centre
  EXPECT_NEAR((after * g.p_NC() - b.w.X_EN_nominal * g.p_NC()).norm(), 0.0, kExact);
  const Eigen::Vector3d z0 = b.w.X_EN_nominal.linear().col(2), z1 = after.linear().col(2);
  EXPECT_NEAR((z1 - z0).norm(), 0.0, kExact);
}

TEST(SuturePath, AStitchTheJawsWouldEndInTheTissueGoesOnAfterARegrasp) {
  const Bench b;
  // the random wounds' widest and deepest (5.1 x 3.1 mm): without a regrasp
  // the arc is too long for the grasp at every depth down to half
  const WoundAnalysis wound = b.UWound(5.1e-3, 3.1e-3);
  const Planned without = Plan(b, wound, false);
  ASSERT_FALSE(without.plan.ok) << "the wound needs no regrasp:\n" << Join(without.attempts);
  ASSERT_EQ(without.attempts.size(), 7u) << Join(without.attempts);
  EXPECT_NE(without.attempts.back().find("too long for the needle"), std::string::npos) << Join(without.attempts);

  const Planned with = Plan(b, wound, true);
  ASSERT_TRUE(with.plan.ok) << Join(with.attempts);
  std::cout << Join(with.attempts) << "regrasp at milestone " << with.path.regrasp.at_milestone << " of "
            << with.path.milestones.size() + with.path.regrasp.milestones.size() - 1 << ", " << with.path.regrasp.arc_m * 1e3
            << " mm\n";
  const SuturePath& p = with.path;
  ASSERT_TRUE(p.ok) << p.message;
  ASSERT_TRUE(p.regrasp.planned);
  const SuturePath::Regrasp& rg = p.regrasp;
  const NeedleGeometry& g = b.s.needle;
  // the jaws open with the tip through the left bite, at the first leg's end
  ASSERT_EQ(static_cast<int>(p.q.size()), rg.at_milestone + 1);
  EXPECT_GT(rg.arc_m, 0.0);
  EXPECT_LE(rg.arc_m, b.s.planning.path.regrasp_max_m + kExact);
  EXPECT_LE(GraspArcPosition(g, b.w.X_ED, rg.X_EN), g.body_length_m() - b.s.planning.path.regrasp_tail_margin_m + kExact);
  EXPECT_NEAR(GraspArcPosition(g, b.w.X_ED, rg.X_EN) - GraspArcPosition(g, b.w.X_ED, b.w.X_EN_nominal), rg.arc_m, kExact);
  // the second leg starts where the first ended and turns on past the exit
  ASSERT_FALSE(rg.milestones.empty());
  EXPECT_EQ(rg.milestones.front().tip_angle_rad, p.milestones.back().tip_angle_rad);
  EXPECT_LE(rg.milestones.back().tip_angle_rad, with.plan.exit_angle_rad - b.s.planning.path.min_past_exit_rad + kExact);
  // every pose of the second leg puts the needle, in the new grasp, on the plan
  for (size_t k = 0; k < rg.q.size(); ++k) {
    const Pose X_WN = b.w.robot.FramePose(rg.q[k], b.w.tool_link) * rg.X_EN;
    const Pose want = b.w.X_WO * rg.milestones[k].X_ON;
    EXPECT_LT((X_WN.translation() - want.translation()).norm(), kIkTol_m) << "milestone " << k;
    EXPECT_LT(Eigen::AngleAxisd(X_WN.linear().transpose() * want.linear()).angle(), kIkTol_rad) << "milestone " << k;
  }
  // the slide: the first leg's joints back from the regrasp, the driver's
  // pose at its end the one the first leg had arc_m / r earlier, so that the
  // needle in the jaws has not moved
  ASSERT_GE(rg.slide_q.size(), 2u);
  EXPECT_EQ(rg.slide_q.front(), p.q.back());
  EXPECT_EQ(rg.slide_q.back(), rg.q.front());
  const Pose X_WN_open = b.w.robot.FramePose(p.q.back(), b.w.tool_link) * b.w.X_EN_nominal;
  const Pose X_WN_closed = b.w.robot.FramePose(rg.slide_q.back(), b.w.tool_link) * rg.X_EN;
  EXPECT_LT((X_WN_open.translation() - X_WN_closed.translation()).norm(), 2.0 * kIkTol_m);
  EXPECT_LT(Eigen::AngleAxisd(X_WN_open.linear().transpose() * X_WN_closed.linear()).angle(), 2.0 * kIkTol_rad);
  // each leg timed
  EXPECT_EQ(p.stitch.q_rad.size(), p.q.size());
  EXPECT_EQ(rg.slide.q_rad.size(), rg.slide_q.size());
  EXPECT_EQ(rg.stitch.q_rad.size(), rg.q.size());
}

}  // namespace
}  // namespace octsuture
