// The suture path planner (docs/design.md §1 step 3, paper §IV-C), in the
// B-scan's levelled frame L of a wound analysis (x along the B-scan, y the
// height above the unwounded surface; the needle passes from right, +x, to
// left).
//
// 1. The suturing depth is depth_fraction (80 %) of the wound's depth D.
// 2. The right exit E_r on the right wall and the left bite B_l on the left
//    wall lie at the same distance ρ from the deepest point P_d, so that the
//    two sides meet without dead space when the suture is tied; ρ is chosen
//    so that their mean depth below the level is the suturing depth (for a
//    symmetric wound both lie exactly at it).  P_d is the middle of the
//    wound's floor, the layer next to the deepest sample within
//    floor_tolerance_m of its depth: on a flat floor the deepest sample lies
//    anywhere on it by the layer's noise, and ρ measured from one end of the
//    floor would tilt the chord and put one outer hole at its rim.
// 3. The tip's circle through E_r and B_l (radius r = sqrt(R² + t²) for the
//    body's radius R and the straight taper point's length t: the apex turns
//    a little outside the body, and the track it cuts is what the suture
//    follows) has two
//    centres, either side of the chord; the one below it lies in the tissue
//    (its path would not come out through the surface to give a right bite
//    and a left exit) and is rejected.
// 4. The right bite R_b and the left exit L_e are where that circle meets
//    the top layer outside the wound (beyond the B-scan's ends the unwounded
//    surface is taken to continue level; the plan says when it did).
// 5. One track: the circle is in the tissue from the right bite to the right
//    exit, in the wound's air (cavity_clearance_m above its floor, over the
//    middle three fifths of the way across) to the
//    left bite, in the tissue to the left exit: four crossings, no more.
// When the arc is too long for the needle at 80 %, or would cut the wound
// again, the plan is made shallower in steps of 5 % down to 50 % (more than
// half the wound's depth, the standard the paper cites), and says so.
// Where the caller's check (the joint path) refuses a plan in the B-scan's
// plane, the same plan is tried with the stitch plane turned by
// plane_tilt_rad either way about the line through the right bite and the
// left exit (the outer holes stay where they are; the wall points move along
// the wound by their depth times the tilt's sine, both the same way, and
// stand a fraction 1 − cos of their depth higher), before going shallower:
// the driver, which lies along the circle's axis, then slopes up or down by
// the tilt along its length.
// The planner refuses, with the reason, when the chord is longer than the
// needle's diameter (the wound is too wide for the needle), when the circle's
// centre lies below the surface so that the path never leaves the tissue (too
// deep), when the arc from bite to exit is longer than the needle can carry
// past its grasp, or when the wound's walls do not reach the suturing depth.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "octsuture/kinematics/needle.h"
#include "octsuture/perception/wound_analysis.h"
#include "octsuture/procedure/suture_options.h"

namespace octsuture {

enum SuturePoint { kRightBite = 0, kRightExit = 1, kLeftBite = 2, kLeftExit = 3 };
const char* SuturePointName(int i);  // "right_bite", ...

struct SuturePlan {
  bool ok = false;
  std::string message;  // why not, when !ok
  double radius_m = 0.0;  // of the tip's path
  double wound_depth_m = 0.0, suture_depth_m = 0.0;
  double depth_fraction = 0.0;            // of the wound's depth, as planned
  bool too_long = false;                  // refused: the arc is longer than the needle carries
  bool arc_meets_tissue = false;          // refused: more than four crossings (the arc cuts the wound again)
  bool near_rim = false;                  // refused: the right bite or the left exit within rim_margin_widths of its rim
  // refused for a reason a shallower depth may not have
  bool ShallowerMayPlan() const { return too_long || arc_meets_tissue || near_rim; }
  double rho_m = 0.0;                     // |E_r − P_d| = |B_l − P_d|
  bool extrapolated = false;              // a bite or exit lies beyond the B-scan, on the level's extension
  Eigen::Vector2d deepest_L = Eigen::Vector2d::Zero();  // P_d: the middle of the wound's floor
  Eigen::Vector2d centre_L = Eigen::Vector2d::Zero();
  Eigen::Vector2d rejected_centre_L = Eigen::Vector2d::Zero();  // the in-tissue solution
  std::array<Eigen::Vector2d, 4> points_L{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};  // right bite, right exit, left bite, left exit
  // the stitch plane turned by plane_tilt_rad about the line from the right
  // bite to the left exit (tilt_O: that rotation in O; identity in the
  // B-scan's plane); every *_O here is after it
  double plane_tilt_rad = 0.0;
  Eigen::Isometry3d tilt_O = Eigen::Isometry3d::Identity();
  // a point of the plan's plane given in L, in O (after the tilt)
  Eigen::Vector3d LtoO(const WoundAnalysis& wound, const Eigen::Vector2d& p_L) const { return tilt_O * wound.LtoO(p_L); }
  std::array<Eigen::Vector3d, 4> points_O{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d centre_O = Eigen::Vector3d::Zero();
  // the needle's rotation about the centre, in O: the plane's normal, the
  // direction of travel at the bottom of the circle being +axis × (p − c)
  Eigen::Vector3d axis_O = Eigen::Vector3d::UnitZ();
  // angles about the centre in L (from +x, counter-clockwise) of the right
  // bite and the left exit; the needle turns clockwise in L (right to left
  // through the bottom), through bite_angle − exit_angle
  double bite_angle_rad = 0.0, exit_angle_rad = 0.0;
  // the arcs, from above the right bite to beyond the left exit, in O: the
  // needle's inside face (R − w/2), outside face (R + w/2), and the tip (r)
  std::vector<Eigen::Vector3d> inside_O, outside_O, tip_O;
};

// What the caller checks of a plan the geometry accepts (the procedure: its
// joint path): true to take it; false with the reason in *why and
// *shallower_may set where a shallower plan may pass.
using PlanCheck = std::function<bool(const SuturePlan& plan, std::string* why, bool* shallower_may)>;

// The plan at depth_fraction, and shallower in depth_step down to
// min_depth_fraction while the geometry refuses it for a reason a shallower
// depth may not have (ShallowerMayPlan) or `check` refuses it saying so: the
// one fallback loop; at each depth where `check` refuses the plan in the
// B-scan's plane, the plane turned by ±plane_tilt_rad (in that order) before
// the next depth.  Each depth and tilt tried is recorded in *attempts ("plan at
// 80 % depth: …", "check at 75 % depth: …" as `check` words it, "at 70 %
// depth: planned").  A plan `check` refused is returned with ok false and
// its reason as the message.
SuturePlan PlanSuture(const WoundAnalysis& wound, const NeedleGeometry& needle, const SuturePlanOptions& options = {},
                      const PlanCheck& check = {}, std::vector<std::string>* attempts = nullptr);

}  // namespace octsuture
