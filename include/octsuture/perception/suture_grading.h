// Grading a stitch from OCT (docs/design.md §1 step 5, paper §V-C): after the
// needle is withdrawn, the suture pulled through and the tissue relaxed, a
// region volume around the plan's plane shows the suture as a bright thread
// with a shadow below it.  From the image alone:
// 1. each B-scan's top layer (the graph search of the wound analysis), and
//    the tissue's surface: per A-scan column a robust line y(z) through the
//    B-scans' layers, which leaves out those the suture pulls up where it lies
//    on or just under the surface (the thread is not looked for under those);
// 2. in each A-scan, the suture: the brightest three-pixel return within
//    search_band_m of where the beam meets the thread's upper side on a guide
//    circle (r / sin θ above its axis; its place in the image: the depth
//    below the surface times the group index), below the surface's own
//    return, bright and standing out of the tissue around it; it is put back
//    where it is by refracting the beam at the surface (its normal from the
//    slopes along x and z) and dividing the optical depth below the surface
//    by the tissue's group index.  Where the thread runs just under the
//    surface its upper side stands out of it (the layer is pulled up): there
//    the first bright return from above is the thread's top, in air, taken
//    where the column's highest top stands less than r / sin θ out (θ against
//    the guide circle's tangent: the thread's axis is then under the surface);
// 3. per A-scan column, the thread's C-scan place is the mean z of the
//    B-scans that show it, weighted by its brightness (by how far it stands
//    out, where it does);
// 4. on each side of the wound (right: beyond the circle's centre along +x,
//    or beyond the middle of the gap between the planned wall points where
//    the centre stands outside that gap; left: before it), a circle of the
//    plan's radius (the tip's path) fitted to the thread's axis (the centre
//    by geometric least squares, outliers trimmed); the axis lies r / sin θ beyond the upper surface the beam
//    meets, θ the angle between the beam and the thread (the fitted circle's
//    tangent).  Steps 2–4 run twice: first with the planned circle as the
//    guide, then with each side's fitted circle (a relaxed track near its
//    ends lies farther from the plan than the search band);
// 5. the four crossing points: where each side's circle meets the region's
//    surface (at the thread's z), nearest the planned ones — right bite
//    (outer) and right exit (wall) on the right, left bite (wall) and left
//    exit (outer) on the left.  Each is then continued from the thread's own
//    end: its last end_window_m nearest the crossing, the axis recomputed
//    there with that stretch's own direction, the circle's bend kept and its
//    offset and turn fitted by a robust line, continued to the surface at
//    most local_reach_m.
//    Where too little of the thread is there, the older refinement stands:
//    on the thread within local_fit_m of the crossing where it leaves the
//    circle (median offset above refine_min_offset_m).  The point's C-scan
//    place is on the side's plane of the thread (z as a plane in x and y by
//    trimmed least squares, starting from the points near the planned
//    plane: the needle's path is planar, and its plane may be tilted
//    against the B-scans), at the crossing.  Each thread point's z
//    is where the beam, entering at the B-scans' brightness-weighted mean z,
//    has carried it after refraction (a surface sloped along z bends the
//    beam along z too).
// 6. the thread across the wound's gap, seen in air: per column between the
//    planned wall points the highest first bright return (air over it, its
//    underside clear of the surface) within search_band_m of the planned
//    segment, the axis r / cos(slope) below, a robust line;
// 7. each wall point (right exit, left bite) is where that line meets the
//    wall, where the sine of its angle with the wall is at least
//    gap_line_min_sin_ratio (0.5) times the side's arc's: the thread in air
//    is seen directly, while the arc, fitted to thread under the surface,
//    meets the wall up from the entry where the relaxed track runs along
//    the wall just inside it.
// Errors against the plan are along X (the B-scan direction), Y (depth) and Z
// (the C-scan direction) of O, and in 3-D.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/oct/oct.h"
#include "octsuture/procedure/suture_planner.h"
#include "octsuture/perception/suture_grading_options.h"
#include "octsuture/perception/wound_analysis.h"

namespace octsuture {


// The region volume to acquire: B-scans along the plan's B-scan direction,
// the plan's whole width plus margin, ± region_half_width_m about its plane
// (about the C-scan places its points and tip arc span, where the plane is
// turned about the outer holes).
ScanPattern GradingPattern(const SuturePlan& plan, const WoundAnalysis& wound, const Scenario::Oct& oct,
                           const SutureGradingOptions& options = {});

struct SutureGrade {
  bool ok = false;
  std::string message;
  std::array<Eigen::Vector3d, 4> points_O{};          // found (right bite, right exit, left bite, left exit)
  std::array<Eigen::Vector3d, 4> error_O{};           // found − planned, per axis of O
  std::array<double, 4> error_3d_m{};
  // diagnostics
  std::vector<Eigen::Vector3d> thread_O;              // the thread's centreline points found
  std::array<Eigen::Vector3d, 2> circle{};            // per side (right, left): centre x, y (O) and radius
  // thread_points: the points each side's fit kept
  std::array<int, 2> thread_points{};
  std::array<double, 2> fit_rms_m{};
  int surface_bscan = 0;                               // the B-scan nearest the thread's mean z (for pictures)
  std::vector<Eigen::Vector2d> surface_O;              // the surface the crossings were taken on: (x, y) of O
  bool gap_line_ok = false;                           // the thread across the gap found (step 6)
  Eigen::Vector2d gap_line{0.0, 0.0};                 //   its axis y = c0 + c1 x (O)
  std::array<bool, 2> from_gap_line{};                // the wall point (right exit, left bite) taken from it
};

// v: the region volume (GradingPattern); plan: the plan it is graded against
// (where to look: the thread is searched for about its circle).
SutureGrade GradeSuture(const Volume8& v, const SuturePlan& plan, const SutureGradingOptions& options = {});

// found − planned errors of given points (the truth's, for grading the grader)
std::array<Eigen::Vector3d, 4> PointErrors(const std::array<Eigen::Vector3d, 4>& found, const SuturePlan& plan);

}  // namespace octsuture
