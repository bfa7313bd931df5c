// Grading a stitch from OCT (docs/design.md §1 step 5, paper §V-C): after the
// needle is withdrawn, the suture pulled through and the tissue relaxed, a
// region volume around the plan's plane shows the suture as a bright thread
// with a shadow below it.  From the image alone:
// 1. each B-scan's top layer (the graph search of the wound analysis), and
//    the tissue's surface: per A-scan column a robust line y(z) through the
//    B-scans' layers, which leaves out those the suture pulls up where it lies
//    on or just under the surface (the thread is not looked for under those);
// 2. in each A-scan, the suture: the brightest three-pixel return within
//    search_band_m of the planned circle (its place in the image: the depth
//    below the surface times the group index), below the surface's own
//    return, bright and standing out of the tissue around it; it is put back
//    where it is by refracting the beam at the surface (its normal from the
//    slopes along x and z) and dividing the optical depth below the surface
//    by the tissue's group index;
// 3. per A-scan column, the thread's C-scan place is the mean z of the
//    B-scans that show it, weighted by its brightness;
// 4. on each side of the wound (right: beyond the plan's centre along +x,
//    left: before it), a circle of the plan's radius (the tip's path) fitted
//    to the thread's axis (the centre by geometric least squares, outliers
//    trimmed); the axis lies r / sin θ beyond the upper surface the beam
//    meets, θ the angle between the beam and the thread (the fitted circle's
//    tangent);
// 5. the four crossing points: where each side's circle meets the region's
//    surface (at the thread's z) — right bite (outer) and right exit (wall)
//    on the right, left bite (wall) and left exit (outer) on the left; each
//    refined on the thread within local_fit_m of it where the thread there
//    leaves the circle (median offset above refine_min_offset_m): the
//    circle's bend kept, its offset and turn fitted there by a robust line,
//    continued to the surface; its C-scan place on the side's plane of the
//    thread (z as a plane in x and y by trimmed least squares: the needle's
//    path is planar, and its plane may be tilted against the B-scans), at
//    the crossing.  Each thread point's z is where the beam, entering at the
//    B-scans' brightness-weighted mean z, has carried it after refraction (a
//    surface sloped along z bends the beam along z too).
// Errors against the plan are along X (the B-scan direction), Y (depth) and Z
// (the C-scan direction) of O, and in 3-D.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/oct/oct.h"
#include "octsuture/procedure/suture_planner.h"
#include "octsuture/perception/wound_analysis.h"

namespace octsuture {

struct SutureGradingOptions {
  double suture_radius_m = 75e-6;          // 4-0 suture: 0.15 mm across
  double group_index = 1.41;               // of the tissue (the scenario's material): depth below the surface / n
  double surface_trim_m = 10e-6;           // the surface lines leave out layers farther off than max(this, 3 robust SD)
  double min_depth_below_surface_m = 40e-6;  // the thread is looked for this far below the surface's return
  double search_band_m = 300e-6;           //   and at most this far either side of the planned circle
  double context_m = 60e-6;                // the tissue around a candidate: its median over ± this
  int min_brightness = 120;                // 8-bit: the thread's return (its mean over 3 pixels) at least this
  int min_contrast = 70;                   //   and this much above the tissue around it
  double region_half_width_m = 0.3e-3;     // the region volume: ± this about the plan's plane
  double bscan_step_m = 25e-6;             //   B-scans this far apart
  double min_sin_beam_thread = 0.5;        // points where the beam meets the thread at θ < 30° are left out
  double end_clearance_m = 60e-6;          // thread points this close to the surface are left out of the fits
  double trim_floor_m = 25e-6;             // the thread's fits drop points farther off than max(this, 3 × spread)
  double local_fit_m = 0.75e-3;            // each crossing refined on the thread within this of it,
  double local_reach_m = 0.3e-3;           //   the refined crossing at most this far along the thread from the circle's (0: none)
  int min_local_points = 10;               //   and only with at least this many thread points there
  double refine_min_offset_m = 5e-6;       //   and only where their median offset from the circle exceeds this
  WoundAnalysisOptions layer;              // the top layer's graph search
};

// The region volume to acquire: B-scans along the plan's B-scan direction,
// the plan's whole width plus margin, ± region_half_width_m about its plane.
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
};

// v: the region volume (GradingPattern); plan: the plan it is graded against
// (where to look: the thread is searched for about its circle).
SutureGrade GradeSuture(const Volume8& v, const SuturePlan& plan, const SutureGradingOptions& options = {});

// found − planned errors of given points (the truth's, for grading the grader)
std::array<Eigen::Vector3d, 4> PointErrors(const std::array<Eigen::Vector3d, 4>& found, const SuturePlan& plan);

}  // namespace octsuture
