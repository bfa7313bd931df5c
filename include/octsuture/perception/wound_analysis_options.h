// The wound analysis's options (what each step does is in wound_analysis.h),
// apart so that the scenario can carry them without the image types.  Each
// default is given here only; the scenario's wound_analysis.* keys start
// from these.
#pragma once

namespace octsuture {

enum class LayerSearch { kAmal, kShortestPath };
const char* LayerSearchName(LayerSearch s);

struct WoundAnalysisOptions {
  LayerSearch search = LayerSearch::kAmal;
  double amal_exponent = 1.02;     // x (paper §V)
  int graph_step_ascans = 2;       // graph node spacing, A-scans
  int graph_step_depth = 4;        //   and depth pixels
  double image_blur_sigma_px = 2.0;  // before the gradient
  double min_edge_weight = 1e-5;   // w_min
  double step_window_depth_m = 90e-6;    // the step-edge windows: depth
  double step_window_lateral_m = 75e-6;  //   and across the A-scans
  int peak_search_px = 6;          // the surface: the first peak this close below the steepest rise
  double gradient_saturation = 0.5;  // g = min(1, |∇| / (this × the largest |∇|))
  double level_band_m = 30e-6;     // levelling: farther below the line is wound
  double smooth_sigma_px = 8.0;    // the paper's 1-D Gaussian, in A-scan samples
  double start_threshold = -1.5;   // µm of height per A-scan step
  double end_threshold = 1.5;
  bool refine_rims = true;         // step 4 (off: the paper's threshold points)
  double rim_drop_m = 20e-6;       // the wall begins where the layer is this far below the level
  double rim_fit_depth_m = 100e-6; // and its line is fitted over this much depth
  double deep_sigma_px = 1.5;      // the layer's smoothing for the deepest point
  double min_wound_depth_m = 0.15e-3;  // shallower: no wound in the B-scan
};

}  // namespace octsuture
