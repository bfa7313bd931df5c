// Needle perception in an OCT volume (docs/design.md §1 step 1): segmentation of
// the needle's surface voxels and their registration to the needle model.
//
// Segmentation follows the paper's order: the depth projection (MIP), a
// brightness threshold, the driver clipped out, the largest connected
// component, the voxels under it, the saturation artefacts removed, then
// statistical outlier removal.  Registration is ICP of the observed cloud
// (source, in O) to the model cloud (target, in N), then a second pass with
// the points near the tip weighted up.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/kinematics/needle.h"
#include "octsuture/oct/oct.h"
#include "octsuture/kinematics/se3.h"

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

// Keeps the MIP's side of a line: points p (x_O, z_O) with (p − point)·normal ≥ 0.
struct MipHalfPlane {
  Eigen::Vector2d point_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d normal = Eigen::Vector2d::UnitX();
};

struct SegmentationResult {
  bool ok = false;
  std::string message;                  // why not, when !ok
  std::vector<Eigen::Vector3d> cloud_O; // the needle's surface points (m, in O)
  // counts along the way
  int component_pixels = 0;
  int driver_pixels = 0;                // MIP pixels removed as the driver
  int voxels_under_component = 0;
  int removed_line_voxels = 0;          // saturation lines along the B-scans
  int removed_saturated_voxels = 0;     // saturated A-scans
  int removed_outliers = 0;
  // the stages as 8-bit images, bscans rows × ascans columns
  int rows = 0, cols = 0;
  std::vector<std::uint8_t> mip, binary, clipped, component;
};

SegmentationResult SegmentNeedle(const Volume8& v, const SegmentationOptions& options,
                                 const std::optional<MipHalfPlane>& keep = std::nullopt);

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

struct IcpResult {
  bool ok = false;
  std::string message;     // why not, when !ok
  Pose X_ON = Pose::Identity();
  Pose X_ON_plain = Pose::Identity();  // after the first (unweighted) pass
  int iterations_plain = 0, iterations_tip = 0;
  bool converged = false;
  int points = 0, tip_points = 0;
  double inlier_rms_m = 0.0, inlier_fraction = 0.0;
  double tip_residual_m = 0.0;  // rms distance of the tip points to the model
};

// The model cloud and its search tree, built once and reused for every view.
class NeedleRegistration {
 public:
  NeedleRegistration(const NeedleGeometry& g, double spacing_m);
  ~NeedleRegistration();
  NeedleRegistration(const NeedleRegistration&) = delete;
  NeedleRegistration& operator=(const NeedleRegistration&) = delete;
  // X_ON_guess: where the needle is believed to be (from the current calibration)
  IcpResult Register(const std::vector<Eigen::Vector3d>& cloud_O, const Pose& X_ON_guess,
                     const IcpOptions& options) const;
  // The same from several starts: the guess and the guess with the needle
  // slid along its own circle by each of slides_m (the arc's self-similar
  // direction, where a guess millimetres off goes wrong first); the fit
  // with the most points on the model wins (ties: the smaller inlier RMS).
  IcpResult RegisterMultiStart(const std::vector<Eigen::Vector3d>& cloud_O, const Pose& X_ON_guess,
                               const std::vector<double>& slides_m, const IcpOptions& options) const;
  const std::vector<NeedleSurfacePoint>& model() const { return model_; }

 private:
  struct Impl;
  NeedleGeometry g_;
  std::vector<NeedleSurfacePoint> model_;
  std::unique_ptr<Impl> impl_;
};

// ASCII PLY of a cloud (mm).
void WriteCloudPly(const std::vector<Eigen::Vector3d>& cloud, const std::string& path);

}  // namespace octsuture
