#include "octsuture/scenario.h"
#include "octsuture/output_file.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "octsuture/oct/oct.h"
#include "yaml_file.h"

#ifndef OCTSUTURE_SOURCE_DIR
#define OCTSUTURE_SOURCE_DIR "."
#endif

namespace octsuture {

std::string ProjectPath(const std::string& relative) {
  const std::filesystem::path p(relative);
  if (p.is_absolute()) return relative;
  return (std::filesystem::path(OCTSUTURE_SOURCE_DIR) / p).lexically_normal().string();
}

namespace {

using yaml_file::Cut;
using yaml_file::FormatNumber;
using yaml_file::Quoted;
using yaml_file::Shown;
using yaml_file::Suggest;
using yaml_file::Where;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Range {
  double lo = -kInf, hi = kInf;
  bool lo_open = false;  // lo excluded
  std::string Describe() const {
    std::ostringstream s;
    if (lo > -kInf && hi < kInf) s << "in " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
    else if (lo > -kInf) s << (lo_open ? "> " : ">= ") << lo;
    else s << "<= " << hi;
    return s.str();
  }
  bool Holds(double v) const { return (lo_open ? v > lo : v >= lo) && v <= hi && std::isfinite(v); }
};
const Range kAny{};
const Range kPositive{0.0, kInf, true};
const Range kNonNegative{0.0, kInf, false};
Range Between(double lo, double hi) { return {lo, hi, false}; }

// The one list of keys.  Every reader, writer and key listing walks it.
struct Visitor {
  virtual ~Visitor() = default;
  virtual void Text(const std::string& key, std::string& v, const char* doc) = 0;
  virtual void Choice(const std::string& key, std::string& v, const std::vector<std::string>& choices,
                      const char* doc) = 0;
  virtual void Flag(const std::string& key, bool& v, const char* doc) = 0;
  virtual void Integer(const std::string& key, long long& v, long long lo, long long hi, const char* doc) = 0;
  virtual void Real(const std::string& key, double& v, const Range& r, const char* doc) = 0;
  virtual void Vector(const std::string& key, double* v, int n, const Range& r, const char* doc) = 0;
  virtual void IntVector(const std::string& key, long long* v, int n, long long lo, long long hi, const char* doc) = 0;
};

// adapters between the struct's types and the visitor's
struct Fields {
  Visitor& v;
  void Int(const std::string& key, int& x, long long lo, long long hi, const char* doc) {
    long long t = x;
    v.Integer(key, t, lo, hi, doc);
    x = static_cast<int>(t);
  }
  void U64(const std::string& key, std::uint64_t& x, const char* doc) {
    long long t = static_cast<long long>(x);
    v.Integer(key, t, 0, std::numeric_limits<long long>::max(), doc);
    x = static_cast<std::uint64_t>(t);
  }
  void Unsigned(const std::string& key, unsigned& x, const char* doc) {
    long long t = x;
    v.Integer(key, t, 0, std::numeric_limits<unsigned>::max(), doc);
    x = static_cast<unsigned>(t);
  }
  void Vec3(const std::string& key, Eigen::Vector3d& x, const Range& r, const char* doc) {
    v.Vector(key, x.data(), 3, r, doc);
  }
  void Vec3i(const std::string& key, Eigen::Vector3i& x, long long lo, long long hi, const char* doc) {
    long long t[3] = {x[0], x[1], x[2]};
    v.IntVector(key, t, 3, lo, hi, doc);
    for (int i = 0; i < 3; ++i) x[i] = static_cast<int>(t[i]);
  }
  void PoseP(const std::string& key, PoseParam& p, const char* what) {
    Vec3(key + ".xyz_m", p.xyz_m, kAny, (std::string(what) + ": position (m)").c_str());
    Vec3(key + ".rpy_rad", p.rpy_rad, Between(-7.0, 7.0),
         (std::string(what) + ": roll, pitch, yaw (rad; R = Rz·Ry·Rx)").c_str());
  }
  void BoxP(const std::string& key, BoxParam& b, const char* what) {
    Vec3(key + ".center_m", b.center_m, kAny, (std::string(what) + ": centre (m)").c_str());
    Vec3(key + ".rpy_rad", b.rpy_rad, Between(-7.0, 7.0), (std::string(what) + ": orientation (rad)").c_str());
    Vec3(key + ".size_m", b.size_m, kPositive, (std::string(what) + ": full edge lengths (m)").c_str());
  }
};

void VisitScenario(Scenario& s, Visitor& vis) {
  Fields f{vis};
  vis.Text("name", s.name, "a short name for the experiment, used in output folders");
  f.U64("seed", s.seed, "random seed; the same scenario and seed give the same numbers");
  vis.Choice("backend", s.backend, {"sim", "hil"}, "sim: the simulated world; hil: the real bench");

  vis.Text("robot.urdf", s.robot.urdf, "robot and tool URDF (relative: from the project root)");
  f.PoseP("robot.X_LW", s.robot.X_LW, "robot base W on the bench L");
  vis.Vector("robot.q_home_rad", s.robot.q_home_rad.data(), 6, Between(-7.0, 7.0),
             "home joint configuration (rad), seed of every IK");
  vis.Real("robot.repeatability_m", s.robot.repeatability_m, Between(0.0, 1e-3),
           "pose repeatability of the arm (m)");
  vis.Real("robot.accuracy.origin_shift_m", s.robot.accuracy.origin_shift_m, Between(0.0, 5e-3),
           "the true arm: each joint frame's origin off the URDF's by up to this per axis (m)");
  vis.Real("robot.accuracy.zero_offset_rad", s.robot.accuracy.zero_offset_rad, Between(0.0, 0.05),
           "the true arm: each joint's zero off by up to this (rad)");
  vis.Real("robot.accuracy.axis_tilt_rad", s.robot.accuracy.axis_tilt_rad, Between(0.0, 0.05),
           "the true arm: each joint axis tilted by up to this about a random perpendicular (rad)");
  vis.Real("robot.servo.latency_s", s.robot.servo.latency_s, Between(0.0, 0.5),
           "the true arm follows the streamed path this late (s)");
  vis.Real("robot.servo.filter_time_s", s.robot.servo.filter_time_s, Between(0.0, 0.5),
           "through a first-order low-pass of this time constant (s)");

  vis.Real("needle.arc_length_m", s.needle.arc_length_m, Between(1e-3, 0.1), "centreline length, body plus tip (m)");
  vis.Real("needle.width_m", s.needle.width_m, Between(1e-5, 5e-3), "wire diameter (m)");
  vis.Real("needle.tip_length_m", s.needle.tip_length_m, kPositive, "taper-point cone length (m)");
  vis.Real("needle_manufacture.radius_fraction", s.needle_manufacture.radius_fraction, Between(0.0, 0.2),
           "errors.needle_manufacture: half-width of the true needle's radius error, relative to the model's");
  vis.Real("needle_manufacture.arc_length_fraction", s.needle_manufacture.arc_length_fraction, Between(0.0, 0.2),
           "errors.needle_manufacture: half-width of the true needle's centreline length error, relative to the model's");
  vis.Real("needle_load.youngs_modulus_pa", s.needle_load.youngs_modulus_pa, Between(1e9, 1e12),
           "errors.needle_load: the needle wire's Young's modulus (Pa)");
  vis.Real("needle_load.grip_torque_n_m", s.needle_load.grip_torque_n_m, Between(0.0, 1.0),
           "errors.needle_load: the moment about the jaws' pivot the grip holds before the needle turns (N m)");
  vis.Real("needle.cloud_spacing_m", s.needle_cloud_spacing_m, Between(1e-6, 2e-4),
           "point spacing of the needle's model cloud (m)");

  vis.Real("grasp.arc_position_m", s.grasp.nominal.arc_position_m, kNonNegative,
           "grasped point: arc distance behind the tip/body interface (m)");
  vis.Real("grasp.tilt_rad", s.grasp.nominal.tilt_rad, Between(-0.5, 0.5), "needle rotated about the jaws' closing axis (rad)");
  vis.Real("grasp.twist_rad", s.grasp.nominal.twist_rad, Between(-0.5, 0.5), "needle rolled about its wire (rad)");
  vis.Real("grasp.error.arc_position_m", s.grasp.error.arc_position_m, Between(0.0, 5e-3),
           "half-width of the uniform grasp position error (m)");
  vis.Real("grasp.error.tilt_rad", s.grasp.error.tilt_rad, Between(0.0, 0.5), "half-width of the uniform tilt error (rad)");
  vis.Real("grasp.error.twist_rad", s.grasp.error.twist_rad, Between(0.0, 0.5), "half-width of the uniform twist error (rad)");

  f.PoseP("oct.X_LO", s.oct.X_LO, "OCT volume frame O on the bench L");
  f.Vec3("oct.field_of_view_m", s.oct.field_of_view_m, Between(1e-4, 0.1), "volume extent along x (B-scan), y (depth), z (C-scan) (m, 0.1 mm to 10 cm)");
  f.Vec3i("oct.samples", s.oct.samples, 2, 100000, "A-scans per B-scan, depth samples, B-scans");
  vis.Real("oct.placement_error.position_m", s.oct.placement_error.position_m, Between(0.0, 0.02),
           "half-width of the uniform scanner position error (m)");
  vis.Real("oct.placement_error.angle_rad", s.oct.placement_error.angle_rad, Between(0.0, 0.5),
           "half-width of the uniform scanner angle error (rad)");
  f.BoxP("oct.head_O", s.oct.head_O, "scanner head, a box in O");
  auto& sw = s.oct.sweep;
  f.Int("oct.sweep.k_samples", sw.k_samples, 16, 1 << 16, "samples per sweep (at least twice oct.samples[1])");
  vis.Real("oct.sweep.centre_wavelength_m", sw.centre_wavelength_m, Between(400e-9, 2000e-9), "centre wavelength of the swept source (m)");
  vis.Real("oct.sweep.source_fwhm_m", sw.source_fwhm_m, Between(1e-9, 500e-9), "FWHM of the Gaussian source spectrum, in wavelength (m)");
  vis.Real("oct.sweep.nonlinearity", sw.nonlinearity, Between(-0.2, 0.2), "quadratic departure of the sweep from linear in k, in units of its span");
  vis.Real("oct.sweep.rolloff_6db_m", sw.rolloff_6db_m, Between(1e-4, 1.0), "optical delay where the fringe power has fallen 6 dB (m)");
  f.Int("oct.sweep.adc_bits", sw.adc_bits, 8, 16, "digitizer resolution (bits)");
  vis.Real("oct.sweep.adc_offset_counts", sw.adc_offset_counts, Between(0.0, 65535.0), "fringe centre in ADC counts");
  vis.Real("oct.sweep.dc_residual_counts", sw.dc_residual_counts, Between(0.0, 65535.0), "reference DC left after balanced detection (counts)");
  vis.Real("oct.sweep.fringe_counts", sw.fringe_counts, Between(0.0, 1e9), "fringe amplitude of a unit-reflectance sample (counts)");
  vis.Real("oct.sweep.thermal_noise_counts", sw.thermal_noise_counts, Between(0.0, 1e4), "thermal noise rms per sample (counts)");
  vis.Real("oct.sweep.shot_noise_counts", sw.shot_noise_counts, Between(0.0, 1e4), "shot noise rms per sample at the spectrum's peak (counts)");
  auto& op = s.oct.optics;
  vis.Choice("oct.optics.geometry", op.geometry, {"telecentric", "fan"}, "beam geometry of the scan");
  vis.Real("oct.optics.fan_pivot_m", op.fan_pivot_m, Between(1e-3, 1.0), "fan geometry: scan pivot above the zero-delay plane (m)");
  vis.Real("oct.optics.beam_start_m", op.beam_start_m, Between(0.0, 0.5), "objective exit above the zero-delay plane (m)");
  vis.Real("oct.optics.numerical_aperture", op.numerical_aperture, Between(1e-3, 0.5), "numerical aperture of the objective");
  vis.Real("oct.optics.metal_reflectance", op.metal_reflectance, Between(0.0, 1.0), "specular reflectance of the needle and driver");
  vis.Real("oct.optics.metal_diffuse", op.metal_diffuse, Between(0.0, 1.0), "collected diffuse fraction from metal at normal incidence");
  vis.Real("oct.optics.surface_reflectance", op.surface_reflectance, Between(0.0, 1.0), "collected fraction from a tissue surface at normal incidence");
  vis.Real("oct.optics.backscatter_per_m", op.backscatter_per_m, Between(0.0, 1e3), "collected backscatter per metre of tissue of backscatter 1 (1/m)");
  vis.Real("oct.optics.suture_reflectance", op.suture_reflectance, Between(0.0, 1.0), "collected fraction from the suture's surface");
  vis.Real("oct.optics.suture_attenuation_per_m", op.suture_attenuation_per_m, Between(0.0, 1e7), "attenuation inside the suture (1/m)");
  vis.Real("oct.galvo.nonlinearity", s.oct.galvo.nonlinearity, Between(-0.05, 0.05),
           "errors.scanner_geometry: the galvanometers' position error at the field's edge, fraction of the full field (cubic)");
  vis.Real("oct.galvo.axis_skew_rad", s.oct.galvo.axis_skew_rad, Between(-0.05, 0.05),
           "errors.scanner_geometry: the C-scan axis turned toward the B-scan's from perpendicular (rad)");
  auto& pr = s.oct.processing;
  vis.Choice("oct.processing.background", pr.background, {"bscan_mean", "none"}, "background subtracted from every spectrum");
  vis.Choice("oct.processing.window", pr.window, {"hann", "none"}, "spectral window before the FFT");
  vis.Real("oct.processing.dispersion_a2", pr.dispersion_a2, Between(-1e3, 1e3), "dispersion compensation phase a2·u² (rad)");
  f.Int("oct.processing.crop_start", pr.crop_start, 0, 1 << 15, "first depth bin kept");
  vis.Real("oct.processing.db_min", pr.db_min, Between(-100.0, 300.0), "dB mapped to 0 in 8-bit images");
  vis.Real("oct.processing.db_max", pr.db_max, Between(-100.0, 300.0), "dB mapped to 255 in 8-bit images");

  f.BoxP("scene.table", s.scene.table, "table, a box in L");
  f.BoxP("scene.stage", s.scene.stage, "stage under the tissue, a box in L");
  f.BoxP("scene.tissue_block", s.scene.tissue_block, "tissue block, a box in L");

  vis.Choice("tissue.material", s.tissue.material, {"phantom", "porcine_skin"}, "tissue material of the block");
  vis.Real("tissue.roughness_rms_m", s.tissue.roughness_rms_m, Between(0.0, 1e-4), "RMS height of the surface roughness (m)");
  vis.Real("tissue.roughness_length_m", s.tissue.roughness_length_m, Between(1e-5, 1e-2), "correlation length of the roughness (m)");
  vis.Real("tissue.residual_deformation", s.tissue.residual_deformation, Between(0.0, 1.0),
           "fraction of the deformation at withdrawal that stays after pull-through");
  vis.Real("tissue.settling.sink_m", s.tissue.settling.sink_m, Between(0.0, 1e-3),
           "errors.tissue_settling: the block sinks by up to this before the insertion (m)");
  vis.Real("tissue.settling.shift_m", s.tissue.settling.shift_m, Between(0.0, 1e-3),
           "errors.tissue_settling: and shifts by up to this along each horizontal axis (m)");
  vis.Real("tissue.mesh.fine_spacing_m", s.tissue.mesh.fine_spacing_m, Between(2e-5, 2e-3), "FEM node spacing near the wound and stitch (m)");
  vis.Real("tissue.mesh.coarse_spacing_m", s.tissue.mesh.coarse_spacing_m, Between(1e-4, 5e-3), "FEM node spacing far from them (m)");
  vis.Real("tissue.mesh.top_spacing_m", s.tissue.mesh.top_spacing_m, Between(1e-5, 1e-3), "FEM layer thickness at the surface (m)");
  vis.Real("tissue.mesh.growth", s.tissue.mesh.growth, Between(1.0, 2.0), "FEM spacing growth away from the fine zones");

  vis.Choice("wound.shape", s.wound.shape, {"v", "u", "notch", "random"}, "cross-section of the wound");
  vis.Real("wound.width_m", s.wound.width_m, Between(1e-4, 0.012), "wound width at the surface (m)");
  vis.Real("wound.depth_m", s.wound.depth_m, Between(1e-4, 5e-3), "wound depth (m)");
  vis.Real("wound.length_m", s.wound.length_m, Between(1e-3, 0.1), "wound length along the block (m)");
  vis.Real("wound.offset_m", s.wound.offset_m, Between(-0.01, 0.01), "shift of the wound across its direction (m)");
  vis.Real("wound.perturbation", s.wound.perturbation, Between(0.0, 0.5), "random shape: relative amplitude of its variations");
  vis.Real("wound.notch_floor", s.wound.notch_floor, Between(0.0, 0.9), "notch: floor width as a fraction of the width");
  vis.Real("wound.variation.centre_m", s.wound.variation.centre_m, Between(0.0, 1e-3),
           "errors.wound_variation: the centre line's wander along the wound, at most (m)");
  vis.Real("wound.variation.width_fraction", s.wound.variation.width_fraction, Between(0.0, 0.3),
           "errors.wound_variation: the width's relative variation along the wound, at most");
  vis.Real("wound.variation.wavelength_m", s.wound.variation.wavelength_m, Between(1e-4, 0.05),
           "errors.wound_variation: the variations' typical wavelength (m)");

  auto& ph = s.materials.phantom;
  vis.Real("materials.phantom.youngs_modulus_pa", ph.youngs_modulus_pa, Between(1e3, 1e8), "Young's modulus (Pa)");
  vis.Real("materials.phantom.poisson_ratio", ph.poisson_ratio, Between(0.0, 0.499), "Poisson's ratio");
  vis.Real("materials.phantom.relaxation_time_s", ph.relaxation_time_s, Between(0.0, 100.0), "viscous relaxation time (s)");
  vis.Real("materials.phantom.friction_n_per_m", ph.friction_n_per_m, Between(0.0, 1e4), "needle friction per inserted length (N/m)");
  vis.Real("materials.phantom.puncture_force_n", ph.puncture_force_n, Between(0.0, 100.0), "force at which the tip pierces the surface (N)");
  vis.Real("materials.phantom.group_index", ph.group_index, Between(1.0, 2.0), "group refractive index at the OCT's band");
  vis.Real("materials.phantom.attenuation_per_m", ph.attenuation_per_m, Between(0.0, 1e5), "OCT attenuation coefficient (1/m)");
  vis.Real("materials.phantom.backscatter", ph.backscatter, Between(0.0, 100.0), "relative backscatter strength");
  auto& sk = s.materials.porcine_skin;
  vis.Real("materials.porcine_skin.epidermis_thickness_m", sk.epidermis_thickness_m, Between(1e-6, 1e-3), "epidermis thickness (m)");
  vis.Real("materials.porcine_skin.epidermis_youngs_modulus_pa", sk.epidermis_youngs_modulus_pa, Between(1e3, 1e8), "epidermis Young's modulus (Pa)");
  vis.Real("materials.porcine_skin.dermis_youngs_modulus_pa", sk.dermis_youngs_modulus_pa, Between(1e3, 1e8), "dermis Young's modulus (Pa)");
  vis.Real("materials.porcine_skin.poisson_ratio", sk.poisson_ratio, Between(0.0, 0.499), "Poisson's ratio");
  vis.Real("materials.porcine_skin.relaxation_time_s", sk.relaxation_time_s, Between(0.0, 100.0), "viscous relaxation time (s)");
  vis.Real("materials.porcine_skin.friction_n_per_m", sk.friction_n_per_m, Between(0.0, 1e4), "needle friction per inserted length (N/m)");
  vis.Real("materials.porcine_skin.puncture_force_n", sk.puncture_force_n, Between(0.0, 100.0), "force at which the tip pierces the surface (N)");
  vis.Real("materials.porcine_skin.group_index", sk.group_index, Between(1.0, 2.0), "group refractive index at the OCT's band");
  vis.Real("materials.porcine_skin.epidermis_attenuation_per_m", sk.epidermis_attenuation_per_m, Between(0.0, 1e5), "epidermis OCT attenuation (1/m)");
  vis.Real("materials.porcine_skin.dermis_attenuation_per_m", sk.dermis_attenuation_per_m, Between(0.0, 1e5), "dermis OCT attenuation (1/m)");
  vis.Real("materials.porcine_skin.epidermis_backscatter", sk.epidermis_backscatter, Between(0.0, 100.0), "epidermis relative backscatter");
  vis.Real("materials.porcine_skin.dermis_backscatter", sk.dermis_backscatter, Between(0.0, 100.0), "dermis relative backscatter");

  vis.Real("materials.group_index_error", s.materials.group_index_error, Between(0.0, 0.2),
           "errors.group_index: half-width of the uniform draw of the tissue's true group index about its material's");
  vis.Real("grading.group_index.phantom", s.grading.group_index.phantom, Between(1.0, 2.0),
           "group index the suture grader believes for phantom");
  vis.Real("grading.group_index.porcine_skin", s.grading.group_index.porcine_skin, Between(1.0, 2.0),
           "group index the suture grader believes for porcine skin");

  {
    SutureGradingOptions& g = s.grading.options;
    const Range um{0.0, 5e-3, false};
    vis.Real("grading.suture_radius_m", g.suture_radius_m, kPositive, "the suture's radius (m)");
    vis.Real("grading.surface_trim_m", g.surface_trim_m, um, "the surface lines leave out layers farther off than max(this, 3 robust SD) (m)");
    vis.Real("grading.min_depth_below_surface_m", g.min_depth_below_surface_m, um, "the thread is looked for this far below the surface's return (m)");
    vis.Real("grading.search_band_m", g.search_band_m, kPositive, "and at most this far either side of the planned circle (m)");
    vis.Real("grading.context_m", g.context_m, kPositive, "the tissue around a thread candidate: its median over ± this (m)");
    f.Int("grading.min_brightness", g.min_brightness, 0, 255, "the thread's return (8-bit, mean over 3 pixels) at least this");
    f.Int("grading.min_contrast", g.min_contrast, 0, 255, "and this much above the tissue around it");
    vis.Real("grading.region_half_width_m", g.region_half_width_m, kPositive, "the grading region volume: ± this about the plan's plane (m)");
    vis.Real("grading.bscan_step_m", g.bscan_step_m, kPositive, "its B-scans this far apart (m)");
    vis.Real("grading.exposed_above_guide_m", g.exposed_above_guide_m, um, "a thread top standing out of the surface is read only where the guide circle stands at most this far out of the surface (m)");
    vis.Real("grading.min_sin_beam_thread", g.min_sin_beam_thread, Between(0.0, 1.0), "thread points where sin(beam, thread) is below this are left out");
    vis.Real("grading.end_clearance_m", g.end_clearance_m, um, "thread points this close to the surface are left out of the fits (m)");
    vis.Real("grading.trim_floor_m", g.trim_floor_m, kPositive, "the thread's fits drop points farther off than max(this, 3 × spread) (m)");
    vis.Real("grading.local_fit_m", g.local_fit_m, kPositive, "each crossing refined on the thread within this of it (m)");
    vis.Real("grading.end_window_m", g.end_window_m, kPositive, "each crossing first continued from the thread's last stretch this long, nearest the crossing (m)");
    vis.Real("grading.local_reach_m", g.local_reach_m, um, "the refined crossing at most this far along the thread from where it is continued (m; 0: no refinement)");
    f.Int("grading.min_local_points", g.min_local_points, 3, 100000, "the refinement needs at least this many thread points");
    vis.Real("grading.refine_min_offset_m", g.refine_min_offset_m, um, "and refines only where their median offset from the circle exceeds this (m)");
    vis.Real("grading.own_wall_slack_rad", g.own_wall_slack_rad, Between(0.0, 1.0), "a wall point (right exit, left bite) may lie where the surface falls back against its wall's rise by up to this (rad): a tilted floor's corner");
    vis.Flag("grading.gap_line", g.gap_line, "the wall crossings from the thread seen across the gap, where it meets the wall steeply enough (grading.gap_line_min_sin_ratio)");
    vis.Real("grading.gap_line_min_sin_ratio", g.gap_line_min_sin_ratio, Between(0.0, 10.0), "the gap's line gives a wall point where the sine of its angle with the wall is at least this times the side's arc's");
  }
  {
    SuturePlanOptions& p = s.planning.plan;
    vis.Real("planning.plan.depth_fraction", p.depth_fraction, Between(0.05, 1.0), "the suturing depth, a fraction of the wound's depth");
    vis.Real("planning.plan.depth_step", p.depth_step, Between(0.01, 1.0), "shallower in these steps where a depth does not plan");
    vis.Real("planning.plan.min_depth_fraction", p.min_depth_fraction, Between(0.05, 1.0), "down to this fraction, else refused");
    vis.Real("planning.plan.exit_margin_m", p.exit_margin_m, kNonNegative, "the tip this far past the left exit before the grasp reaches the right bite (m)");
    vis.Real("planning.plan.cavity_clearance_m", p.cavity_clearance_m, kNonNegative, "the tip's circle at least this above the wound's floor (m)");
    vis.Real("planning.plan.rim_margin_widths", p.rim_margin_widths, Between(0.0, 100.0), "the right bite and the left exit at least this many needle widths outside their rims");
    vis.Real("planning.plan.floor_tolerance_m", p.floor_tolerance_m, Between(0.0, 1e-3), "the wound's floor: the layer within this of its deepest point; the wall points are equidistant from its middle");
    vis.Real("planning.plan.plane_tilt_rad", p.plane_tilt_rad, Between(0.0, 0.35), "where the joint path refuses the plan in the B-scan's plane, the plane turned this far either way about the outer holes (rad; 0: never)");
    f.Int("planning.plan.arc_samples", p.arc_samples, 2, 100000, "points per planned arc");
    SuturePathOptions& q = s.planning.path;
    vis.Real("planning.path.step_rad", q.step_rad, Between(1e-4, 0.2), "between the stitch's milestones (rad)");
    vis.Real("planning.path.lead_in_rad", q.lead_in_rad, Between(0.0, 1.0), "the first milestone: the tip this far before the right bite (rad)");
    vis.Real("planning.path.overturn_rad", q.overturn_rad, Between(0.0, 1.5), "the last: the tip this far past the left exit (rad)");
    vis.Real("planning.path.min_past_exit_rad", q.min_past_exit_rad, Between(0.0, 1.5), "cut short where the driver would touch the tissue, not before this past the exit (rad)");
    vis.Real("planning.path.past_exit_backoff_rad", q.past_exit_backoff_rad, Between(0.0, 1.0), "and this much before the touch (rad)");
    vis.Real("planning.path.end_clearance_m", q.end_clearance_m, kNonNegative, "the last pose keeps all but the needle this far from the obstacles (m)");
    vis.Real("planning.path.regrasp_max_m", q.regrasp_max_m, Between(0.0, 5e-3), "where the driver would reach the tissue before the tip is out: the grasp moved back along the needle by at most this (m; 0: never)");
    vis.Real("planning.path.regrasp_tail_margin_m", q.regrasp_tail_margin_m, Between(0.0, 5e-3), "the grasp after a regrasp at least this far from the needle's tail end (m)");
    vis.Real("planning.path.angular_speed_rad_s", q.angular_speed_rad_s, Between(1e-3, 5.0), "the needle's speed about the centre (rad/s)");
  }
  {
    WoundAnalysisOptions& w = s.wound_analysis;
    std::string search = w.search == LayerSearch::kAmal ? "amal" : "shortest_path";
    vis.Choice("wound_analysis.search", search, {"amal", "shortest_path"}, "the top layer's graph search: AMAL (the paper's) or the plain shortest path");
    w.search = search == "amal" ? LayerSearch::kAmal : LayerSearch::kShortestPath;
    vis.Real("wound_analysis.amal_exponent", w.amal_exponent, Between(1.0, 10.0), "AMAL's exponent x");
    f.Int("wound_analysis.graph_step_ascans", w.graph_step_ascans, 1, 64, "graph node spacing (A-scans)");
    f.Int("wound_analysis.graph_step_depth", w.graph_step_depth, 1, 64, "and depth pixels");
    vis.Real("wound_analysis.image_blur_sigma_px", w.image_blur_sigma_px, Between(0.0, 100.0), "Gaussian blur before the gradient (px)");
    vis.Real("wound_analysis.min_edge_weight", w.min_edge_weight, kPositive, "w_min, the smallest edge weight");
    vis.Real("wound_analysis.step_window_depth_m", w.step_window_depth_m, kPositive, "the step-edge windows: depth (m)");
    vis.Real("wound_analysis.step_window_lateral_m", w.step_window_lateral_m, kPositive, "and across the A-scans (m)");
    f.Int("wound_analysis.peak_search_px", w.peak_search_px, 0, 1000, "the surface: the first peak this close below the steepest rise (px)");
    vis.Real("wound_analysis.gradient_saturation", w.gradient_saturation, Between(1e-6, 1.0), "g = min(1, |∇| / (this × the largest |∇|))");
    vis.Real("wound_analysis.level_band_m", w.level_band_m, kPositive, "levelling: farther below the level line is wound (m)");
    vis.Real("wound_analysis.smooth_sigma_px", w.smooth_sigma_px, Between(0.0, 1000.0), "the layer's 1-D Gaussian (A-scan samples)");
    vis.Real("wound_analysis.start_threshold", w.start_threshold, Between(-1000.0, 0.0), "the wound's start: gradient below this (µm of height per A-scan)");
    vis.Real("wound_analysis.end_threshold", w.end_threshold, Between(0.0, 1000.0), "its end: gradient above this (µm per A-scan)");
    vis.Flag("wound_analysis.refine_rims", w.refine_rims, "refine the rims on the wall's line (off: the threshold points)");
    vis.Real("wound_analysis.rim_drop_m", w.rim_drop_m, kPositive, "the wall begins where the layer is this far below the level (m)");
    vis.Real("wound_analysis.rim_fit_depth_m", w.rim_fit_depth_m, kPositive, "and its line is fitted over this much depth (m)");
    vis.Real("wound_analysis.deep_sigma_px", w.deep_sigma_px, Between(0.0, 1000.0), "the layer's smoothing for the deepest point (px)");
    vis.Real("wound_analysis.min_wound_depth_m", w.min_wound_depth_m, kNonNegative, "shallower: no wound in the B-scan (m)");
  }

  vis.Flag("errors.grasp", s.errors.grasp, "needle grasp error on (X_EN drawn from grasp.error)");
  vis.Flag("errors.repeatability", s.errors.repeatability, "robot repeatability error on");
  vis.Flag("errors.tissue_deformation", s.errors.tissue_deformation, "tissue deforms under the needle (off: rigid)");
  vis.Flag("errors.servo_tracking", s.errors.servo_tracking,
           "the arm follows its path late and filtered (robot.servo; off: the servo tracks the path itself)");
  vis.Flag("errors.robot_accuracy", s.errors.robot_accuracy,
           "the true arm's kinematic parameters off the URDF's (robot.accuracy; the pipeline believes the URDF)");
  vis.Flag("errors.needle_manufacture", s.errors.needle_manufacture,
           "the true needle's radius and length off the model's (needle_manufacture; the pipeline believes the model)");
  vis.Flag("errors.needle_load", s.errors.needle_load,
           "the needle bends under the tissue's load and turns between the jaws beyond their grip (needle_load)");
  vis.Flag("errors.tissue_settling", s.errors.tissue_settling,
           "the tissue block settles between the wound scan and the insertion (tissue.settling)");
  vis.Flag("errors.wound_variation", s.errors.wound_variation,
           "the wound's centre line and width vary along it (wound.variation)");
  vis.Flag("errors.group_index", s.errors.group_index,
           "the tissue's true group index drawn within materials.group_index_error of its material's (the grader believes grading.group_index)");
  vis.Flag("errors.scanner_geometry", s.errors.scanner_geometry,
           "the scan is a fan about oct.optics.fan_pivot_m and the galvanometers miss their raster by oct.galvo (the pipeline believes a telecentric raster)");

  {
    CalibrationSettings& c = s.calibration;
    const Range mm{0.0, 0.02, false};  // clearances and margins: 0 to 20 mm
    vis.Flag("calibration.enabled", c.enabled,
             "calibrate (off: the procedure goes on with the nominal grasp and the scanner's nominal place, as an uncalibrated robot would)");
    f.Int("calibration.views", c.views, 3, 100, "m: desired needle poses scanned after the rough calibration");
    vis.Real("calibration.rough_turn_rad", c.rough_turn_rad, Between(0.09, 0.5),
             "the rough calibration's two small moves turn the needle this much (rad)");
    vis.Real("calibration.rough_shift_m", c.rough_shift_m, mm, "and shift it this far (m)");
    f.Vec3("calibration.view_rpy_rad", c.view_rpy_rad, Between(-3.2, 3.2),
           "every view's orientation: the nominal one turned by this roll, pitch, yaw in O (rad)");
    vis.Real("calibration.view_spread_rad", c.view_spread_rad, Between(0.0, 1.0),
             "the desired poses' orientations: up to this far from the view orientation (rad)");
    f.Int("calibration.view_candidates", c.view_candidates, 1, 1000,
          "orientations drawn per desired pose; the one that spreads the views' turns most is tried first");
    vis.Real("calibration.min_tip_angle_rad", c.min_tip_angle_rad, Between(0.0, 1.6), "the tip's axis at least this far from the beam (rad)");
    vis.Real("calibration.fov_margin_m", c.fov_margin_m, mm, "the tip this far inside the volume's lateral edges (m)");
    vis.Real("calibration.top_margin_m", c.top_margin_m, mm, "the needle's highest point this far below zero delay (m)");
    vis.Real("calibration.bottom_margin_m", c.bottom_margin_m, mm, "its lowest this far above the volume's bottom (m)");
    f.Int("calibration.max_attempts", c.max_attempts, 1, 100000, "desired poses drawn before giving up");
    vis.Real("calibration.speed_fraction", c.speed_fraction, Between(0.01, 1.0), "moves at this fraction of the joint speed limits");
    vis.Real("calibration.needle_clearance_m", c.needle_clearance_m, mm, "needle–obstacle clearance of every planned pose and move (m)");
    vis.Real("calibration.head_clearance_m", c.head_clearance_m, mm,
             "more clearance between the arm and the scanner's head for the desired views' poses and moves (m)");
    vis.Real("calibration.grasp_tilt_uncertainty_rad", c.grasp_tilt_uncertainty_rad, Between(0.0, 0.5),
             "until the first view has shown the grasp, poses and moves are checked with the needle tilted this far either way in the jaws (rad)");
    vis.Real("calibration.grasp_arc_uncertainty_m", c.grasp_arc_uncertainty_m, Between(0.0, 5e-3),
             "and grasped this far either way along its arc (m)");
    vis.Real("calibration.centre_clearance_m", c.centre_clearance_m, mm,
             "a centre or rough view clearing everything by this is taken at once (m)");
    vis.Real("calibration.cut_off_depth_m", c.cut_off_depth_m, mm,
             "the centre view's needle is cut off where it reaches this near the segmentation's minimum depth (m)");
    vis.Real("calibration.lower_step_m", c.lower_step_m, mm, "and the next centre view is lowered by this (m)");
    vis.Real("calibration.region_margin_m", c.region_margin_m, mm,
             "once a view has shown the grasp, each view scans the needle's predicted footprint grown by this (m; 0: the whole volume)");
    vis.Real("calibration.region_margin_min_m", c.region_margin_min_m, mm,
             "once a desired view has been registered, the margin shrinks with the prediction's error, to no less than this (m)");
    vis.Real("calibration.region_error_factor", c.region_error_factor, Between(1.0, 100.0),
             "the margin: this times the larger of the last two desired views' prediction errors");
    vis.Real("calibration.region_line_edge_fraction", c.region_line_edge_fraction, Between(0.0, 1.0),
             "in a region, a saturation line reaches within this fraction of the region's margin of its ends (0: regions grown by the segmentation's line_edge_margin_m)");
    vis.Real("calibration.first_jog_step_m", c.first_jog_step_m, Between(0.0, 1e-3),
             "the first jog scans the whole volume with A-scans and B-scans this far apart, no closer than the volume's (m; 0: the volume's sampling)");
    SegmentationOptions& g = c.segmentation;
    f.Int("calibration.segmentation.mip_threshold", g.mip_threshold, 0, 255, "8-bit MIP level of needle metal");
    f.Int("calibration.segmentation.voxel_threshold", g.voxel_threshold, 0, 255, "8-bit level of a surface voxel under the component");
    vis.Real("calibration.segmentation.driver_min_width_m", g.driver_min_width_m, kPositive, "MIP regions wider than this are the driver (m)");
    vis.Real("calibration.segmentation.driver_margin_m", g.driver_margin_m, kNonNegative, "removed with this margin (m)");
    vis.Real("calibration.segmentation.min_component_area_m2", g.min_component_area_m2, kNonNegative, "a smaller component: no needle in the volume (m²)");
    vis.Real("calibration.segmentation.line_min_length_m", g.line_min_length_m, kPositive, "saturation lines along a B-scan: at least this long (m)");
    vis.Real("calibration.segmentation.line_edge_margin_m", g.line_edge_margin_m, kNonNegative, "and ending within this of the B-scan's edge (m)");
    vis.Real("calibration.segmentation.saturated_ascan_depth_m", g.saturated_ascan_depth_m, kPositive, "A-scans with more bright voxels than this depth are clipped (m)");
    vis.Real("calibration.segmentation.min_depth_m", g.min_depth_m, kNonNegative, "voxels this close to zero delay are dropped (m)");
    vis.Real("calibration.segmentation.leaf_m", g.leaf_m, kNonNegative, "voxel-grid downsampling of the cloud (m; 0: none)");
    f.Int("calibration.segmentation.outlier_neighbours", g.outlier_neighbours, 1, 1000, "statistical outlier removal: k");
    vis.Real("calibration.segmentation.outlier_stddev", g.outlier_stddev, kPositive, "and the multiple of σ beyond which a point goes");
    vis.Real("calibration.segmentation.isolated_radius_m", g.isolated_radius_m, kPositive, "then points with too few neighbours within this go (m)");
    f.Int("calibration.segmentation.isolated_min_neighbours", g.isolated_min_neighbours, 0, 100000, "too few: fewer than this");
    IcpOptions& i = c.icp;
    vis.Real("calibration.icp.coarse_correspondence_m", i.coarse_correspondence_m, kPositive, "ICP's first correspondence distance (m)");
    vis.Real("calibration.icp.fine_correspondence_m", i.fine_correspondence_m, kPositive, "shrinking to this (m)");
    f.Int("calibration.icp.max_iterations", i.max_iterations, 1, 100000, "ICP iterations per stage");
    vis.Real("calibration.icp.tip_region_m", i.tip_region_m, kPositive, "observed points this close to the fitted tip apex are the tip's (m)");
    vis.Real("calibration.icp.tip_weight", i.tip_weight, kNonNegative, "and count this many times in the second pass (0: no second pass)");
    f.Int("calibration.icp.max_points", i.max_points, 10, 10000000, "larger clouds are thinned evenly to this");
    f.Int("calibration.icp.min_points", i.min_points, 3, 10000000, "fewer points: refused");
    f.Int("calibration.icp.min_tip_points", i.min_tip_points, 0, 10000000, "fewer tip points: refused");
    vis.Real("calibration.icp.tip_settle_m", i.tip_settle_m, kPositive, "converged: ten more iterations move the fitted tip less than this (m)");
    vis.Real("calibration.icp.inlier_distance_m", i.inlier_distance_m, kPositive, "for the inlier RMS and fraction (m)");
    vis.Real("calibration.icp.max_inlier_rms_m", i.max_inlier_rms_m, kPositive, "a fit with a larger inlier RMS is refused (m)");
    vis.Real("calibration.icp.min_inlier_fraction", i.min_inlier_fraction, Between(0.0, 1.0), "or with a smaller inlier fraction");
    CalibrationOptions& o = c.solver;
    f.Int("calibration.solver.max_iterations", o.max_iterations, 1, 100000, "the solver's iterations");
    vis.Real("calibration.solver.rotation_length_m", o.rotation_length_m, kPositive, "a rotation error of 1 rad weighs as much as this translation error (m)");
    vis.Real("calibration.solver.robust_scale_m", o.robust_scale_m, kNonNegative, "Huber loss beyond this residual (m; 0: least squares)");
  }

  vis.Real("collision.padding_m", s.collision.padding_m, Between(0.0, 0.05), "clearance demanded between all bodies (m)");
  vis.Real("collision.arm_padding_m", s.collision.arm_padding_m, Between(0.0, 0.05),
           "more clearance the planner keeps between the arm's links (the driver's, not the needle) and the obstacles: "
           "the arm's absolute accuracy (m; the simulated world's own check keeps none)");
  vis.Real("collision.path_resolution_m", s.collision.path_resolution_m, Between(1e-6, 0.01),
           "largest motion of any point between checked path samples (m)");
  vis.Flag("collision.allow_needle_in_tissue", s.collision.allow_needle_in_tissue,
           "let the needle (only) enter the tissue block, as during a stitch");

  f.Int("ik.max_iterations", s.ik.max_iterations, 1, 10000, "iterations per IK attempt");
  f.Int("ik.max_restarts", s.ik.max_restarts, 0, 1000, "extra IK attempts from perturbed seeds");
  vis.Real("ik.position_tolerance_m", s.ik.position_tolerance_m, Between(1e-15, 1e-3), "IK position tolerance (m)");
  vis.Real("ik.rotation_tolerance_rad", s.ik.rotation_tolerance_rad, Between(1e-15, 1e-2), "IK rotation tolerance (rad)");
  vis.Real("ik.rotation_weight_m", s.ik.rotation_weight_m, kPositive, "length that weighs 1 rad of IK error (m)");
  vis.Real("ik.restart_spread_rad", s.ik.restart_spread_rad, Between(0.0, 3.2), "seed perturbation on IK restart (rad)");
  f.Unsigned("ik.restart_seed", s.ik.restart_seed, "random seed of the IK restarts");
  vis.Flag("ik.wrist_flip", s.ik.wrist_flip, "restarts also try the flipped spherical wrist (q4 ± π, −q5, q6 ± π)");
  vis.Real("ik.joint_margin_rad", s.ik.joint_margin_rad, Between(0.0, 0.5),
           "IK solutions this far inside the joint limits (rad; at least hil.safety.joint_margin_rad for the bench)");

  {
    Scenario::Hil& h = s.hil;
    vis.Choice("hil.world", h.world, {"none", "simulated"},
               "backend hil: none, the real bench; simulated, the bench's software (EGM over UDP to a fake controller, the digitizer path) on the simulated world");
    vis.Flag("hil.yes", h.yes, "the operator's steps answered yes without asking (unattended runs against fakes; --yes)");
    vis.Text("hil.egm.host", h.egm.host, "the EGM link listens on this IPv4 address (0.0.0.0: every interface)");
    f.Int("hil.egm.port", h.egm.port, 1, 65535, "and this UDP port (the controller's EGM sensor's port)");
    vis.Real("hil.egm.connect_timeout_s", h.egm.connect_timeout_s, Between(0.01, 600.0),
             "a motion waits this long for the controller's first message (s)");
    vis.Real("hil.egm.start_tolerance_rad", h.egm.start_tolerance_rad, Between(1e-6, 0.5),
             "a motion's first knot this close to the measured joints (rad)");
    vis.Real("hil.egm.rest_speed_rad_s", h.egm.rest_speed_rad_s, Between(1e-7, 1.0),
             "a motion ends when, after its last setpoint, every joint is measured slower than this (rad/s) …");
    vis.Real("hil.egm.settle_s", h.egm.settle_s, Between(0.0, 10.0), "… for this long, on the controller's clock (s)");
    vis.Real("hil.egm.settle_timeout_s", h.egm.settle_timeout_s, Between(0.01, 60.0),
             "and it must within this after the last setpoint (s; else the motion faults)");
    f.Int("hil.egm.realtime_priority", h.egm.realtime_priority, 0, 99,
          "the link's thread under SCHED_FIFO at this priority where allowed (0: the ordinary scheduler)");
    vis.Choice("hil.egm.fake", h.egm.fake, {"thread", "process", "external"},
               "hil.world simulated: the fake controller on a thread of the trial (thread), as a child process `octsuture fake-egm` (process), or one the operator starts (external)");
    f.Int("hil.egm.world_port", h.egm.world_port, 0, 65535,
          "hil.egm.fake process or external: the world's arm is served to the fake controller on this loopback TCP port (0: a free one)");
    f.Int("hil.egm.fake_latency_cycles", h.egm.fake_latency_cycles, 0, 250,
          "hil.world simulated: the fake controller's command latency (cycles; the world's servo adds robot.servo where errors.servo_tracking is on)");
    vis.Real("hil.egm.fake_filter_s", h.egm.fake_filter_s, Between(0.0, 1.0), "and its low-pass time constant (s)");
    vis.Real("hil.safety.joint_margin_rad", h.safety.joint_margin_rad, Between(0.0, 0.5),
             "commands this far inside the URDF's joint limits (rad)");
    vis.Real("hil.safety.speed_fraction", h.safety.speed_fraction, Between(0.001, 1.0), "of the URDF's joint speed limits");
    vis.Real("hil.safety.max_accel_rad_s2", h.safety.max_accel_rad_s2, Between(0.01, 1e4),
             "any joint's change of speed per second; motions ramp from and to rest at it (rad/s²)");
    vis.Real("hil.safety.max_tracking_error_rad", h.safety.max_tracking_error_rad, Between(1e-5, 1.0),
             "measured this far from the recent commands: hold and stop (rad)");
    f.Int("hil.safety.tracking_lag_cycles", h.safety.tracking_lag_cycles, 0, 250, "the recent commands: this many cycles (the servo's lag)");
    vis.Real("hil.safety.watchdog_s", h.safety.watchdog_s, Between(0.005, 60.0),
             "no valid controller message for this long during a motion: hold and stop (s)");
    f.Vec3("hil.safety.tip_box_half_m", h.safety.tip_box_half_m, Between(1e-3, 2.0),
           "the needle tip's workspace: a box this half-size (W axes) about the scanner's nominal origin (m)");
    vis.Choice("hil.digitizer.board", h.digitizer.board, {"alazar", "replay", "simulated"},
               "alazar: an AlazarTech board (ATS-SDK); replay: a recording (hil.digitizer.replay); simulated: the simulated scanner's spectra (hil.world simulated)");
    f.Int("hil.digitizer.system_id", h.digitizer.system_id, 1, 64, "the AlazarTech board's system");
    f.Int("hil.digitizer.board_id", h.digitizer.board_id, 1, 64, "and board");
    f.Int("hil.digitizer.trigger_level", h.digitizer.trigger_level, 0, 255, "its external trigger's level (128: 0 V)");
    vis.Real("hil.digitizer.buffer_timeout_s", h.digitizer.buffer_timeout_s, Between(0.001, 600.0),
             "a B-scan's buffer not filled in this long: the scan is refused (s)");
    f.Int("hil.digitizer.posted_buffers", h.digitizer.posted_buffers, 2, 64, "buffers kept posted to the board");
    vis.Text("hil.digitizer.replay", h.digitizer.replay, "the board replay's recording (.octraw; relative: from the project root; none: no recording)");
    vis.Real("hil.galvo.margin_m", h.galvo_margin_m, Between(0.0, 0.05),
             "the galvanometers reach the volume's field (oct.field_of_view_m, from 0 in x_O and z_O) and this much beyond each side (m)");
  }
}

// ---- reading

// dotted path lookup without creating nodes
YAML::Node Find(const YAML::Node& root, const std::string& key) {
  YAML::Node n;
  n.reset(root);  // Node's operator= writes through to the tree; reset() rebinds
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!n.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& cn = n;
    YAML::Node child = cn[part];
    if (!child.IsDefined()) return child;
    n.reset(child);
    if (dot == std::string::npos) return n;
    start = dot + 1;
  }
}

struct Reader : Visitor {
  const YAML::Node& root;
  std::string file;
  std::map<std::string, std::string> override_origin;  // key → "--set key=value"

  Reader(const YAML::Node& r, std::string f, std::map<std::string, std::string> o)
      : root(r), file(std::move(f)), override_origin(std::move(o)) {}

  [[noreturn]] void Fail(const std::string& key, const YAML::Node& n, const std::string& what) const {
    auto it = override_origin.find(key);
    const std::string where = it != override_origin.end() ? it->second : Where(file, n.Mark());
    throw std::runtime_error(where + ": key '" + key + "': " + what);
  }
  double Number(const std::string& key, const YAML::Node& n, const std::string& expected) const {
    if (!n.IsScalar()) Fail(key, n, "expected " + expected + ", got " + Shown(n));
    const std::string& t = n.Scalar();
    double x;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), x);
    if (ec != std::errc() || ptr != t.data() + t.size()) Fail(key, n, "expected " + expected + ", got " + Shown(n));
    return x;
  }
  void Text(const std::string& key, std::string& v, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    if (!n.IsScalar()) Fail(key, n, "expected a string, got " + Shown(n));
    if (n.Scalar().empty()) Fail(key, n, "must not be empty");
    v = n.Scalar();
  }
  void Choice(const std::string& key, std::string& v, const std::vector<std::string>& choices, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    std::string all;
    for (const auto& c : choices) all += (all.empty() ? "" : ", ") + c;
    if (!n.IsScalar()) Fail(key, n, "expected one of " + all + ", got " + Shown(n));
    if (std::find(choices.begin(), choices.end(), n.Scalar()) == choices.end())
      Fail(key, n, "expected one of " + all + ", got " + Shown(n));
    v = n.Scalar();
  }
  void Flag(const std::string& key, bool& v, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    if (!n.IsScalar() || (n.Scalar() != "true" && n.Scalar() != "false"))
      Fail(key, n, "expected true or false, got " + Shown(n));
    v = n.Scalar() == "true";
  }
  long long WholeNumber(const std::string& key, const YAML::Node& n, long long lo, long long hi) const {
    const std::string range = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!n.IsScalar()) Fail(key, n, "expected " + range + ", got " + Shown(n));
    const std::string& t = n.Scalar();
    long long x;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), x);
    if (ec != std::errc() || ptr != t.data() + t.size()) Fail(key, n, "expected " + range + ", got " + Shown(n));
    if (x < lo || x > hi) Fail(key, n, "out of range: " + t + " is not " + range);
    return x;
  }
  void Integer(const std::string& key, long long& v, long long lo, long long hi, const char*) override {
    const YAML::Node n = Find(root, key);
    if (n.IsDefined()) v = WholeNumber(key, n, lo, hi);
  }
  void IntVector(const std::string& key, long long* v, int size, long long lo, long long hi, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    if (!n.IsSequence() || static_cast<int>(n.size()) != size)
      Fail(key, n, "expected a list of " + std::to_string(size) + " integers, got " + Shown(n));
    for (int i = 0; i < size; ++i) v[i] = WholeNumber(key, n[i], lo, hi);
  }
  void Real(const std::string& key, double& v, const Range& r, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    const double x = Number(key, n, "a number");
    if (!r.Holds(x)) Fail(key, n, "out of range: " + n.Scalar() + " is not " + r.Describe());
    v = x;
  }
  void Vector(const std::string& key, double* v, int size, const Range& r, const char*) override {
    const YAML::Node n = Find(root, key);
    if (!n.IsDefined()) return;
    const std::string expected = "a list of " + std::to_string(size) + " numbers";
    if (!n.IsSequence() || static_cast<int>(n.size()) != size) Fail(key, n, "expected " + expected + ", got " + Shown(n) +
                                                                     (n.IsSequence() ? " of " + std::to_string(n.size()) : ""));
    for (int i = 0; i < size; ++i) {
      const double x = Number(key, n[i], expected);
      if (!r.Holds(x)) Fail(key, n[i], "out of range: element " + std::to_string(i) + " = " + n[i].Scalar() + " is not " + r.Describe());
      v[i] = x;
    }
  }
};

struct KeyLister : Visitor {
  std::vector<std::pair<std::string, std::string>> keys;
  void Text(const std::string& k, std::string&, const char* d) override { keys.emplace_back(k, d); }
  void Choice(const std::string& k, std::string&, const std::vector<std::string>&, const char* d) override { keys.emplace_back(k, d); }
  void Flag(const std::string& k, bool&, const char* d) override { keys.emplace_back(k, d); }
  void Integer(const std::string& k, long long&, long long, long long, const char* d) override { keys.emplace_back(k, d); }
  void Real(const std::string& k, double&, const Range&, const char* d) override { keys.emplace_back(k, d); }
  void Vector(const std::string& k, double*, int, const Range&, const char* d) override { keys.emplace_back(k, d); }
  void IntVector(const std::string& k, long long*, int, long long, long long, const char* d) override { keys.emplace_back(k, d); }
};

void CheckKeys(const YAML::Node& node, const std::string& prefix, const std::set<std::string>& leaves,
               const std::set<std::string>& branches, const std::string& file,
               const std::map<std::string, std::string>& override_origin) {
  if (!node.IsMap()) {
    throw std::runtime_error(Where(file, node.Mark()) + ": " +
                             (prefix.empty() ? std::string("the scenario must be a map of keys")
                                             : "key '" + prefix + "': expected a map of keys, got " + Shown(node)));
  }
  std::map<std::string, YAML::Mark> seen;  // this map's keys, where each first stood
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      throw std::runtime_error(Where(file, kv.first.Mark()) + ": a key must be a plain name, got " + Shown(kv.first));
    const std::string name = kv.first.as<std::string>();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    // a dotted name would pass as a leaf's path but never be applied (the
    // values are read through the nested maps; --set nests its path)
    if (name.find('.') != std::string::npos)
      throw std::runtime_error(Where(file, kv.first.Mark()) + ": key '" + Cut(name) +
                               "': a key in a file may not contain '.'; nest it (a: {b: value}), or use --set " +
                               Cut(name) + "=value");
    // yaml-cpp keeps both and reads the first
    const auto [first, fresh] = seen.emplace(name, kv.first.Mark());
    if (!fresh)
      throw std::runtime_error(Where(file, kv.first.Mark()) + ": key '" + Cut(key) +
                               "' appears twice (first at line " + std::to_string(first->second.line + 1) + ")");
    if (leaves.count(key)) continue;
    if (branches.count(key)) {
      CheckKeys(kv.second, key, leaves, branches, file, override_origin);
      continue;
    }
    auto it = override_origin.find(key);
    const std::string where = it != override_origin.end() ? it->second : Where(file, kv.first.Mark());
    std::set<std::string> all = leaves;
    all.insert(branches.begin(), branches.end());
    throw std::runtime_error(where + ": unknown key '" + Cut(key) + "'" + Suggest(key, all));
  }
}

void SetPath(YAML::Node root, const std::string& key, const YAML::Node& value, const std::string& origin) {
  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    const size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  // walk with reset() so that assignment rebinds, never overwrites a parent
  YAML::Node n;
  n.reset(root);
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    if (n.IsDefined() && !n.IsNull() && !n.IsMap())
      throw std::runtime_error(origin + ": '" + key + "' goes through '" + parts[i] + "', which is not a map");
    YAML::Node child = n[parts[i]];
    if (!child.IsDefined() || child.IsNull()) {
      n[parts[i]] = YAML::Node(YAML::NodeType::Map);
      child = n[parts[i]];
    }
    n.reset(child);
  }
  n[parts.back()] = value;
}

// origin: key → "--set key=value" for the keys set on the command line
void Validate(const Scenario& s, const std::string& file, const std::map<std::string, std::string>& origin) {
  auto fail = [&](const std::string& key, const std::string& what) {
    const auto it = origin.find(key);
    throw std::runtime_error((it != origin.end() ? it->second : file) + ": key '" + key + "': " + what);
  };
  if (s.hil.digitizer.board == "simulated" && s.hil.world != "simulated")
    fail("hil.digitizer.board", "'simulated' is the board fed by the simulated scanner: it needs hil.world: simulated");
  if (s.hil.digitizer.board == "replay" && s.hil.digitizer.replay == "none")
    fail("hil.digitizer.replay", "the board 'replay' plays a recording: name its .octraw here");
  if (s.backend == "hil" && s.ik.joint_margin_rad < s.hil.safety.joint_margin_rad)
    fail("ik.joint_margin_rad", "the planner's margin (" + std::to_string(s.ik.joint_margin_rad) +
                                    " rad) is less than the bench's supervisor refuses within (hil.safety.joint_margin_rad, " +
                                    std::to_string(s.hil.safety.joint_margin_rad) + " rad): planned poses would be refused");
  // the name is a folder's name under results/: it may not leave it
  if (s.name.empty() || s.name.size() > 64 || s.name[0] == '.' ||
      s.name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._-") != std::string::npos)
    fail("name", Quoted(s.name.substr(0, 64)) + ": 1 to 64 letters, digits, '.', '_' or '-', not starting with '.' "
                 "(it names a folder under results/)");
  std::string why;
  if (!s.needle.IsValid(&why)) fail(why.substr(0, why.find(' ')), why);
  const double body = s.needle.body_length_m();
  if (s.grasp.nominal.arc_position_m > body)
    fail("grasp.arc_position_m", "the grasped point must lie on the body (at most needle.arc_length_m − needle.tip_length_m = " +
                                     std::to_string(body) + " m)");
  if (s.grasp.nominal.arc_position_m - s.grasp.error.arc_position_m < 0.0 ||
      s.grasp.nominal.arc_position_m + s.grasp.error.arc_position_m > body)
    fail("grasp.error.arc_position_m", "grasp.arc_position_m ± this error must stay on the needle's body [0, " +
                                           std::to_string(body) + "] m");
  if (!(s.needle_cloud_spacing_m < s.needle.width_m)) fail("needle.cloud_spacing_m", "must be smaller than needle.width_m");
  if (!s.ik.IsValid(&why)) fail(why.substr(0, why.find(' ')), why);
  const double block_x = s.scene.tissue_block.size_m.x(), block_z = s.scene.tissue_block.size_m.z();
  if (!(s.wound.depth_m < 0.9 * block_z))
    fail("wound.depth_m", "the wound must be shallower than 90 % of the tissue block's thickness (scene.tissue_block.size_m[2])");
  if (!(std::abs(s.wound.offset_m) + 0.5 * s.wound.width_m < 0.5 * block_x - 1e-3))
    fail("wound.width_m", "the wound (with wound.offset_m) must stay 1 mm inside the tissue block's sides");
  if (!(s.tissue.mesh.fine_spacing_m <= s.tissue.mesh.coarse_spacing_m))
    fail("tissue.mesh.fine_spacing_m", "must not exceed tissue.mesh.coarse_spacing_m");
  if (!(s.oct.sweep.k_samples >= 2 * (s.oct.samples.y() + s.oct.processing.crop_start)))
    fail("oct.sweep.k_samples", "must be at least twice oct.samples[1] + oct.processing.crop_start (the positive depth bins)");
  if (!FftFriendlyLength(s.oct.sweep.k_samples))
    fail("oct.sweep.k_samples", "must have no prime factor above 7 (2^a 3^b 5^c 7^d; others are planned for minutes)");
  if (!(s.oct.processing.db_max > s.oct.processing.db_min))
    fail("oct.processing.db_max", "must exceed oct.processing.db_min");
  if (s.tissue.material == "porcine_skin" &&
      !(s.materials.porcine_skin.epidermis_thickness_m < 0.5 * s.wound.depth_m))
    fail("materials.porcine_skin.epidermis_thickness_m", "must be under half the wound depth");
}

Scenario Load(const std::string& path, const std::vector<Override>& overrides, const std::vector<std::string>& origins) {
  const std::string file = path.empty() ? "(defaults)" : path;
  // (a scenario file is a few kilobytes; this bounds what the YAML parser is given)
  constexpr std::uintmax_t kMaxScenarioBytes = 1u << 20;
  YAML::Node root = path.empty() ? YAML::Node(YAML::NodeType::Map)
                                 : yaml_file::ReadOneDocument(path, "scenario file", "a scenario", kMaxScenarioBytes);

  Scenario s;
  KeyLister lister;
  VisitScenario(s, lister);
  std::set<std::string> leaves, branches;
  for (const auto& [k, d] : lister.keys) {
    leaves.insert(k);
    for (size_t dot = k.find('.'); dot != std::string::npos; dot = k.find('.', dot + 1)) branches.insert(k.substr(0, dot));
  }
  if (!root.IsMap()) throw std::runtime_error(Where(file, root.Mark()) + ": the scenario must be a map of keys");
  CheckKeys(root, "", leaves, branches, file, {});

  std::map<std::string, std::string> origin;
  for (size_t i = 0; i < overrides.size(); ++i) {
    const auto& [key, value] = overrides[i];
    const std::string where = i < origins.size() ? origins[i] : "--set " + key + "=" + value;
    if (!leaves.count(key)) throw std::runtime_error(where + ": unknown key '" + Cut(key) + "'" + Suggest(key, leaves));
    YAML::Node v;
    try {
      v = YAML::Load(value);
    } catch (const YAML::ParserException& e) {
      throw std::runtime_error(where + ": malformed value: " + e.msg);
    }
    SetPath(root, key, v, where);
    origin[key] = where;
  }

  Reader reader(root, file, origin);
  VisitScenario(s, reader);
  Validate(s, file, origin);
  return s;
}

// ---- writing

struct Writer : Visitor {
  YAML::Node root{YAML::NodeType::Map};
  void Put(const std::string& key, const YAML::Node& value) { SetPath(root, key, value, "(writer)"); }
  void Text(const std::string& k, std::string& v, const char*) override { Put(k, YAML::Node(v)); }
  void Choice(const std::string& k, std::string& v, const std::vector<std::string>&, const char*) override { Put(k, YAML::Node(v)); }
  void Flag(const std::string& k, bool& v, const char*) override { Put(k, YAML::Node(v ? "true" : "false")); }
  void Integer(const std::string& k, long long& v, long long, long long, const char*) override {
    Put(k, YAML::Node(std::to_string(v)));
  }
  void Real(const std::string& k, double& v, const Range&, const char*) override { Put(k, YAML::Node(FormatNumber(v))); }
  void Vector(const std::string& k, double* v, int n, const Range&, const char*) override {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (int i = 0; i < n; ++i) seq.push_back(FormatNumber(v[i]));
    seq.SetStyle(YAML::EmitterStyle::Flow);
    Put(k, seq);
  }
  void IntVector(const std::string& k, long long* v, int n, long long, long long, const char*) override {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (int i = 0; i < n; ++i) seq.push_back(std::to_string(v[i]));
    seq.SetStyle(YAML::EmitterStyle::Flow);
    Put(k, seq);
  }
};

}  // namespace

namespace {
// the added sources' switches, by name (AddedErrorSources, ExactBench)
const std::vector<std::pair<std::string, bool Scenario::Errors::*>>& AddedSourceSwitches() {
  using E = Scenario::Errors;
  static const std::vector<std::pair<std::string, bool E::*>> switches = {
      {"robot_accuracy", &E::robot_accuracy},         {"servo_tracking", &E::servo_tracking},
      {"scanner_geometry", &E::scanner_geometry},     {"group_index", &E::group_index},
      {"needle_manufacture", &E::needle_manufacture}, {"needle_load", &E::needle_load},
      {"tissue_settling", &E::tissue_settling},       {"wound_variation", &E::wound_variation}};
  return switches;
}
}  // namespace

const std::vector<std::string>& AddedErrorSources() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, member] : AddedSourceSwitches()) n.push_back(name);
    return n;
  }();
  return names;
}

Scenario ExactBench(Scenario s) {
  for (const auto& [name, member] : AddedSourceSwitches()) s.errors.*member = false;
  return s;
}

Override ParseOverride(const std::string& kv) {
  const size_t eq = kv.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::runtime_error("--set " + kv + ": expected key=value, for example --set seed=7");
  return {kv.substr(0, eq), kv.substr(eq + 1)};
}

Scenario LoadScenario(const std::string& path, const std::vector<Override>& overrides) {
  return Load(path, overrides, {});
}

Scenario LoadScenario(const std::string& path, const std::vector<Override>& overrides,
                      const std::vector<std::string>& origins) {
  return Load(path, overrides, origins);
}

std::string ScenarioToYaml(const Scenario& s_in, const std::string& header) {
  Scenario s = s_in;
  Writer w;
  VisitScenario(s, w);
  YAML::Emitter out;
  if (!header.empty()) {
    std::istringstream lines(header);
    std::string line;
    while (std::getline(lines, line)) out << YAML::Comment(line) << YAML::Newline;
  }
  out << w.root;
  return std::string(out.c_str()) + "\n";
}

void WriteScenario(const Scenario& s, const std::string& path, const std::string& header) {
  OutputFile file(path);
  std::ostream& f = file.stream();
  f << ScenarioToYaml(s, header);
  file.Commit();
}

std::vector<std::pair<std::string, std::string>> ScenarioKeys() {
  Scenario s;
  KeyLister l;
  VisitScenario(s, l);
  return l.keys;
}

}  // namespace octsuture
