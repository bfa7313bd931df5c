// A scenario: one experiment, as data.
//
// Every default lives in the member initialisers below and nowhere else.
// LoadScenario() starts from them, applies the YAML file, then the
// command-line overrides, and validates; every message names the file (or
// --set) and the key.  WriteScenario() writes the fully resolved scenario.
//
// Frames: L is the bench (the lab table); W is the robot base, placed on the
// bench by X_LW; O is the OCT volume (docs/design.md §3), placed by X_LO.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "octsuture/calibration/calibration_options.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/needle.h"
#include "octsuture/kinematics/robot_model.h"
#include "octsuture/kinematics/se3.h"
#include "octsuture/perception/suture_grading_options.h"
#include "octsuture/procedure/suture_options.h"

namespace octsuture {

struct PoseParam {
  Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();  // URDF convention, Rz·Ry·Rx
  Pose ToPose() const { return PoseFromXyzRpy(xyz_m, rpy_rad); }
};

// a solid box: centre and orientation in the frame its key names, full edge lengths
struct BoxParam {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

// The bench's safety limits that a scenario sets (hil.safety.*; each
// default here only): the safety supervisor's SafetyLimits (hil/) adds to
// them the tip's workspace box in W and the cycle.
struct SafetySettings {
  double joint_margin_rad = 0.035;  // inside the URDF's joint limits by this (2°)
  double speed_fraction = 1.0;      // of the URDF's joint speed limits
  double max_accel_rad_s2 = 40.0;   // any joint's change of speed per second
  double max_tracking_error_rad = 0.05;  // |measured − commanded|, any joint
  int tracking_lag_cycles = 10;     // measured compared with the command this many cycles before (the servo's latency)
  double watchdog_s = 0.04;         // no valid controller message for this long (10 cycles): hold and stop
};

struct Scenario {
  std::string name = "default";
  std::uint64_t seed = 1;      // seeds every random draw of a trial
  std::string backend = "sim"; // sim | hil

  struct Robot {
    std::string urdf = "models/irb120/irb120_suturing.urdf";  // relative paths: from the project root
    PoseParam X_LW;                                           // robot base on the bench
    // home configuration (rad), the seed of every IK: the needle in the
    // nominal orientation with its origin at the centre of the OCT volume's
    // top face, 1.3 mm above the tissue (IK of that pose from the nominal grasp)
    JointVector q_home_rad =
        (JointVector() << -0.347018448, 0.755048451, 0.612280613, -1.91120174, -1.63957237, -2.22496722).finished();
    double repeatability_m = 10e-6;  // ABB IRB 120 data sheet (ISO 9283 pose repeatability)
    // the arm's kinematic accuracy (errors.robot_accuracy): half-widths of
    // uniform draws, per joint, of the true parameters about the URDF's.
    // Of a size that gives the flange an absolute error of the order measured
    // on a non-calibrated ABB six-axis arm (an IRB 1600: position accuracy
    // better than 0.65 mm, rotation accuracy at worst 2.8 mrad; Slamani,
    // Nubiola & Bonev, Industrial Robot 39:57, 2012): over random
    // configurations of the IRB 120 these give a median 0.14 mm, at most
    // about 0.5 mm, and 0.4 and 0.9 mrad in rotation
    // (SimWorld.TheTrueArmIsTheUrdfsOffByItsKinematicErrors)
    struct Accuracy {
      double origin_shift_m = 50e-6;   // each joint frame's origin, per axis
      double zero_offset_rad = 0.3e-3; // each joint's zero
      double axis_tilt_rad = 0.3e-3;   // each joint axis, about a random perpendicular
    } accuracy;
    // the controller's following of the streamed joint path
    // (errors.servo_tracking): late by the latency, through a first-order
    // low-pass; scenario choices of the order of the tens of milliseconds an
    // externally guided IRB controller takes (its position stream runs at
    // 250 Hz, one reference each 4 ms, and its motion filter adds more)
    struct Servo {
      double latency_s = 0.02;
      double filter_time_s = 0.01;
    } servo;
  } robot;

  NeedleGeometry needle;
  double needle_cloud_spacing_m = 40e-6;  // model cloud for ICP (point to plane needs no denser)
  // the true needle's departure from the model the pipeline believes
  // (errors.needle_manufacture): half-widths of uniform draws of its radius
  // and its centreline length, each relative to the model's (the true
  // needle's arc then spans a little more or less than 180°); scenario
  // choices, of the order of a drawn and bent wire's forming tolerance (no
  // published figure for 4-0 needles)
  struct NeedleManufacture {
    double radius_fraction = 0.02;
    double arc_length_fraction = 0.02;
  } needle_manufacture;
  // the needle under the tissue's load (errors.needle_load): the wire bends
  // as a cantilever from the grasped point (sim/needle_load.h), and turns
  // between the jaws where the tissue's moment about their pivot exceeds the
  // grip
  struct NeedleLoad {
    double youngs_modulus_pa = 200e9;  // stainless steel, as suture needles' alloys (193-200 GPa)
    double grip_torque_n_m = 5e-3;     // scenario choice: of the order of 0.3 friction × 20 N clamping × 1 mm
  } needle_load;

  struct GraspSetting {
    Grasp nominal;  // where the needle is meant to be held
    struct Error {  // half-widths of uniform draws around the nominal grasp
      double arc_position_m = 1.0e-3;
      double tilt_rad = 0.17453292519943295;  // 10°
      double twist_rad = 0.0;
    } error;
  } grasp;

  struct Oct {
    // nominal: volume origin above the stage, x_O = x_L, y_O = −z_L (depth
    // downward), z_O = y_L
    PoseParam X_LO{{0.295, 0.115, 0.205}, {-1.5707963267948966, 0.0, 0.0}};
    Eigen::Vector3d field_of_view_m{10.0e-3, 7.15e-3, 10.0e-3};  // x (B-scan), y (depth), z (C-scan)
    Eigen::Vector3i samples{800, 1327, 725};  // A-scans per B-scan, depth samples, B-scans
    struct PlacementError {  // half-widths of uniform draws of the scanner's placement
      double position_m = 2.0e-3;
      double angle_rad = 0.08726646259971647;  // 5°
    } placement_error;
    // the scanner head (objective and housing) as a box in O
    BoxParam head_O{{5.0e-3, -0.085, 5.0e-3}, {0.0, 0.0, 0.0}, {0.07, 0.11, 0.07}};
    // The swept source and detection.  The depth pixel is
    // field_of_view_m[1] / samples[1]; the sweep's wavenumber span follows
    // from it (Δk = π / pixel) and k_samples (≥ 2 samples[1]).
    struct Sweep {
      int k_samples = 2688;                  // samples per sweep (1344 depth bins, 1327 kept)
      double centre_wavelength_m = 1060e-9;
      double source_fwhm_m = 48e-9;          // Gaussian source spectrum, FWHM in wavelength
      double nonlinearity = 0.0;             // k(t) = k_lin(t) + nonlinearity·Δk·(u² − 1/3), u ∈ [−1, 1]
      double rolloff_6db_m = 4.0e-3;         // optical delay at which the fringe power has fallen 6 dB
      int adc_bits = 12;
      double adc_offset_counts = 2048.0;     // balanced detection centres the fringe on mid-scale
      double dc_residual_counts = 150.0;     // reference-arm DC left by imperfect balancing, at the spectrum's peak
      double fringe_counts = 4.0e4;          // fringe amplitude of a unit-reflectance sample at zero delay
      double thermal_noise_counts = 2.0;     // rms per sample
      double shot_noise_counts = 2.0;        // rms per sample at the spectrum's peak (∝ √spectrum)
    } sweep;
    // What the beam meets (the tissue's own optics are under materials).
    struct Optics {
      std::string geometry = "telecentric";  // telecentric | fan
      // fan: the scan's pivot above the zero-delay plane: f² / δ for a scan
      // lens of f = 36 mm (Thorlabs LSM03's effective focal length) whose
      // galvanometer mirror sits δ = 5 mm off its back focal plane (a
      // two-mirror scanner's mirrors lie about 10 mm apart, so that at most
      // one of them can sit at the focal plane)
      double fan_pivot_m = 0.26;
      double beam_start_m = 0.03;            // the objective's exit above the zero-delay plane y_O = 0
      double numerical_aperture = 0.05;      // specular returns within about this angle are collected
      double metal_reflectance = 0.6;        // polished steel near 1 µm
      double metal_diffuse = 1.0e-3;         // collected fraction from the metal's roughness, × cos θ
      double surface_reflectance = 1.0e-4;   // collected fraction from a tissue surface, × cos θ
      double backscatter_per_m = 0.1;        // collected backscatter per metre of tissue, for backscatter 1
      double suture_reflectance = 2.0e-4;    // collected fraction from the suture's surface
      double suture_attenuation_per_m = 2.0e4;
    } optics;
    // The galvanometers' departures from the raster they are commanded
    // (errors.scanner_geometry, which also makes the beams a fan about
    // optics.fan_pivot_m); the pipeline keeps the commanded raster.  A
    // commanded lateral (x, z) lands at
    //   x' = x + nonlinearity · F_x · u³ + axis_skew · (z' − z_c),
    //   z' = z + nonlinearity · F_z · v³,
    // u, v ∈ [−1, 1] across the fields F_x, F_z about their centres.
    struct Galvo {
      // position error at the field's edge, as a fraction of the full field:
      // the 99.9 % linearity closed-loop galvanometer data sheets state
      // (e.g. Cambridge Technology 6210H, Thorlabs GVS series)
      double nonlinearity = 1.0e-3;
      // the C-scan's axis turned toward the B-scan's from perpendicular:
      // a scenario choice, the two mirrors' mounting (no published figure)
      double axis_skew_rad = 1.0e-3;
    } galvo;
    // The A-scan processor (the same code for simulated and real spectra).
    struct Processing {
      std::string background = "bscan_mean";  // bscan_mean | none
      std::string window = "hann";             // hann | none
      double dispersion_a2 = 0.0;              // phase a2·u² over the sweep (u ∈ [−1, 1]), rad
      int crop_start = 0;                      // first depth bin kept
      double db_min = 55.0, db_max = 115.0;    // mapped to 0 and 255
    } processing;
  } oct;

  struct Scene {  // boxes in L
    BoxParam table{{0.20, 0.0, -0.025}, {0.0, 0.0, 0.0}, {1.2, 1.0, 0.05}};
    BoxParam stage{{0.30, 0.12, 0.09825}, {0.0, 0.0, 0.0}, {0.05, 0.05, 0.1965}};
    BoxParam tissue_block{{0.30, 0.12, 0.1995}, {0.0, 0.0, 0.0}, {14.0e-3, 14.0e-3, 6.0e-3}};
  } scene;

  // The tissue block (scene.tissue_block places it; its rpy is the surface
  // tilt) and its wound, which runs along the block's y_L edge (the OCT's C-scan).
  struct Tissue {
    std::string material = "phantom";  // phantom | porcine_skin
    double roughness_rms_m = 3e-6;     // surface height noise
    double roughness_length_m = 0.3e-3;  // its correlation length
    double residual_deformation = 0.05;  // fraction of the deformation left after pull-through
    // the block's settling on the stage between the wound scan and the
    // insertion (errors.tissue_settling): it sinks by a uniform draw in
    // [0, sink_m] and shifts by uniform draws within ±shift_m along its two
    // horizontal axes, once, when the needle first comes near it; scenario
    // choices (a soft block creeping under its own weight and drying)
    struct Settling {
      double sink_m = 30e-6;
      double shift_m = 10e-6;
    } settling;
    struct Mesh {
      double fine_spacing_m = 0.2e-3;    // across the wound and around the stitch plane
      double coarse_spacing_m = 1.0e-3;  // far from them
      double top_spacing_m = 0.05e-3;    // first layer under the surface
      double growth = 1.3;               // spacing growth away from the fine zones
    } mesh;
  } tissue;

  struct Wound {
    std::string shape = "v";       // v | u | notch | random
    double width_m = 3.5e-3;       // at the surface
    double depth_m = 2.0e-3;
    double length_m = 12.0e-3;     // along the wound, centred on the block
    double offset_m = 0.0;         // centre line's shift across the wound direction
    double perturbation = 0.15;    // random: relative amplitude of the smooth shape changes
    double notch_floor = 0.4;      // notch: flat floor width as a fraction of the width
    // every shape's centre line and width varying along the wound
    // (errors.wound_variation): three sinusoids each, of a third of these
    // amplitudes, random phases and wavelengths drawn in [0.5, 1.5] ×
    // wavelength_m (at most these amplitudes, in sum); scenario
    // choices (a cut's walls are not straight to a tenth of a millimetre)
    struct Variation {
      double centre_m = 50e-6;
      double width_fraction = 0.05;
      double wavelength_m = 2.0e-3;
    } variation;
  } wound;

  struct Materials {
    struct Phantom {
      double youngs_modulus_pa = 100e3;
      double poisson_ratio = 0.49;
      double relaxation_time_s = 0.5;
      double friction_n_per_m = 20.0;
      double puncture_force_n = 0.08;
      double group_index = 1.41;
      double attenuation_per_m = 600.0;
      double backscatter = 1.0;
    } phantom;
    struct PorcineSkin {
      double epidermis_thickness_m = 80e-6;
      double epidermis_youngs_modulus_pa = 1.5e6;
      double dermis_youngs_modulus_pa = 150e3;
      double poisson_ratio = 0.48;
      double relaxation_time_s = 1.0;
      double friction_n_per_m = 40.0;
      double puncture_force_n = 0.3;
      double group_index = 1.40;
      double epidermis_attenuation_per_m = 3000.0;
      double dermis_attenuation_per_m = 2000.0;
      double epidermis_backscatter = 1.5;
      double dermis_backscatter = 1.0;
    } porcine_skin;
    // errors.group_index: the tissue's true group index a uniform draw
    // within ± this about the material's above (which the grader believes,
    // grading.group_index): a scenario choice, of the order of the spread of
    // published indices of silicone and of skin near 1 µm (1.38-1.44)
    double group_index_error = 0.02;
  } materials;

  // the suture grader's beliefs: the group refractive index it divides the
  // optical depth below the surface by, per material (the simulated tissue's
  // own is under materials.*; a difference between the two is an error source)
  struct Grading {
    struct GroupIndex {
      double phantom = 1.41;
      double porcine_skin = 1.40;
    } group_index;
    // every other threshold of the grader (grading.<field>; its group_index
    // comes from group_index above, its layer search from wound_analysis)
    SutureGradingOptions options;
  } grading;

  // the wound analysis's thresholds (wound_analysis.<field>), used by the
  // procedure's wound scan, the wound-analysis study and the grader's layer
  WoundAnalysisOptions wound_analysis;

  // the suture planner's and the stitch path's thresholds
  // (planning.plan.<field>, planning.path.<field>)
  struct Planning {
    SuturePlanOptions plan;
    SuturePathOptions path;
  } planning;

  // error sources, each switchable on its own
  struct Errors {
    bool grasp = true;               // X_EN drawn from grasp.error
    bool repeatability = true;       // joint noise of robot.repeatability_m
    bool tissue_deformation = true;  // off: the needle cuts a rigid tissue
    bool robot_accuracy = true;      // the true arm's kinematics off the URDF by robot.accuracy
    bool servo_tracking = true;      // the arm follows the path late and filtered (robot.servo), as above
    // the scan a fan about oct.optics.fan_pivot_m with the galvanometers'
    // errors (oct.galvo), as above
    bool scanner_geometry = true;
    bool needle_manufacture = true;  // the true needle's radius and length off the model's (needle_manufacture), as above
    bool needle_load = true;         // the needle bends under the tissue's load and turns in the jaws (needle_load), as above
    bool tissue_settling = true;     // the block settles between the wound scan and the insertion (tissue.settling), as above
    bool wound_variation = true;     // the wound's walls vary along it (wound.variation), as above
    bool group_index = true;         // the tissue's true group index drawn about the material's (materials.group_index_error)
  } errors;

  // the calibration procedure (docs/design.md §1 step 1): its settings, the
  // needle perception's and the solver's (calibration.<field>,
  // calibration.segmentation.<field>, calibration.icp.<field>,
  // calibration.solver.<field>)
  CalibrationSettings calibration;

  struct CollisionSetting {
    double padding_m = 0.0;             // extra clearance demanded everywhere
    // and between the arm's links and the obstacles, for the arm's absolute
    // accuracy: under robot.accuracy's errors the jaws land up to 0.46 mm
    // off the model's (2,000 draws)
    double arm_padding_m = 0.5e-3;
    double path_resolution_m = 0.2e-3;  // largest motion of any point between path samples
    bool allow_needle_in_tissue = false;
  } collision;

  IkOptions ik;

  // the bench (backend: hil): the ABB controller over EGM, the safety
  // supervisor in front of it, the OCT's digitizer and galvanometers
  // (hil.<group>.<field>; docs/design.md, the bench)
  struct Hil {
    // none: the real bench; simulated: the bench's software — the EGM link
    // over UDP on the loopback to a fake controller that moves the simulated
    // world's arm, and the digitizer path on a board fed by the simulated
    // scanner — on the simulated world (evaluated against its truth)
    std::string world = "none";
    bool yes = false;  // the operator's steps answered yes without asking (unattended runs against fakes)
    struct Egm {
      std::string host = "0.0.0.0";  // the link listens here (the PC is EGM's UDP server)
      int port = 6510;
      double connect_timeout_s = 10.0;
      double start_tolerance_rad = 0.01;
      double rest_speed_rad_s = 1e-3;
      double settle_s = 0.1;
      double settle_timeout_s = 2.0;
      int realtime_priority = 40;
      // hil.world simulated: the fake controller — thread, on a thread of
      // the trial's process; process, `octsuture fake-egm --world-port` as
      // a child of the trial's process; external, one the operator starts
      // (the trial says the command) — the latter two moving the world's
      // arm over the plant's wire (hil/plant_wire.h) on world_port (0: a
      // free port)
      std::string fake = "process";
      int world_port = 0;
      // the fake controller's model (hil.world: simulated, and fake-egm)
      int fake_latency_cycles = 0;
      double fake_filter_s = 0.0;
    } egm;
    struct Safety : SafetySettings {
      // the needle tip's workspace: a box this half-size (W axes) about the
      // scanner's nominal origin
      Eigen::Vector3d tip_box_half_m{0.1, 0.1, 0.1};
    } safety;
    struct Digitizer {
      std::string board = "alazar";  // alazar | replay (hil.digitizer.replay) | simulated (hil.world: simulated)
      int system_id = 1, board_id = 1;
      int trigger_level = 160;
      double buffer_timeout_s = 2.0;
      int posted_buffers = 4;
      std::string replay = "none";  // a recording's .octraw (none: no recording)
    } digitizer;
    // the mirrors reach the volume's field (oct.field_of_view_m from 0) and
    // this much beyond each side (the grading's region may pass the field's edge)
    double galvo_margin_m = 5e-3;
  } hil;
};

// The exact bench: the grasp, the arm's repeatability and the tissue's
// deformation the only error sources, as in the paper's own account of its
// bench. The other sources' names (each the switch errors.<name>: the arm's
// accuracy, the servo, the scanner's geometry, the tissue's group index, the
// needle's manufacture and load, the tissue's settling, the wound's
// variation), and a scenario with them off. For the figures of the method on
// an exact bench (the tests of single parts, a benchmark's baseline); each
// source has its own test against an analytic case.
const std::vector<std::string>& AddedErrorSources();
Scenario ExactBench(Scenario s);

// One command-line override: dotted key and a YAML value ("[1, 2, 3]", "0.5").
using Override = std::pair<std::string, std::string>;
Override ParseOverride(const std::string& key_equals_value);  // throws on "no '='"

// Defaults, then the file (unless path is empty), then the overrides; validated.
Scenario LoadScenario(const std::string& path, const std::vector<Override>& overrides = {});
// The same with each override's origin named in its errors (origins[i], e.g.
// "campaigns/x.yaml:12: axes.tissue.material[1]") instead of "--set key=value".
Scenario LoadScenario(const std::string& path, const std::vector<Override>& overrides,
                      const std::vector<std::string>& origins);
// The scenario as YAML, every key present; a header comment says where it came from.
std::string ScenarioToYaml(const Scenario& s, const std::string& header_comment = "");
void WriteScenario(const Scenario& s, const std::string& path, const std::string& header_comment = "");
// All keys a scenario file may hold, with a one-line description each.
std::vector<std::pair<std::string, std::string>> ScenarioKeys();

// Absolute path of a project-relative path (models/, scenarios/ ...).
std::string ProjectPath(const std::string& relative);

}  // namespace octsuture
