// The needle perception's options (what each step does is in
// needle_perception.h), apart so that the scenario can carry them without
// the image types.  Each default is given here only; the scenario's
// calibration.segmentation.* and calibration.icp.* keys start from these.
#pragma once

namespace octsuture {

struct SegmentationOptions {
  int mip_threshold = 160;      // 8-bit MIP level of needle metal
  int voxel_threshold = 140;    // 8-bit level of a surface voxel under the component
  // the driver: MIP regions wider than this are its shank or jaws (the
  // needle's wire is 0.448 mm), removed with a margin around them
  double driver_min_width_m = 0.8e-3;
  double driver_margin_m = 0.3e-3;
  double min_component_area_m2 = 0.25e-6;  // smaller: no needle in the volume
  // saturation lines: rows of bright voxels along a B-scan at least this
  // long and ending within edge_margin of the B-scan's first or last A-scan
  double line_min_length_m = 1.5e-3;
  double line_edge_margin_m = 1.0e-3;
  // A-scans with more bright voxels than this depth are clipped (saturated)
  double saturated_ascan_depth_m = 0.15e-3;
  // voxels this close to zero delay are dropped: the reference's DC residue,
  // the sample's autocorrelation and mirror images of anything just above
  // zero delay overlap there
  double min_depth_m = 0.3e-3;
  double leaf_m = 20e-6;        // voxel-grid downsampling of the cloud (0: none)
  int outlier_neighbours = 16;  // statistical outlier removal: k
  double outlier_stddev = 2.0;  //   and the multiple of σ beyond which a point goes
  double isolated_radius_m = 80e-6;  // then points with fewer neighbours than
  int isolated_min_neighbours = 8;   //   this within that radius
};

struct IcpOptions {
  double coarse_correspondence_m = 0.5e-3;  // first ICP pass (1.5 mm from a guess millimetres off), shrinking to
  double fine_correspondence_m = 0.08e-3;   // this
  int max_iterations = 30;                  // per stage
  double tip_region_m = 1.5e-3;             // observed points this close to the fitted tip apex
  double tip_weight = 8.0;                  // count this many times in the second pass (0: no second pass)
  int max_points = 1000;                    // larger clouds are thinned evenly to this
  int min_points = 150;
  int min_tip_points = 10;
  double tip_settle_m = 5e-6;               // converged: ten more iterations move the fitted tip less than this
  double inlier_distance_m = 50e-6;         // for the inlier RMS and fraction
  double max_inlier_rms_m = 35e-6;          // a fit worse than this is refused
  double min_inlier_fraction = 0.8;
};

}  // namespace octsuture
