// Wound analysis on one OCT B-scan (docs/design.md §1 step 2).
//
// 1. The top layer: a graph search over the B-scan for the air-to-tissue
//    boundary, from the first A-scan to the last.  Nodes are the pixels of
//    a coarser grid (every graph_step_ascans A-scans, every
//    graph_step_depth depth pixels); each holds g ∈ [0, 1], the block's
//    dark-to-light step |∇| = sqrt(max(Δ_d, 0)² + Δ_a²) of the
//    Gaussian-blurred image, where Δ_d is the mean over 90 µm below the
//    node less the mean over 90 µm above it (a thin bright line, such as the
//    sample's autocorrelation or the reference's residue, answers far less
//    than a boundary with tissue behind it) and Δ_a the same across 75 µm of
//    A-scans either side; g = min(1, |∇| / (0.5 × the image's largest)), so
//    that a steep wall's edge counts as much as the top surface's specular
//    line.  Nodes
//    join their 8 neighbours with Chiu et al.'s weight
//    w(a, b) = 2 − (g_a + g_b) + w_min.  The search is either
//      - the shortest path (Dijkstra; Chiu et al., Opt. Express 18(18), 2010):
//        the path minimising Σ w, or
//      - AMAL (Keller et al., J. Biomed. Opt. 21(7):076015, 2016): the path
//        minimising the adjusted mean arc length Σ w / n^x over its n edges
//        (x = 1.02), searched best-first: each node keeps the first path
//        that reaches it, frontier paths taken in order of Σ w / n^x.
//    A shortest path prefers few edges and cuts across a deep wound's mouth
//    where the boundary is weak; the mean arc length does not.  The path's
//    topmost node in each coarse column, refined at full resolution to the
//    steepest rise of the A-scan nearby and then to the first peak below it
//    (a strong return's log-compressed skirt rises a few pixels above the
//    surface), gives the top layer: one depth per A-scan (the boundary the
//    beam meets first).
// 2. Levelling: a line fitted to the unwounded surface (least squares,
//    repeated without the points more than level_band_m below the line)
//    and the layer rotated about it, in metres, so that the unwounded
//    surface lies at height 0 (up positive), and resampled at the A-scan step.
// 3. The paper's keypoints: the levelled height smoothed with a 1-D Gaussian
//    of smooth_sigma_px samples; its gradient g_i = (h_{i+1} − h_{i−1}) / 2,
//    in µm of height per A-scan step.  The wound is the smoothed layer's
//    deepest valley below −level_band_m that has unwounded surface on both
//    sides (a drop at the B-scan's end, such as the block's edge, is not a
//    wound).  From 3σ outside it, the start point is the first sample from
//    the left with g < start_threshold (−1.5 µm per A-scan, a slope of 0.12
//    at the paper's 12.5 µm A-scan step), the end point the first from the
//    right with g > end_threshold (+1.5).
// 4. Refinement of the rims (ours, not the paper's): a Gaussian's shoulder
//    crosses a fixed gradient threshold before the rim, by up to 2σ (0.2 mm)
//    on a gentle wall.  From 3σ outside the threshold point, the rim is the
//    place where the unsmoothed levelled layer meets the wall: the line
//    fitted to the wall's first rim_fit_depth_m below rim_drop_m, extended up
//    to height 0.  The deepest point is the lowest sample of the layer
//    lightly smoothed (deep_sigma_px) between the rims; the wound's depth is
//    its depth below the level line.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "octsuture/oct/oct.h"
#include "octsuture/perception/wound_analysis_options.h"

namespace octsuture {


// A keypoint in the B-scan: its place in the image (A-scan, depth pixel,
// fractional), in the levelled frame L (x along the B-scan, y the height
// above the unwounded surface, m) and in O.
struct WoundPoint {
  double ascan = 0.0, depth_px = 0.0;
  Eigen::Vector2d p_L = Eigen::Vector2d::Zero();
  Eigen::Vector3d p_O = Eigen::Vector3d::Zero();
};

struct WoundAnalysis {
  bool ok = false;
  std::string message;  // why not, when !ok
  LayerSearch search = LayerSearch::kAmal;
  // the graph search's path (A-scan, depth pixel), from the first A-scan to the last
  std::vector<Eigen::Vector2d> path_px;
  double path_cost = 0.0;  // Σ w (shortest path) or Σ w / n^x (AMAL)
  int path_edges = 0;
  int settled_nodes = 0;
  // the top layer: depth pixel per A-scan (fractional)
  std::vector<double> layer_px;
  // the levelled layer, sampled every A-scan step from x_L = x0_m: raw,
  // smoothed (the paper's), and its gradient (µm per A-scan)
  double x0_m = 0.0, step_m = 0.0;
  std::vector<double> height_m, smooth_m, gradient_um;
  // L in the B-scan plane: p_B = R(level_angle) · p_L + origin, where
  // p_B = (along the B-scan from its first A-scan, depth) in m
  double level_angle_rad = 0.0;
  Eigen::Vector2d level_origin_m = Eigen::Vector2d::Zero();
  // the paper's threshold points before refinement, and the keypoints
  WoundPoint start_threshold, end_threshold;
  WoundPoint start, end, deepest;
  double depth_m = 0.0;   // deepest point below the level
  double width_m = 0.0;   // start to end along the level
  // the B-scan plane's geometry, for mapping L to O
  Eigen::Vector3d origin_O = Eigen::Vector3d::Zero();  // A-scan 0 at zero delay
  Eigen::Vector3d along_O = Eigen::Vector3d::UnitX();  // unit, along the B-scan
  Eigen::Vector3d depth_O = Eigen::Vector3d::UnitY();  // unit, down the beam
  double depth_pixel_m = 0.0;

  Eigen::Vector3d LtoO(const Eigen::Vector2d& p_L) const;
  Eigen::Vector2d OtoL(const Eigen::Vector3d& p_O) const;  // projected onto the plane
  // the levelled height of the layer at x_L (linear interpolation; NaN outside)
  double HeightAt(double x_L) const;
};

// Analyses B-scan `bscan` of v (a B-scan pattern or one B-scan of a volume).
WoundAnalysis AnalyzeWound(const Volume8& v, int bscan, const WoundAnalysisOptions& options = {});

// The graph search alone, on a depth × ascans 8-bit image (depth fastest):
// the top layer, one depth pixel per A-scan.
struct LayerResult {
  std::vector<Eigen::Vector2d> path_px;
  std::vector<double> layer_px;
  double cost = 0.0;
  int edges = 0, settled = 0;
};
// pixel_m: the depth pixel, step_m: the A-scan step
LayerResult FindTopLayer(const std::uint8_t* image, int depth, int ascans, double pixel_m, double step_m,
                         const WoundAnalysisOptions& options);

}  // namespace octsuture
