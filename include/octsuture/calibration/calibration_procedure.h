// The calibration procedure (docs/design.md §1 step 1) over the core's two
// interfaces, so that it runs the same on the simulated world and on the
// bench: a rough calibration from three views near the volume's centre,
// then m desired needle poses that cover the field of view, each moved to,
// scanned, segmented and registered, and the final solve.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "octsuture/kinematics/arm.h"
#include "octsuture/calibration/calibration.h"
#include "octsuture/perception/needle_perception.h"
#include "octsuture/oct/oct.h"
#include "octsuture/scenario.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {

// the procedure's settings (calibration_options.h) and the seed of its
// desired poses, drawn from the scenario's
struct CalibrationProcedureOptions : CalibrationSettings {
  std::uint64_t seed = 1;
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
  ScanPattern pattern;          // what was scanned last (a region, or the volume)
  bool region_widened = false;  // the needle reached the region's edge: scanned again over the volume
  bool scan_reused = false;     // not scanned: the jog's last scan, the arm not moved since (scan_s 0)
  // the region's prediction of the needle's pose and the margin it was grown
  // by; once registered, the farthest the prediction put a point of the
  // needle from where ICP found it (NaN: not predicted, or not registered)
  Pose X_ON_predicted = Pose::Identity();
  double region_margin_m = 0.0;
  double prediction_error_m = std::numeric_limits<double>::quiet_NaN();
};

struct CalibrationRun {
  bool ok = false;
  std::string message;
  CalibrationResult rough;        // from the three rough views
  CalibrationResult final_result; // from the m views (closed form, then LM)
  CalibrationResult closed_form;  // the closed form alone on the m views
  std::vector<CalibrationViewRecord> views;  // rough ones first
  int poses_replaced = 0;         // desired poses drawn again (unreachable, colliding, outside the volume)
  double translation_magnification = 0.0;  // the final views' (TranslationMagnification)
  int jogs = 0;                   // scans taken to bring the tip to the volume's centre first
  long long jog_ascans = 0;       // their A-scans (after the first, regions; a widened one's region and volume)
  int jog_regions_widened = 0;    // jogs whose region was scanned again over the volume
  bool jog_scout_rescanned = false;  // the first jog's coarse volume found no needle and was scanned again at full sampling
  int rough_restarts = 0;         // rough views started again from another centre view (0 or 1)
  // the desired poses turned about the needle's orientation as the first
  // rough view saw it, the centre view's pose not planning with the rough
  // calibration (why: centre_refused); else about the centre view's
  bool views_about_seen = false;
  std::string centre_refused;
  double wall_s = 0.0;
  // of wall_s: the jog's scans and segmentation, the planning of poses and
  // moves (IK, collision checks), the arm's moves (the views' scans,
  // segmentation and registration are in their records)
  double jog_s = 0.0, plan_s = 0.0, move_s = 0.0;
};

// Desired needle poses in O for the calibration: tip positions from a
// shifted Halton sequence over the volume's lateral area (any prefix covers
// it evenly), orientations drawn around R_centre (default: the view
// orientation), view_candidates of them per tip place, tried in order of how
// well they spread the turns of the poses so far (TranslationInformation:
// a greedy A-optimal design, so any prefix is as good as greedy makes it),
// depth chosen so the whole needle lies between zero delay and the volume's
// bottom.  Candidates that break a constraint are passed over; accept(X_ON)
// lets the caller refuse more (reachability, collisions), and sees the
// poses in the order they are returned, each accepted one after the last
// (a caller may plan each move from the pose it accepted before).  Throws
// when max_attempts tries do not give `count` poses.
std::vector<Pose> SampleCalibrationPoses(const Scenario& s, const CalibrationProcedureOptions& o, int count,
                                         const std::function<bool(const Pose&)>& accept, int* rejected = nullptr,
                                         const Eigen::Matrix3d* R_centre = nullptr);

// The part of the volume's raster (the same beams) that holds the needle
// at X_ON, grown by margin_m on every side and by extra_x_m more at the
// B-scans' ends, cut to the volume; the whole volume where margin_m is 0.
ScanPattern NeedleRegion(const Scenario::Oct& oct, const NeedleGeometry& g, const Pose& X_ON, double margin_m,
                         double extra_x_m = 0.0);

// The same around points in O (a segmented cloud, say).
ScanPattern PointsRegion(const Scenario::Oct& oct, const std::vector<Eigen::Vector3d>& points_O, double margin_m,
                         double extra_x_m);
// Whether a segmented cloud comes within two beams of an edge of the
// region that is not an edge of the volume (the needle may go on past it).
bool CloudAtRegionEdge(const std::vector<Eigen::Vector3d>& cloud_O, const ScanPattern& region, const Scenario::Oct& oct);

// How much more a region is grown along its B-scans for the segmentation's
// saturation-line test, and the segmentation options a scan of the pattern
// is segmented with (in a region with `margin_m`, the region's own line test:
// CalibrationProcedureOptions::region_line_edge_fraction).
double RegionExtraX(const CalibrationProcedureOptions& o, const ScanPattern& volume);
SegmentationOptions RegionSegmentation(const CalibrationProcedureOptions& o, const ScanPattern& pattern,
                                       double margin_m);

// The whole volume's raster with its A-scans and B-scans at least step_m
// apart (the volume's own sampling where that is coarser, or step_m is 0).
ScanPattern CoarseVolume(const Scenario::Oct& oct, double step_m);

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
