// The suture grader's options (what each step does is in suture_grading.h),
// apart so that the scenario can carry them without the image types.  Each
// default is given here only; the scenario's grading.* keys start from these.
#pragma once

#include "octsuture/perception/wound_analysis_options.h"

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
  double exposed_above_guide_m = 100e-6;   // a thread top standing out of the surface is read only where the guide circle is at most this far out of it
  double min_sin_beam_thread = 0.3;        // points where the beam meets the thread at θ < 17.5° are left out
  double end_clearance_m = 60e-6;          // thread points this close to the surface are left out of the fits
  double trim_floor_m = 25e-6;             // the thread's fits drop points farther off than max(this, 3 × spread)
  double local_fit_m = 0.75e-3;            // each crossing refined on the thread within this of it,
  double end_window_m = 0.25e-3;           //   first from the thread's last stretch this long (nearest the crossing),
  double local_reach_m = 0.3e-3;           //   continued at most this far along the thread (0: no refinement)
  int min_local_points = 10;               //   and only with at least this many thread points there
  double refine_min_offset_m = 15e-6;      //   and only where their median offset from the circle exceeds this
  double own_wall_slack_rad = 0.3;         // a wall point may lie where the surface falls back against its wall by up to this
  bool gap_line = true;                    // the wall points from the thread across the gap where it meets the wall steeply enough:
  // at least this fraction of the sine of the side's arc's angle with the
  // wall.  The thread in air is seen directly, the arc is fitted to thread
  // seen under the surface: where the relaxed track runs along the wall
  // just inside it, the arc's crossing lies up the wall from the entry,
  // while the gap's line still meets the wall where the thread goes in
  double gap_line_min_sin_ratio = 0.5;
  WoundAnalysisOptions layer;              // the top layer's graph search
};

}  // namespace octsuture
