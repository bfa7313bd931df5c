// The suture planner's and the stitch path's thresholds: scenario keys
// planning.plan.<field> and planning.path.<field> (common/scenario.cc), each
// default here and nowhere else (grasp_arc_position_m is the scenario's
// grasp.arc_position_m and regrasp_arc_m the path's regrasp reach, not keys
// of their own).
#pragma once

#include <cmath>

namespace octsuture {

struct SuturePlanOptions {
  double depth_fraction = 0.8;      // of the wound's depth (paper §IV-C)
  // when that path is too long for the needle, shallower in these steps,
  // down to this (standard practice: more than half the wound's depth)
  double depth_step = 0.05;
  double min_depth_fraction = 0.5;
  // the arc from the right bite to the left exit, plus this margin, must fit
  // the needle's arc in front of the grasp (the tip out of the tissue while the
  // jaws stay clear of it)
  double grasp_arc_position_m = 10.0e-3;  // the grasped point, arc distance behind N's origin
  double exit_margin_m = 1.0e-3;          // needle beyond the left exit before the jaws reach the right bite
  // how far a regrasp may move the grasp back along the needle (the path's
  // regrasp_max_m within the needle's tail margin; 0: no regrasp): the arc
  // in front of the grasp may be this much longer
  double regrasp_arc_m = 0.0;
  // across the wound the tip's circle passes at least this above the
  // wound's floor (else the needle cuts it again)
  double cavity_clearance_m = 0.1e-3;
  // the right bite and the left exit at least this many needle widths
  // outside their rims: nearer, the thin rim the needle would pass under is
  // dragged along (its dimple carried across the wall before puncture, the
  // tissue carried out with the tip) rather than cut. Scripted stitches
  // dragged the rim at up to 0.21 mm (porcine skin, a U 1.9 mm deep at 50 %
  // depth) and cut every rim from 0.26 mm on; 0.6 widths is 0.27 mm
  double rim_margin_widths = 0.6;
  // the wall points are taken at equal distance from the middle of the
  // wound's floor: the layer's samples, next to its deepest, within this of
  // its depth (a flat floor's deepest sample lies anywhere on it, by noise)
  double floor_tolerance_m = 25e-6;
  // where the caller's check (the joint path) refuses a plan in the B-scan's
  // plane, the plane turned this far about the line through the outer holes,
  // each way, before a shallower depth (0: never). 5° keeps the wall points
  // within 0.2 % of their depth and lifts the driver's far end by 9 % of its
  // length from the grasp (wide, deep wounds on tilted tissue otherwise meet
  // the stage with the driver's shank before the tip is out)
  double plane_tilt_rad = 5.0 * M_PI / 180.0;
  int arc_samples = 181;                  // points per planned arc
};

struct SuturePathOptions {
  double step_rad = 0.5 * M_PI / 180.0;  // between milestones
  double lead_in_rad = 0.2;              // the first milestone: the tip this far before the right bite
  double overturn_rad = 0.2;             // the last: the tip this far past the left exit,
  double min_past_exit_rad = 0.15;       //   cut short where the driver would touch the tissue, but not before this
                                         //   (the tissue the needle drags delays the exit: 0.05 rad left the tip in it),
  double past_exit_backoff_rad = 0.05;   //   and this much before the touch;
  // and where its last pose would leave anything but the needle nearer an
  // obstacle than this, cut short (not before min_past_exit_rad) to where it
  // does not: the arm leaves from there, and the calibration's error and the
  // arm's repeatability put it tens of µm off the plan (otherwise refused,
  // as a stitch that collides before the tip is out)
  double end_clearance_m = 0.3e-3;
  // where the driver would reach the tissue before the tip is out (however
  // cut short), a regrasp: at the last clear milestone less the backoff, with
  // the tip through the left bite (the needle held by both walls), the jaws
  // open, slide back along the needle by the arc the rest of the turn needs
  // (at most this), close, and the turn goes on (0: never).  The hooks that
  // open and close the jaws are the caller's (the bench's operator, the
  // simulated world)
  double regrasp_max_m = 1.5e-3;
  // the grasp after a regrasp at least this far from the needle's tail end
  // (the jaws' half width, 0.3 mm, and a margin)
  double regrasp_tail_margin_m = 0.8e-3;
  double angular_speed_rad_s = 0.35;     // about the centre (about 20°/s)
};

}  // namespace octsuture
