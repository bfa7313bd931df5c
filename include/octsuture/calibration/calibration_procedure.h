// The calibration procedure (docs/design.md §1 step 1) over the core's two
// interfaces, so that it runs the same on the simulated world and on the
// bench: a rough calibration from three views near the volume's centre,
// then m desired needle poses that cover the field of view, each moved to,
// scanned, segmented and registered, and the final solve.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "octsuture/kinematics/arm.h"
#include "octsuture/calibration/calibration.h"
#include "octsuture/perception/needle_perception.h"
#include "octsuture/oct/oct.h"
#include "octsuture/scenario.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {

struct CalibrationProcedureOptions {
  int views = 9;                     // m, the desired poses after the rough calibration
  double rough_turn_rad = 0.15;      // the two small moves: turns about x_O and y_O through the tip
  double rough_shift_m = 0.5e-3;     //   and shifts along x_O and z_O
  // every view's orientation: the nominal one turned by this roll, pitch,
  // yaw in O (the default turns the tip about 45° from the beam, so that its
  // taper returns light, and tilts the needle's plane so that the whole arc
  // fits the volume's depth), then by up to view_spread_rad about a random axis
  Eigen::Vector3d view_rpy_rad{-0.5, 0.0, -0.6};
  double view_spread_rad = 0.3;
  double min_tip_angle_rad = 0.55;   // the tip's axis at least this far from the beam
  double fov_margin_m = 1.5e-3;      // the tip this far inside the volume's lateral edges
  double top_margin_m = 0.5e-3;      // the needle's highest point this far below zero delay
  double bottom_margin_m = 0.5e-3;   // its lowest this far above the volume's bottom
  int max_attempts = 400;            // desired poses drawn before giving up
  double speed_fraction = 0.5;       // moves at this fraction of the joint speed limits
  // clearance between the needle and the stage demanded of every planned
  // pose and move: before the first rough view has been registered (the
  // grasp still uncertain: a 3.5° tilt in the jaws moves the needle's far
  // end about 0.5 mm), after it (the grasp estimated from that view)
  double grasp_needle_clearance_m = 0.5e-3;
  double needle_clearance_m = 0.2e-3;
  // a centre view at the view orientation (or one near it) is taken where
  // it clears everything by this, else the one with the tip turned nearer
  // the beam, if it clears more; a rough view is raised only until it does
  double centre_clearance_m = 1.5e-3;
  // the centre view's needle is cut off where its highest segmented point
  // lies within this of the segmentation's minimum depth; the next one is
  // then lowered by lower_step_m
  double cut_off_depth_m = 20e-6;
  double lower_step_m = 0.4e-3;
  std::uint64_t seed = 1;
  // the rough views' registration starts also slid along the arc by these
  std::vector<double> rough_slides_m = {-3e-3, -2e-3, -1e-3, 1e-3, 2e-3, 3e-3};
  SegmentationOptions segmentation;
  IcpOptions icp;
  CalibrationOptions solver;
  static CalibrationProcedureOptions FromScenario(const Scenario& s);
};

struct CalibrationViewRecord {
  std::string stage;           // rough | view
  int index = 0;
  Pose X_ON_desired = Pose::Identity();
  JointVector q_commanded = JointVector::Zero(), q_measured = JointVector::Zero();
  Pose X_WE = Pose::Identity();  // forward kinematics of the measured joints
  SegmentationResult segmentation;
  IcpResult icp;
  bool used = false;            // the view went into the solve
  std::string message;          // why not
  double scan_s = 0.0, segment_s = 0.0, icp_s = 0.0;
};

struct CalibrationRun {
  bool ok = false;
  std::string message;
  CalibrationResult rough;        // from the three rough views
  CalibrationResult final_result; // from the m views (closed form, then LM)
  CalibrationResult closed_form;  // the closed form alone on the m views
  std::vector<CalibrationViewRecord> views;  // rough ones first
  int poses_replaced = 0;         // desired poses drawn again (unreachable, colliding, outside the volume)
  int jogs = 0;                   // scans taken to bring the tip to the volume's centre first
  int rough_restarts = 0;         // rough views started again from another centre view (0 or 1)
  double wall_s = 0.0;
};

// Desired needle poses in O for the calibration: tip positions from a
// shifted Halton sequence over the volume's lateral area (any prefix covers
// it evenly), orientations drawn around R_centre (default: the view
// orientation), depth chosen
// so the whole needle lies between zero delay and the volume's bottom.
// Candidates that break a constraint are drawn again; accept(X_ON) lets the
// caller refuse more (reachability, collisions).  Throws when max_attempts
// draws do not give `count` poses.
std::vector<Pose> SampleCalibrationPoses(const Scenario& s, const CalibrationProcedureOptions& o, int count,
                                         const std::function<bool(const Pose&)>& accept, int* rejected = nullptr,
                                         const Eigen::Matrix3d* R_centre = nullptr);

// The views' pairs (X_WE, X_ON) from the chosen ICP pass.
std::vector<CalibrationView> UsedViews(const CalibrationRun& run, bool tip_pass = true, int max_views = -1);

// Runs the procedure.  The needle must start clear of the volume (home);
// `on_view` sees every view after its registration, with its volume.
// The workcell's tissue block is left out of the collision model: the
// calibration images the bare stage.
CalibrationRun RunCalibration(Arm& arm, OctScanner& scanner, const Workcell& w, const Scenario& s,
                              const CalibrationProcedureOptions& options,
                              const std::function<void(const CalibrationViewRecord&, const Volume8&)>& on_view = {});

}  // namespace octsuture
