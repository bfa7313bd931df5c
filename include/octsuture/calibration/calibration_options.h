// The calibration procedure's and solver's options, apart so that the
// scenario can carry them (calibration.* keys).  Each default is given here
// only.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "octsuture/perception/needle_perception_options.h"

namespace octsuture {

struct CalibrationOptions {
  int max_iterations = 200;
  // a rotation error of 1 rad weighs as much as this translation error: the
  // needle's radius (a turn of θ moves its points by about r·θ)
  double rotation_length_m = 4.14e-3;
  // Huber loss on each view's residual beyond this size (m); 0: least squares
  double robust_scale_m = 0.0;
};

struct CalibrationSettings {
  // off: no calibration at all; the procedure goes on with the nominal grasp
  // and the scanner's nominal place, as an uncalibrated robot would
  bool enabled = true;
  int views = 9;                     // m, the desired poses after the rough calibration
  double rough_turn_rad = 0.15;      // the two small moves: turns about x_O and y_O through the tip
  double rough_shift_m = 0.5e-3;     //   and shifts along x_O and z_O
  // every view's orientation: the nominal one turned by this roll, pitch,
  // yaw in O (the default turns the tip about 45° from the beam, so that its
  // taper returns light, and tilts the needle's plane so that the whole arc
  // fits the volume's depth), then by up to view_spread_rad about a random axis
  Eigen::Vector3d view_rpy_rad{-0.5, 0.0, -0.6};
  double view_spread_rad = 0.3;
  // orientations drawn for each desired pose's tip place: the one that
  // spreads the views' turns most (the grasp's translation told best from
  // the scanner's: TranslationInformation) is tried first; 1: the first drawn
  int view_candidates = 16;
  double min_tip_angle_rad = 0.55;   // the tip's axis at least this far from the beam
  double fov_margin_m = 1.5e-3;      // the tip this far inside the volume's lateral edges
  double top_margin_m = 0.5e-3;      // the needle's highest point this far below zero delay
  double bottom_margin_m = 0.5e-3;   // its lowest this far above the volume's bottom
  int max_attempts = 1000;           // desired poses drawn before giving up (a refused draw: IK and a collision check, a few ms)
  double speed_fraction = 0.5;       // moves at this fraction of the joint speed limits
  // clearance between the needle and the obstacles demanded of every
  // planned pose and move
  double needle_clearance_m = 0.2e-3;
  // and more between the arm and the scanner's head, for the desired views'
  // poses and moves: the head stands where the rough calibration puts the
  // scanner, whose turn's error of some mrad moves the head's edges, tens
  // of mm from the volume, by tenths of a mm beside the arm's own accuracy
  double head_clearance_m = 1.0e-3;
  // the grasp's uncertainty before the first rough view has been registered
  // (half-widths about the nominal grasp): every pose and move is checked
  // with the needle at each extreme of it; the defaults are the ±10° and
  // ±1 mm that a hand-placed grasp in a Castroviejo driver allows
  double grasp_tilt_uncertainty_rad = 0.17453292519943295;
  double grasp_arc_uncertainty_m = 1.0e-3;
  // a centre view at the view orientation (or one near it) is taken where
  // it clears everything by this, else the one with the tip turned nearer
  // the beam, if it clears more; a rough view is raised only until it does
  double centre_clearance_m = 1.5e-3;
  // the centre view's needle is cut off where its highest segmented point
  // lies within this of the segmentation's minimum depth; the next one is
  // then lowered by lower_step_m
  double cut_off_depth_m = 20e-6;
  double lower_step_m = 0.4e-3;
  // once a registered view has shown the grasp, each view scans only the
  // raster's part that holds the needle where the estimates so far predict
  // it, grown by this on every side (the rough calibration's prediction is
  // off by up to about 0.7 mm: 0.4 mm of grasp and 1° of turn over the
  // needle's 8 mm span; the second and third rough views are small moves
  // from the first, predicted to a few tenths of a millimetre);
  // where the needle reaches that region's edge the view is scanned again
  // over the whole volume; 0: every view scans the whole volume
  double region_margin_m = 1.0e-3;
  // Once a desired view has been registered, the region's prediction is the
  // calibration refined by every registered view so far, and the margin
  // follows how far off the prediction has been: region_error_factor times
  // the larger of the last two desired views' errors (the farthest a point
  // of the needle was from where ICP found it), no less than
  // region_margin_min_m, no more than region_margin_m
  double region_margin_min_m = 0.3e-3;
  double region_error_factor = 2.0;
  // A saturation line (the B-scan mean's imprint of a clipped return) runs
  // through every A-scan of the B-scan it was acquired in, so a region's
  // B-scans show it from their first A-scan to their last: in a region the
  // segmentation takes a bright run for a line only where it reaches within
  // this fraction of the region's margin of the region's ends (the needle,
  // predicted the margin inside, does not), and the region is not grown by
  // the segmentation's line_edge_margin_m.  0 (the default): regions grown
  // by line_edge_margin_m and a beam along the B-scans, lines as in a
  // volume.  (At 0.25 the 25-trial study kept its accuracy and the views
  // scanned 15 % fewer A-scans, but at the test resolution one random
  // wound's calibration was 84 µm off in X_EN against the 60 µm allowed:
  // Trial.*OverFiveRandomWounds.)
  double region_line_edge_fraction = 0.0;
  // the first jog, where the needle can be anywhere in the volume, scans
  // the whole raster with A-scans and B-scans this far apart (no closer
  // than the volume's own): it only has to find the needle to within a
  // fraction of a millimetre, for the next jog's region; every later scan
  // keeps the volume's sampling.  Where it finds no needle the volume is
  // scanned again at full sampling.  0: the volume's sampling
  double first_jog_step_m = 25e-6;
  // the rough views' registration starts also slid along the arc by these
  std::vector<double> rough_slides_m = {-3e-3, -2e-3, -1e-3, 1e-3, 2e-3, 3e-3};
  SegmentationOptions segmentation;
  IcpOptions icp;
  CalibrationOptions solver;
};

}  // namespace octsuture
