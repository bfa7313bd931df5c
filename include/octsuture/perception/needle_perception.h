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
#include "octsuture/perception/needle_perception_options.h"

namespace octsuture {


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
