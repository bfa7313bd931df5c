// The suture planner on analytic wound profiles: symmetric and lopsided V
// wounds (equal distances from the deepest point, 80 % depth, the centre
// above the tissue, all four points on the needle's circle) and the refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "octsuture/procedure/suture_path.h"
#include "octsuture/procedure/suture_planner.h"

namespace octsuture {
namespace {

constexpr double kExact = 1e-9;  // m: what the geometry must meet exactly

// A levelled profile h(x) sampled every step from x0, as a wound analysis gives it
WoundAnalysis Profile(const std::function<double(double)>& h, double x_start, double x_end, double x_deep,
                      double x0 = -8e-3, double x1 = 8e-3, double step = 1e-6) {
  WoundAnalysis w;
  w.ok = true;
  w.x0_m = x0;
  w.step_m = step;
  for (double x = x0; x <= x1 + 1e-12; x += step) w.height_m.push_back(h(x));
  w.smooth_m = w.height_m;
  w.start.p_L = {x_start, 0.0};
  w.end.p_L = {x_end, 0.0};
  w.deepest.p_L = {x_deep, h(x_deep)};
  w.depth_m = -h(x_deep);
  w.width_m = x_end - x_start;
  return w;
}

// V wound: rims at xl < xr, apex at xa, depth D
WoundAnalysis VWound(double xl, double xr, double xa, double D) {
  return Profile(
      [=](double x) {
        if (x <= xl || x >= xr) return 0.0;
        return x < xa ? -D * (x - xl) / (xa - xl) : -D * (xr - x) / (xr - xa);
      },
      xl, xr, xa);
}

void ExpectOnCircle(const SuturePlan& p) {
  for (int i = 0; i < 4; ++i) EXPECT_NEAR((p.points_L[i] - p.centre_L).norm(), p.radius_m, kExact) << SuturePointName(i);
}

TEST(SuturePlanner, SymmetricVWoundGivesASymmetricPathAt80PercentDepth) {
  const NeedleGeometry g;
  const double D = 2.0e-3;
  const SuturePlan p = PlanSuture(VWound(-1.75e-3, 1.75e-3, 0.0, D), g);
  ASSERT_TRUE(p.ok) << p.message;
  const Eigen::Vector2d deep(0.0, -D);
  EXPECT_NEAR((p.points_L[kRightExit] - deep).norm(), (p.points_L[kLeftBite] - deep).norm(), kExact);
  EXPECT_NEAR(-p.points_L[kRightExit].y(), 0.8 * D, kExact);
  EXPECT_NEAR(-p.points_L[kLeftBite].y(), 0.8 * D, kExact);
  EXPECT_DOUBLE_EQ(p.depth_fraction, 0.8);
  EXPECT_NEAR(p.centre_L.x(), 0.0, kExact);
  EXPECT_NEAR(p.points_L[kRightBite].x(), -p.points_L[kLeftExit].x(), 2e-6);  // the surface is sampled every µm
  EXPECT_NEAR(p.points_L[kRightBite].y(), 0.0, kExact);
  ExpectOnCircle(p);
  // the walls at 80 % depth: x = ±0.2 · 1.75 mm; the centre sqrt(r² − x²) above them
  EXPECT_NEAR(p.points_L[kRightExit].x(), 0.35e-3, kExact);
  EXPECT_NEAR(p.centre_L.y(), -0.8 * D + std::sqrt(p.radius_m * p.radius_m - 0.35e-3 * 0.35e-3), kExact);
  // the rejected centre is the mirror image below the chord, inside the tissue
  EXPECT_NEAR(p.rejected_centre_L.y(), -0.8 * D - std::sqrt(p.radius_m * p.radius_m - 0.35e-3 * 0.35e-3), kExact);
  // the order along the path: bite and exit on the right, then on the left
  EXPECT_GT(p.points_L[kRightBite].x(), 1.75e-3);
  EXPECT_LT(p.points_L[kLeftExit].x(), -1.75e-3);
  EXPECT_GT(p.bite_angle_rad, p.exit_angle_rad);
}

TEST(SuturePlanner, LopsidedWoundKeepsEqualDistancesFromTheFloor) {
  const NeedleGeometry g;
  const double D = 1.8e-3;
  const SuturePlan p = PlanSuture(VWound(-2.2e-3, 1.0e-3, -0.4e-3, D), g);
  ASSERT_TRUE(p.ok) << p.message;
  // P_d: the middle of the layer within floor_tolerance_m of the apex's
  // depth, a few µm from the apex where the walls' slopes differ
  const Eigen::Vector2d deep = p.deepest_L;
  EXPECT_NEAR(deep.x(), -0.4e-3, 5e-6);
  EXPECT_NEAR((p.points_L[kRightExit] - deep).norm(), p.rho_m, kExact);
  EXPECT_NEAR((p.points_L[kLeftBite] - deep).norm(), p.rho_m, kExact);
  EXPECT_NEAR(-0.5 * (p.points_L[kRightExit].y() + p.points_L[kLeftBite].y()), 0.8 * D, kExact);
  // on their walls: ρ along the steeper right wall climbs more, so its point is the shallower one
  EXPECT_GT(p.points_L[kRightExit].y(), p.points_L[kLeftBite].y());
  ExpectOnCircle(p);
  EXPECT_GT(p.centre_L.y(), 0.0);
}

// A flat-floored (trapezoid) wound whose deepest sample, by the layer's
// noise, lies at one end of its floor: the wall points are equidistant from
// the floor's middle, and the plan is the symmetric one.
TEST(SuturePlanner, TakesTheWallPointsFromTheMiddleOfAFlatFloor) {
  const NeedleGeometry g;
  const double D = 2.1e-3, top = 2.3e-3, floor = 0.9e-3;  // half widths at the rims and on the floor
  const double ripple = 8e-6;                              // less than floor_tolerance_m
  auto trapezoid = [=](double x) {
    const double a = std::abs(x);
    if (a >= top) return 0.0;
    const double h = a <= floor ? -D : -D * (top - a) / (top - floor);
    return a <= floor ? h + ripple * (0.5 + 0.5 * std::sin(x * 2.0e4)) : h;
  };
  const double x_corner = -floor + 0.02e-3;  // the sample the analysis called deepest
  WoundAnalysis w = Profile(trapezoid, -top, top, x_corner);
  w.deepest.p_L = {x_corner, -D};
  w.depth_m = D;
  const SuturePlan p = PlanSuture(w, g);
  ASSERT_TRUE(p.ok) << p.message;
  constexpr double kSample = 2e-6;  // m: the floor's ends are found to a sample or so
  EXPECT_NEAR(p.deepest_L.x(), 0.0, kSample);
  EXPECT_NEAR(p.points_L[kRightExit].x(), -p.points_L[kLeftBite].x(), 2.0 * kSample);
  EXPECT_NEAR(p.points_L[kRightExit].y(), p.points_L[kLeftBite].y(), kSample);
  EXPECT_NEAR(p.centre_L.x(), 0.0, 2.0 * kSample);
  EXPECT_DOUBLE_EQ(p.depth_fraction, 0.8);
  ExpectOnCircle(p);
  // without the floor's tolerance the corner is P_d, and the chord tilts
  SuturePlanOptions corner;
  corner.floor_tolerance_m = 0.0;
  corner.min_depth_fraction = 0.8;
  const SuturePlan q = PlanSuture(w, g, corner);
  EXPECT_NEAR(q.deepest_L.x(), x_corner, kExact);
  if (q.ok) {
    EXPECT_GT(std::abs(q.points_L[kRightExit].y() - q.points_L[kLeftBite].y()), 0.3e-3);
  }
}

TEST(SuturePlanner, MapsThePlanIntoTheScannerFrame) {
  const NeedleGeometry g;
  WoundAnalysis w = VWound(-1.5e-3, 1.5e-3, 0.0, 1.5e-3);
  w.origin_O = Eigen::Vector3d(1e-3, 0.0, 5e-3);
  w.level_angle_rad = 0.1;
  w.level_origin_m = Eigen::Vector2d(4e-3, 1e-3);
  const SuturePlan p = PlanSuture(w, g);
  ASSERT_TRUE(p.ok) << p.message;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR((w.OtoL(p.points_O[i]) - p.points_L[i]).norm(), 0.0, kExact);
    EXPECT_NEAR((p.points_O[i] - p.centre_O).norm(), p.radius_m, kExact);
    EXPECT_NEAR(p.points_O[i].z(), 5e-3, kExact);  // in the B-scan's plane
  }
  // the arcs: inside and outside faces half the wire's width either side
  for (size_t k = 0; k < p.inside_O.size(); k += 30) {
    EXPECT_NEAR((p.inside_O[k] - p.centre_O).norm(), g.radius_m() - 0.5 * g.width_m, kExact);
    EXPECT_NEAR((p.outside_O[k] - p.centre_O).norm(), g.radius_m() + 0.5 * g.width_m, kExact);
    EXPECT_NEAR((p.tip_O[k] - p.centre_O).norm(), p.radius_m, kExact);
  }
  EXPECT_NEAR(p.radius_m, std::hypot(g.radius_m(), g.tip_length_m), kExact);  // the tip's path
  // turning about axis_O carries the bottom of the circle from right to left (−x_L)
  const Eigen::Vector3d bottom = w.LtoO(p.centre_L + Eigen::Vector2d(0.0, -p.radius_m));
  const Eigen::Vector3d travel = p.axis_O.cross(bottom - p.centre_O);
  const Eigen::Vector3d minus_x = w.LtoO(Eigen::Vector2d(-1.0, 0.0)) - w.LtoO(Eigen::Vector2d::Zero());
  EXPECT_GT(travel.normalized().dot(minus_x.normalized()), 1.0 - 1e-12);
}

TEST(SuturePlanner, RefusesAWoundTooWideForTheNeedle) {
  // a flat-floored wound 9 mm wide at 80 % depth
  const SuturePlan p = PlanSuture(
      Profile([](double x) { return std::abs(x) < 4.6e-3 ? -1.0e-3 : 0.0; }, -4.6e-3, 4.6e-3, 0.0), NeedleGeometry{});
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("too wide"), std::string::npos) << p.message;
}

TEST(SuturePlanner, RefusesAWoundTooDeepForTheNeedle) {
  const SuturePlan p = PlanSuture(VWound(-1.5e-3, 1.5e-3, 0.0, 5.6e-3), NeedleGeometry{});
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("too deep"), std::string::npos) << p.message;
}

TEST(SuturePlanner, GoesShallowerWhenTheArcIsLongerThanTheNeedleCarriesAndRefusesBelowHalfDepth) {
  // at 80 % the arc is too long; at some depth down to 50 % it fits
  const SuturePlan shallower = PlanSuture(VWound(-1.5e-3, 1.5e-3, 0.0, 3.3e-3), NeedleGeometry{});
  ASSERT_TRUE(shallower.ok) << shallower.message;
  EXPECT_LT(shallower.depth_fraction, 0.8 - 1e-9);
  EXPECT_GE(shallower.depth_fraction, 0.5 - 1e-9);
  EXPECT_NEAR(shallower.suture_depth_m, shallower.depth_fraction * 3.3e-3, 1e-12);
  SuturePlanOptions strict;
  strict.min_depth_fraction = 0.8;  // no going shallower: refused
  const SuturePlan refused = PlanSuture(VWound(-1.5e-3, 1.5e-3, 0.0, 3.3e-3), NeedleGeometry{}, strict);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.message.find("too long"), std::string::npos) << refused.message;
  SuturePlanOptions far;
  far.grasp_arc_position_m = 12.5e-3;  // grasped nearer the tail: the same wound fits
  EXPECT_TRUE(PlanSuture(VWound(-1.5e-3, 1.5e-3, 0.0, 3.8e-3), NeedleGeometry{}, far).ok);
}

// The caller's check (the procedure's joint path) in the same loop: refused
// with "shallower may pass", the next depth is tried; refused without, the
// loop ends there.  Every depth tried is recorded.
TEST(SuturePlanner, TakesTheCallersCheckIntoTheOneFallbackLoop) {
  const WoundAnalysis w = VWound(-1.75e-3, 1.75e-3, 0.0, 2.0e-3);
  std::vector<double> asked;
  const PlanCheck deeper_than_70 = [&](const SuturePlan& p, std::string* why, bool* shallower_may) {
    asked.push_back(p.depth_fraction);
    if (p.depth_fraction < 0.7 + 1e-9) return true;
    *why = "check: the driver reaches the tissue";
    *shallower_may = true;
    return false;
  };
  SuturePlanOptions flat_only;  // the depth loop alone (the plane's tilt: the next test)
  flat_only.plane_tilt_rad = 0.0;
  std::vector<std::string> attempts;
  const SuturePlan p = PlanSuture(w, NeedleGeometry{}, flat_only, deeper_than_70, &attempts);
  ASSERT_TRUE(p.ok) << p.message;
  EXPECT_NEAR(p.depth_fraction, 0.7, 1e-9);
  ASSERT_EQ(asked.size(), 3u);
  EXPECT_NEAR(asked[0], 0.8, 1e-9);
  ASSERT_EQ(attempts.size(), 3u);
  EXPECT_EQ(attempts[0], "check: the driver reaches the tissue");
  EXPECT_EQ(attempts[2], "at 70 % depth: planned");
  // a refusal a shallower depth cannot mend ends the loop at once
  const PlanCheck never = [](const SuturePlan&, std::string* why, bool* shallower_may) {
    *why = "check: the arm cannot reach";
    *shallower_may = false;
    return false;
  };
  std::vector<std::string> once;
  const SuturePlan q = PlanSuture(w, NeedleGeometry{}, flat_only, never, &once);
  EXPECT_FALSE(q.ok);
  EXPECT_EQ(q.message, "check: the arm cannot reach");
  EXPECT_EQ(once.size(), 1u);
}

TEST(SuturePlanner, TurnsThePlaneAboutTheOuterHolesWhereTheCheckRefusesItFlat) {
  const WoundAnalysis w = VWound(-1.75e-3, 1.75e-3, 0.0, 2.0e-3);
  const NeedleGeometry g;
  const SuturePlanOptions o;
  const double tilt = o.plane_tilt_rad;
  ASSERT_GT(tilt, 0.0);
  std::vector<double> asked;
  const PlanCheck turned_up = [&](const SuturePlan& p, std::string* why, bool* shallower_may) {
    asked.push_back(p.plane_tilt_rad);
    if (p.plane_tilt_rad > 0.0) return true;
    *why = "check: the driver meets the stage";
    *shallower_may = true;
    return false;
  };
  std::vector<std::string> attempts;
  const SuturePlan p = PlanSuture(w, g, o, turned_up, &attempts);
  ASSERT_TRUE(p.ok) << p.message;
  // the depth is kept: the turned plane is tried before a shallower one
  EXPECT_NEAR(p.depth_fraction, 0.8, 1e-9);
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_EQ(asked[0], 0.0);
  EXPECT_EQ(asked[1], tilt);
  ASSERT_EQ(attempts.size(), 2u);
  EXPECT_EQ(attempts[0], "check: the driver meets the stage");
  EXPECT_EQ(attempts[1], "at 80 % depth: planned (the plane turned +5.0° about the outer holes)");
  // against the plan in the B-scan's plane: the outer holes stay, the wall
  // points move along the wound (z_O) by their depth below the holes' line
  // times the tilt's sine, both the same way, and rise by 1 − cos of it
  const SuturePlan flat = PlanSuture(w, g, o);
  ASSERT_TRUE(flat.ok) << flat.message;
  EXPECT_EQ(flat.plane_tilt_rad, 0.0);
  constexpr double kTol = 1e-12;  // m: one rotation of mm-sized vectors in double precision
  for (int i : {kRightBite, kLeftExit}) EXPECT_LT((p.points_O[i] - flat.points_O[i]).norm(), kTol) << i;
  const double hinge_y = flat.points_O[kRightBite].y();
  ASSERT_NEAR(flat.points_O[kLeftExit].y(), hinge_y, kTol);  // a level surface: the holes' line along x_O
  double dz_sign = 0.0;
  for (int i : {kRightExit, kLeftBite}) {
    const double depth = flat.points_O[i].y() - hinge_y;  // y_O points down
    ASSERT_GT(depth, 1e-3);
    const Eigen::Vector3d d = p.points_O[i] - flat.points_O[i];
    EXPECT_NEAR(d.x(), 0.0, kTol) << i;
    EXPECT_NEAR(std::abs(d.z()), depth * std::sin(tilt), kTol) << i;
    EXPECT_NEAR(-d.y(), depth * (1.0 - std::cos(tilt)), kTol) << i;
    if (dz_sign == 0.0) dz_sign = d.z();
    EXPECT_GT(d.z() * dz_sign, 0.0) << "both wall points move the same way";
  }
  // the circle is moved whole: its axis turned by the tilt, every tip point
  // at the radius from the centre and in the turned plane
  EXPECT_NEAR(std::acos(std::clamp(p.axis_O.dot(flat.axis_O), -1.0, 1.0)), tilt, 1e-9);
  ASSERT_FALSE(p.tip_O.empty());
  for (const auto& q : p.tip_O) {
    EXPECT_NEAR((q - p.centre_O).norm(), p.radius_m, kTol);
    EXPECT_NEAR((q - p.centre_O).dot(p.axis_O), 0.0, kTol);
  }
  // every milestone of the needle's path lies in the turned plane too
  const std::vector<NeedleMilestone> ms = NeedleMilestones(p, w, g, SuturePathOptions{});
  ASSERT_FALSE(ms.empty());
  for (const auto& m : ms) EXPECT_NEAR((m.tip_O - p.centre_O).dot(p.axis_O), 0.0, 1e-9);
  // a check that refuses every tilt tries three planes per depth
  const PlanCheck never = [](const SuturePlan&, std::string* why, bool* shallower_may) {
    *why = "check: the arm cannot reach";
    *shallower_may = false;
    return false;
  };
  std::vector<std::string> three;
  EXPECT_FALSE(PlanSuture(w, g, o, never, &three).ok);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[2], "check: the arm cannot reach (the plane turned -5.0° about the outer holes)");
}

TEST(SuturePlanner, RefusesAFailedWoundAnalysis) {
  WoundAnalysis w;
  w.message = "no wound in the B-scan";
  const SuturePlan p = PlanSuture(w, NeedleGeometry{});
  EXPECT_FALSE(p.ok);
  EXPECT_NE(p.message.find("no wound"), std::string::npos);
}

TEST(SuturePlanner, KeepsTheBiteAndTheExitClearOfTheirRims) {
  // a wide, shallow V (5 x 1.2 mm): with no margin the circle comes out
  // through the surface 0.13 mm outside each rim (at 70 % depth, the
  // deepest whose arc fits the needle), inside the margin
  const NeedleGeometry g;
  const double margin = SuturePlanOptions{}.rim_margin_widths * g.width_m;
  const WoundAnalysis wide = VWound(-2.5e-3, 2.5e-3, 0.0, 1.2e-3);
  SuturePlanOptions none;
  none.rim_margin_widths = 0.0;
  const SuturePlan loose = PlanSuture(wide, g, none);
  ASSERT_TRUE(loose.ok) << loose.message;
  EXPECT_LT(loose.points_L[kRightBite].x() - 2.5e-3, margin);
  EXPECT_LT(-2.5e-3 - loose.points_L[kLeftExit].x(), margin);
  // with the margin every depth down to half is refused, and the reason says which point and by how much
  const SuturePlan p = PlanSuture(wide, g);
  EXPECT_FALSE(p.ok);
  EXPECT_TRUE(p.near_rim);
  EXPECT_NE(p.message.find("outside its rim"), std::string::npos) << p.message;
  EXPECT_NE(p.message.find("50 % depth"), std::string::npos) << p.message;
  // a narrower V of the same depth keeps both points clear at 80 %
  const SuturePlan ok = PlanSuture(VWound(-1.5e-3, 1.5e-3, 0.0, 1.8e-3), g);
  ASSERT_TRUE(ok.ok) << ok.message;
  EXPECT_GE(ok.points_L[kRightBite].x() - 1.5e-3, margin);
  EXPECT_GE(-1.5e-3 - ok.points_L[kLeftExit].x(), margin);
}

}  // namespace
}  // namespace octsuture
