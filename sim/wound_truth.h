// Ground truth of a wound along one B-scan, from the tissue's rest shape
// (evaluation only; the pipeline under test never reads it): where each
// beam of the B-scan meets the top surface, the rims (where the wound's
// depth becomes zero) and the deepest points.  Also an undercut of the
// wound's walls, made by displacing the tissue's surface nodes.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/oct/oct.h"
#include "octsuture/kinematics/se3.h"
#include "sim/oct_sim.h"
#include "sim/tissue.h"

namespace octsuture::sim {

struct TrueWoundProfile {
  bool ok = false;
  std::string message;
  // the top surface along the B-scan: one point per sample (in O) and the
  // wound's depth below the unwounded surface there (m, along y_T)
  std::vector<Eigen::Vector3d> surface_O;
  std::vector<double> wound_depth_m;
  Eigen::Vector3d start_O = Eigen::Vector3d::Zero(), end_O = Eigen::Vector3d::Zero();  // the rims
  Eigen::Vector3d deepest_O = Eigen::Vector3d::Zero();
  double depth_m = 0.0;  // the largest wound depth along the B-scan
  // distance from p_O to the nearest surface sample at most tol_m shallower
  // than the deepest (a flat floor has many deepest points)
  double DeepestDistance(const Eigen::Vector3d& p_O, double tol_m) const;
};

// The surface where the beams of `bscan` (a B-scan pattern in O) meet it, the
// scanner standing at X_WO; undercut_m: the rims stand this far in from the
// rest shape's (as ApplyUndercut makes them).
TrueWoundProfile TrueWoundAlongBscan(const Tissue& tissue, const Pose& X_WO, const ScanPattern& bscan,
                                     double undercut_m = 0.0, double sample_m = 2e-6);

// Replaces the rims by where the scanner's beams, traced through the
// simulated world's meshed surface, stop meeting the unwounded level: the
// last beam (stepping inward every step_m) whose first surface lies within
// drop_m of the level found 0.3 mm outside, and the first that meets the
// surface deeper, averaged.  For an undercut, whose mesh only approximates
// ApplyUndercut's lip, this is the truth.
void TraceRims(TrueWoundProfile& truth, SimOctScanner& scanner, const ScanPattern& bscan, double step_m = 2e-6,
               double drop_m = 30e-6);

// Undercuts the walls: every node column moves across the wound toward its
// centre line by lip_m · max(0, 1 − d / depth_m), d the column's wound depth
// at rest, fading out over the first millimetre outside the rims.  The lip
// hangs over the wall below it (lip_m / depth_m must exceed the wall's
// run per depth for an overhang).
void ApplyUndercut(Tissue& tissue, double lip_m, double depth_m);

}  // namespace octsuture::sim
