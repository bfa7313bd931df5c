// The calibration procedure: rough views, desired poses, moves, scans,
// segmentation, registration and the solves.
#include "octsuture/calibration/calibration_procedure.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "octsuture/kinematics/ik.h"

namespace octsuture {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// adds the seconds from its construction to its end of scope to `total`
struct AddElapsed {
  double& total;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  ~AddElapsed() { total += Seconds(t0); }
};

double Halton(int i, int base) {
  double f = 1.0, r = 0.0;
  for (; i > 0; i /= base) f /= base, r += f * (i % base);
  return r;
}

// The needle's vertical extent in O under rotation R (y of its surface's
// highest and lowest points relative to N's origin).
void VerticalExtent(const NeedleGeometry& g, const Eigen::Matrix3d& R, double* top, double* bottom) {
  *top = INFINITY, *bottom = -INFINITY;
  const double a = 0.5 * g.width_m;
  for (double u = 0.0; u <= g.body_length_m() + 1e-12; u += 0.1e-3) {
    const double y = (R * g.BodyPoint(u)).y();
    *top = std::min(*top, y - a), *bottom = std::max(*bottom, y + a);
  }
  const double yt = (R * g.p_NTip()).y();
  *top = std::min(*top, yt), *bottom = std::max(*bottom, yt);
}

// the tip's axis far enough from the beam for its taper to return light
bool TipVisible(const Eigen::Matrix3d& R_ON, const CalibrationProcedureOptions& o) {
  return std::acos(std::clamp((R_ON * Eigen::Vector3d::UnitX()).y(), -1.0, 1.0)) >= o.min_tip_angle_rad;
}

Pose ViewOrientation(const CalibrationProcedureOptions& o) {
  Pose X = Pose::Identity();
  X.linear() = PoseFromXyzRpy(Eigen::Vector3d::Zero(), o.view_rpy_rad).linear() * Workcell::NominalR_ON();
  return X;
}

// X_ON with rotation R and the tip at lateral (x, z), depth in the middle of
// its allowed range (false: the needle does not fit the volume's depth)
bool PlaceTip(const Scenario& s, const CalibrationProcedureOptions& o, const Eigen::Matrix3d& R, double x, double z,
              double depth_fraction, Pose* X_ON) {
  double top, bottom;
  VerticalExtent(s.needle, R, &top, &bottom);
  const double lo = o.top_margin_m - top, hi = s.oct.field_of_view_m.y() - o.bottom_margin_m - bottom;
  if (lo > hi) return false;
  const Eigen::Vector3d tip = R * s.needle.p_NTip();
  X_ON->linear() = R;
  X_ON->translation() = Eigen::Vector3d(x - tip.x(), lo + depth_fraction * (hi - lo), z - tip.z());
  return true;
}

}  // namespace

CalibrationProcedureOptions CalibrationProcedureOptions::FromScenario(const Scenario& s) {
  CalibrationProcedureOptions o;
  static_cast<CalibrationSettings&>(o) = s.calibration;
  o.seed = s.seed ^ 0xca11b7a7eULL;
  return o;
}

ScanPattern NeedleRegion(const Scenario::Oct& oct, const NeedleGeometry& g, const Pose& X_ON, double margin_m,
                         double extra_x_m) {
  std::vector<Eigen::Vector3d> points;
  for (const NeedleSurfacePoint& p : SampleNeedleSurface(g, 0.1e-3)) points.push_back(X_ON * p.p_N);
  return PointsRegion(oct, points, margin_m, extra_x_m);
}

ScanPattern PointsRegion(const Scenario::Oct& oct, const std::vector<Eigen::Vector3d>& points_O, double margin_m,
                         double extra_x_m) {
  const ScanPattern full = ScanPattern::Volume(oct);
  if (!(margin_m > 0.0) || points_O.empty()) return full;
  double x0 = INFINITY, x1 = -INFINITY, z0 = INFINITY, z1 = -INFINITY;
  for (const Eigen::Vector3d& q : points_O)
    x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), z0 = std::min(z0, q.z()), z1 = std::max(z1, q.z());
  // on the volume's raster: whole beams and B-scans, inside the volume
  const double dx = full.LateralStep_m(), dz = full.BscanStep_m();
  const double mx = margin_m + std::max(0.0, extra_x_m);
  const int a0 = std::max(0, static_cast<int>(std::floor((x0 - mx) / dx)));
  const int a1 = std::min(full.ascans, static_cast<int>(std::ceil((x1 + mx) / dx)));
  const int b0 = std::max(0, static_cast<int>(std::floor((z0 - margin_m) / dz)));
  const int b1 = std::min(full.bscans, static_cast<int>(std::ceil((z1 + margin_m) / dz)));
  if (a1 - a0 < 2 || b1 - b0 < 2) return full;  // the needle is not over the volume: look everywhere
  if (a0 == 0 && b0 == 0 && a1 == full.ascans && b1 == full.bscans) return full;
  return ScanPattern::Region(a0 * dx, a1 * dx, b0 * dz, b1 * dz, a1 - a0, b1 - b0);
}

double RegionExtraX(const CalibrationProcedureOptions& o, const ScanPattern& volume) {
  // (the segmentation takes a bright run that reaches within
  // line_edge_margin_m of a B-scan's end for a saturation line: without the
  // region's own line test the needle is kept that much farther from the
  // region's ends, as the volume's margins keep it from the volume's)
  return o.region_line_edge_fraction > 0.0 ? 0.0 : o.segmentation.line_edge_margin_m + volume.LateralStep_m();
}

SegmentationOptions RegionSegmentation(const CalibrationProcedureOptions& o, const ScanPattern& pattern,
                                       double margin_m) {
  SegmentationOptions so = o.segmentation;
  if (pattern.kind == ScanPattern::Kind::kRegion && o.region_line_edge_fraction > 0.0)
    so.line_edge_margin_m = std::min(so.line_edge_margin_m, o.region_line_edge_fraction * margin_m);
  return so;
}

ScanPattern CoarseVolume(const Scenario::Oct& oct, double step_m) {
  ScanPattern p = ScanPattern::Volume(oct);
  if (!(step_m > 0.0)) return p;
  // (counts rounded to the nearest: a step the volume's own up to rounding
  // keeps the volume)
  const auto count = [&](int n, double length) {
    return std::clamp(static_cast<int>(std::lround(length / step_m)), std::min(n, 2), n);
  };
  p.ascans = count(p.ascans, p.x1_m - p.x0_m);
  p.bscans = count(p.bscans, p.z1_m - p.z0_m);
  return p;
}

bool CloudAtRegionEdge(const std::vector<Eigen::Vector3d>& cloud_O, const ScanPattern& region, const Scenario::Oct& oct) {
  if (region.kind != ScanPattern::Kind::kRegion) return false;
  const double rx = 2.0 * region.LateralStep_m(), rz = 2.0 * region.BscanStep_m();
  const double eps = 1e-9;
  const bool left = region.x0_m > eps, right = region.x1_m < oct.field_of_view_m.x() - eps;
  const bool front = region.z0_m > eps, back = region.z1_m < oct.field_of_view_m.z() - eps;
  for (const Eigen::Vector3d& p : cloud_O)
    if ((left && p.x() < region.x0_m + rx) || (right && p.x() > region.x1_m - rx) || (front && p.z() < region.z0_m + rz) ||
        (back && p.z() > region.z1_m - rz))
      return true;
  return false;
}

std::vector<Pose> SampleCalibrationPoses(const Scenario& s, const CalibrationProcedureOptions& o, int count,
                                         const std::function<bool(const Pose&)>& accept, int* rejected,
                                         const Eigen::Matrix3d* R_centre) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g;
  const double shift_x = u01(rng), shift_z = u01(rng);  // Cranley–Patterson shift of the sequence
  const Eigen::Matrix3d R0 = R_centre ? *R_centre : ViewOrientation(o).linear();
  const double fx = s.oct.field_of_view_m.x(), fz = s.oct.field_of_view_m.z(), m = o.fov_margin_m;
  std::vector<Pose> out;
  std::vector<Eigen::Matrix3d> chosen;  // the accepted poses' orientations
  // how badly the accepted orientations and R would tell the grasp's
  // translation from the scanner's: the mean squared magnification of a
  // view's translation error (trace of the inverse information; the small
  // ridge ranks the first two views, whose information is singular)
  const auto spread_cost = [&](const Eigen::Matrix3d& R) {
    std::vector<Eigen::Matrix3d> v = chosen;
    v.push_back(R);
    return (TranslationInformation(v) + 1e-3 * Eigen::Matrix3d::Identity()).inverse().trace();
  };
  int halton = 1, attempts = 0, refused = 0;
  const auto count_attempt = [&] {
    if (++attempts <= o.max_attempts) return;
    std::ostringstream e;
    e << "calibration: only " << out.size() << " of " << count << " desired poses after " << o.max_attempts
      << " draws (unreachable, colliding, the tip not visible, or the needle does not fit the volume)";
    throw std::runtime_error(e.str());
  };
  while (static_cast<int>(out.size()) < count) {
    const double hx = std::fmod(Halton(halton, 2) + shift_x, 1.0), hz = std::fmod(Halton(halton, 3) + shift_z, 1.0);
    // orientations around the view orientation whose tip stays visible, the
    // ones that spread the views' turns most first
    std::vector<std::pair<double, Eigen::Matrix3d>> candidates;
    for (int c = 0; c < std::max(1, o.view_candidates); ++c)
      for (int k = 0; k < 50; ++k) {
        const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
        const Eigen::Matrix3d R = Eigen::AngleAxisd(o.view_spread_rad * std::cbrt(u01(rng)), axis).toRotationMatrix() * R0;
        if (!TipVisible(R, o)) continue;
        candidates.emplace_back(spread_cost(R), R);
        break;
      }
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    // at most 20 of them tried at this tip place, then the next place of the sequence
    bool placed = false;
    for (std::size_t c = 0; c < candidates.size() && c < 20 && !placed; ++c) {
      count_attempt();
      const Eigen::Matrix3d& R = candidates[c].second;
      Pose X = Pose::Identity();
      if (!PlaceTip(s, o, R, m + hx * (fx - 2 * m), m + hz * (fz - 2 * m), u01(rng), &X) || (accept && !accept(X))) {
        ++refused;
        continue;
      }
      out.push_back(X);
      chosen.push_back(R);
      placed = true;
    }
    if (candidates.empty()) count_attempt(), ++refused;  // no orientation drawn kept the tip visible
    ++halton;
  }
  if (rejected) *rejected = refused;
  return out;
}

std::vector<CalibrationView> UsedViews(const CalibrationRun& run, bool tip_pass, int max_views) {
  std::vector<CalibrationView> v;
  for (const CalibrationViewRecord& r : run.views) {
    if (r.stage != "view" || !r.used) continue;
    if (max_views >= 0 && static_cast<int>(v.size()) >= max_views) break;
    v.push_back({r.X_WE, tip_pass ? r.icp.X_ON : r.icp.X_ON_plain});
  }
  return v;
}

CalibrationRun RunCalibration(Arm& arm, OctScanner& scanner, const Workcell& w_in, const Scenario& s,
                              const CalibrationProcedureOptions& o,
                              const std::function<void(const CalibrationViewRecord&, const Volume8&)>& on_view) {
  const auto t_start = std::chrono::steady_clock::now();
  CalibrationRun run;
  // the bare stage: no tissue block in the collision model
  Workcell w = w_in;
  w.obstacles.erase(std::remove_if(w.obstacles.begin(), w.obstacles.end(),
                                   [](const Obstacle& ob) { return ob.name == "tissue"; }),
                    w.obstacles.end());
  const NeedleRegistration reg(s.needle, s.needle_cloud_spacing_m);
  const ProcessorConfig pc = ProcessorConfig::FromScenario(s.oct);
  Pose X_EN = w.X_EN_nominal, X_WO = w.X_WO;  // the estimates, refined as views come in
  // where the desired views' regions put the needle: the rough calibration,
  // then refined by every registered view (the planning keeps the rough one)
  Pose X_EN_region = X_EN, X_WO_region = X_WO;
  std::vector<double> prediction_errors;  // the desired views', in order
  const std::vector<NeedleSurfacePoint> needle_points = SampleNeedleSurface(s.needle, 0.1e-3);
  bool grasp_seen = false;                      // X_EN estimated from a registered view

  // Until the first rough view has shown the grasp, the needle may sit
  // anywhere the grasp's uncertainty puts it: every pose and move is checked
  // with the nominal grasp and with each extreme of the uncertainty (tilt in
  // the jaws, place along the arc), all with the same clearance. A tilt of
  // 10° moves the needle's far end by about 1.3 mm, much more than it moves
  // the needle near the jaws, so one padding for the whole needle would
  // either fail to cover the far end or push the jaws away from the stage
  // for nothing.
  // (nominal_grasp_only: while choosing a centre view, whether the turned
  // rough views will plan from it is judged with the nominal grasp alone:
  // they are planned, later, with the grasp the first view estimates)
  bool nominal_grasp_only = false;
  auto grasp_hypotheses = [&]() {
    std::vector<Pose> out = {X_EN};
    if (grasp_seen || nominal_grasp_only || (o.grasp_tilt_uncertainty_rad <= 0.0 && o.grasp_arc_uncertainty_m <= 0.0)) return out;
    const double body = s.needle.body_length_m();
    for (double dt : {-1.0, 1.0})
      for (double da : {-1.0, 1.0}) {
        Grasp g = s.grasp.nominal;
        g.tilt_rad += dt * o.grasp_tilt_uncertainty_rad;
        g.arc_position_m = std::clamp(g.arc_position_m + da * o.grasp_arc_uncertainty_m, 0.0, body);
        out.push_back(w.X_ED * GraspToX_DN(s.needle, g));
      }
    return out;
  };
  // IK and a collision-free joint path to the needle pose X_ON (in the
  // estimated O); false with the reason
  // (clearance: the smallest over the pose and the move there, for choosing among candidates)
  // (from: plan from there rather than from where the arm is)
  // (via: where not null, a move that collides may go by a via pose first,
  // the needle as it stands lifted toward the scanner; *via is then that
  // pose's joints, else the start's)
  // (while > 0: the arm kept this much farther from the scanner's head than
  // from the other obstacles, over the pose and the move there)
  double head_margin_m = 0.0;
  auto plan = [&](const Pose& X_ON, JointVector* q, std::string* why, double* clearance = nullptr,
                  const JointVector* from = nullptr, JointVector* via = nullptr) {
    const AddElapsed clock{run.plan_s};
    w.PlaceScannerHead(X_WO);  // the scanner's head where it is now estimated to stand
    const JointVector here = from ? *from : arm.JointPositions();
    if (via) *via = here;
    *q = here;
    const IkSummary ik = SolveIk(w.robot, w.tool_link, X_EN, X_WO * X_ON, here, q, s.ik);
    if (!ik.converged) {
      *why = "unreachable: " + ik.message;
      return false;
    }
    CollisionOptions co = w.collision;
    co.needle_padding_m = o.needle_clearance_m;
    double least = INFINITY;
    bool model_errs_here = false;
    std::vector<CollisionChecker> checkers;
    const std::vector<Pose> grasps = grasp_hypotheses();
    for (size_t i = 0; i < grasps.size(); ++i) {
      const Pose& X_EN_i = grasps[i];
      const std::string which = i == 0 ? std::string() : " with the grasp at an extreme of its uncertainty";
      CollisionOptions ci = co;
      // Where the arm stands nearer an obstacle than the needle's padding
      // (the estimate of the grasp has just moved the needle lower than the
      // move there assumed) but nothing touches, the move away is checked
      // against the clearance it starts with: leaving is no closer than
      // staying; the pose itself keeps the full padding. A grasp hypothesis
      // that puts the needle into an obstacle where the arm stands is ruled
      // out: the arm got there without touching anything.
      // Where the best estimate (hypothesis 0) puts the needle into an
      // obstacle where the arm stands, it is the model that errs (the
      // scanner's estimated turn, which the jog does not correct, misplaces
      // the stage by tenths of a millimetre a few millimetres from the
      // volume's centre), by at least that depth: the move is checked
      // against the clearance it starts with, and the pose must stand the
      // needle's clearance farther from the obstacle than the needle stands
      // now (or the full padding, where that is less).
      CollisionChecker checker = w.MakeChecker(X_EN_i, co);
      const CollisionReport start = checker.Check(here);
      const bool start_inside = start.collision && start.min_clearance_m <= co.padding_m;
      if (i > 0 && start_inside) continue;
      const bool model_errs = i == 0 && start_inside && start.closest.body_a.rfind("needle", 0) == 0;
      CollisionOptions cp = co;
      if (model_errs)
        cp.needle_padding_m =
            std::min(co.needle_padding_m, start.min_clearance_m - co.padding_m + o.needle_clearance_m);
      const CollisionReport cr = model_errs ? w.MakeChecker(X_EN_i, cp).Check(*q) : checker.Check(*q);
      if (cr.collision) {
        *why = "colliding at the pose (" + cr.closest.body_a + " / " + cr.closest.body_b + ")" + which;
        return false;
      }
      const bool start_within_padding = start.collision && start.min_clearance_m > co.padding_m;
      model_errs_here = model_errs_here || model_errs;
      if (start_within_padding || model_errs) {
        ci.needle_padding_m = start.min_clearance_m - co.padding_m - 1e-6;
        if (!model_errs) ci.needle_padding_m = std::max(0.0, ci.needle_padding_m);
        checker = w.MakeChecker(X_EN_i, ci);
      }
      checkers.push_back(std::move(checker));
      least = std::min(least, cr.min_clearance_m);
    }
    // the least clearance along the path (over every hypothesis); false where it collides
    auto path_clear = [&](const std::vector<JointVector>& path, std::string* bodies, double* c) {
      *c = INFINITY;
      for (const CollisionChecker& checker : checkers) {
        const PathCollisionReport pr = checker.CheckPath(path);
        if (pr.collision) {
          *bodies = pr.at_first.closest.body_a + " / " + pr.at_first.closest.body_b;
          return false;
        }
        *c = std::min(*c, pr.min_clearance_m);
      }
      return true;
    };
    std::string bodies;
    double c = INFINITY;
    bool clear = path_clear({here, *q}, &bodies, &c);
    if (!clear && via) {
      // lift first: the needle as it stands, raised in O by more than the
      // target is, then on to the target (a turn about the tip swings the
      // needle's far end down before the joint move's end raises it)
      const Pose X_here = X_WO.inverse() * w.robot.FramePose(here, w.tool_link) * X_EN;
      const double rise = std::max(0.0, X_here.translation().y() - X_ON.translation().y());
      for (double lift : {0.5e-3, 1.0e-3, 2.0e-3}) {
        Pose X_via = X_here;
        X_via.translation().y() -= rise + lift;
        JointVector qv = here;
        if (!SolveIk(w.robot, w.tool_link, X_EN, X_WO * X_via, here, &qv, s.ik).converged) continue;
        std::string b;
        if (path_clear({here, qv, *q}, &b, &c)) {
          *via = qv, clear = true;
          break;
        }
      }
    }
    if (!clear) {
      *why = "the move there collides (" + bodies + ")";
      return false;
    }
    if (head_margin_m > 0.0) {
      Workcell head = w;
      std::erase_if(head.obstacles, [](const Obstacle& ob) { return ob.name != "scanner_head"; });
      CollisionOptions ch = co;
      ch.arm_padding_m += head_margin_m;
      std::vector<JointVector> path = {here};
      if (via && *via != here) path.push_back(*via);
      path.push_back(*q);
      const PathCollisionReport hr = head.MakeChecker(X_EN, ch).CheckPath(path);
      if (hr.collision) {
        *why = "the move there passes within " + std::to_string(static_cast<int>(std::lround(ch.arm_padding_m * 1e6))) +
               " µm of the scanner's head (" + hr.at_first.closest.body_a + ")";
        return false;
      }
    }
    // (where the model errs at the start, the path's least clearance is the
    // start's: the candidates are compared by their poses')
    if (model_errs_here) c = INFINITY;
    if (clearance) *clearance = std::min(least, c);
    return true;
  };
  // The jog's last scan, while the arm stands where it took it: the first
  // rough view is taken from the pose the jog left the needle at, and is
  // that scan (the arm does not move, so a second scan there would show the
  // same needle again, in another draw of the noise)
  struct StandingScan {
    bool valid = false;
    Pose X_ON, X_WO;  // where the jog sent the needle, in O as then estimated
    JointVector q = JointVector::Zero();
    ScanPattern pattern;
    SegmentationResult segmentation;
  } standing;
  auto move = [&](const JointVector& q, const std::string& what, const JointVector* via = nullptr) {
    standing.valid = false;
    const JointVector here = arm.JointPositions();
    std::vector<JointVector> path = {here};
    if (via && *via != here) path.push_back(*via);
    path.push_back(q);
    std::vector<double> times = {0.0};
    for (size_t i = 1; i < path.size(); ++i) {
      double T = 0.5;
      for (int j = 0; j < 6; ++j)
        T = std::max(T, std::abs(path[i][j] - path[i - 1][j]) / (o.speed_fraction * w.robot.limits()[j].max_speed_rad_s));
      times.push_back(times.back() + T);
    }
    const AddElapsed clock{run.move_s};
    try {
      arm.Execute({times, path});
    } catch (const std::exception& e) {
      throw std::runtime_error("calibration: " + what + ": the move there: " + e.what());
    }
  };
  // one volume's storage for every scan the calibration takes, reused
  Volume8 volume;
  // moves, scans, segments, registers; the record says how it went
  // a region around the needle where it is predicted: once a registered
  // view has shown the grasp (the rough views after the first are small
  // moves from it, the later ones follow the rough calibration)
  auto take = [&](const std::string& stage, int index, const Pose& X_ON_desired, const JointVector& q,
                  const std::vector<double>& slides, const JointVector* via = nullptr) {
    CalibrationViewRecord r;
    r.stage = stage, r.index = index, r.X_ON_desired = X_ON_desired, r.q_commanded = q;
    const bool reuse = standing.valid && !grasp_seen && X_ON_desired.isApprox(standing.X_ON, 0.0) &&
                       X_WO.isApprox(standing.X_WO, 0.0);
    if (reuse)
      r.q_commanded = standing.q;
    else
      move(q, stage + " view " + std::to_string(index), via);
    r.q_measured = arm.JointPositions();
    r.X_WE = w.robot.FramePose(r.q_measured, w.tool_link);
    const ScanPattern full = ScanPattern::Volume(s.oct);
    Volume8& v = volume;
    auto scan_and_segment = [&](const ScanPattern& pattern) {
      r.pattern = pattern;
      {
        const AddElapsed clock{r.scan_s};
        ScanVolumeInto(scanner, pattern, pc, X_WO, &v);
      }
      const AddElapsed clock{r.segment_s};
      r.segmentation = SegmentNeedle(v, RegionSegmentation(o, pattern, r.region_margin_m));
    };
    if (reuse) {
      r.scan_reused = true, r.pattern = standing.pattern, r.segmentation = std::move(standing.segmentation);
      standing.valid = false;
    } else {
      // the margin: region_margin_m until a desired view has measured how far
      // off the prediction is; then region_error_factor times the larger of
      // the last two views' errors, within [region_margin_min_m, region_margin_m]
      r.region_margin_m = o.region_margin_m;
      if (stage == "view" && !prediction_errors.empty()) {
        double e = prediction_errors.back();
        if (prediction_errors.size() > 1) e = std::max(e, prediction_errors[prediction_errors.size() - 2]);
        r.region_margin_m = std::clamp(o.region_error_factor * e, std::min(o.region_margin_min_m, o.region_margin_m),
                                       o.region_margin_m);
      }
      r.X_ON_predicted = stage == "view" ? X_WO_region.inverse() * r.X_WE * X_EN_region : X_WO.inverse() * r.X_WE * X_EN;
      scan_and_segment(grasp_seen ? NeedleRegion(s.oct, s.needle, r.X_ON_predicted, r.region_margin_m,
                                                 RegionExtraX(o, full))
                                  : full);
    }
    // the needle (or too little of it) where the region ends: the whole volume
    if (r.pattern.kind == ScanPattern::Kind::kRegion &&
        (!r.segmentation.ok || CloudAtRegionEdge(r.segmentation.cloud_O, r.pattern, s.oct))) {
      r.region_widened = true;
      scan_and_segment(full);
    }
    if (!r.segmentation.ok) {
      r.message = r.segmentation.message;
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const Pose guess = X_WO.inverse() * r.X_WE * X_EN;
      if (slides.empty()) {
        r.icp = reg.Register(r.segmentation.cloud_O, guess, o.icp);
      } else {  // millimetres off: wider correspondences, several starts
        IcpOptions wide = o.icp;
        wide.coarse_correspondence_m = std::max(wide.coarse_correspondence_m, 1.5e-3);
        r.icp = reg.RegisterMultiStart(r.segmentation.cloud_O, guess, slides, wide);
      }
      r.icp_s = Seconds(t0);
      r.used = r.icp.ok;
      if (!r.icp.ok) r.message = r.icp.message;
    }
    if (r.used && grasp_seen) {
      // how far the prediction put the needle from where it was seen
      r.prediction_error_m = 0.0;
      for (const NeedleSurfacePoint& p : needle_points)
        r.prediction_error_m = std::max(r.prediction_error_m, (r.X_ON_predicted * p.p_N - r.icp.X_ON * p.p_N).norm());
    }
    if (r.used && stage == "view") {
      prediction_errors.push_back(r.prediction_error_m);
      std::vector<CalibrationView> seen;
      for (const CalibrationViewRecord& u : run.views)
        if (u.used) seen.push_back({u.X_WE, u.icp.X_ON});
      seen.push_back({r.X_WE, r.icp.X_ON});
      const CalibrationResult refined = RefineCalibration(seen, X_EN_region, X_WO_region, o.solver);
      if (refined.ok) X_EN_region = refined.X_EN, X_WO_region = refined.X_WO;
    }
    if (on_view) on_view(r, v);
    // the images are for on_view; the record keeps the counts and the cloud
    r.segmentation.mip.clear(), r.segmentation.binary.clear(), r.segmentation.clipped.clear();
    r.segmentation.component.clear();
    run.views.push_back(std::move(r));
    return run.views.back().used;
  };

  try {
    // 1. the rough calibration: the tip to the volume's centre, then two
    // small moves that turn the needle about two axes
    const Pose R0 = ViewOrientation(o);
    Pose X0 = Pose::Identity();
    if (!PlaceTip(s, o, R0.linear(), 0.5 * s.oct.field_of_view_m.x(), 0.5 * s.oct.field_of_view_m.z(), 0.5, &X0))
      throw std::runtime_error("calibration: the needle in the view orientation does not fit the volume's depth");
    // the jog (the paper moves the tip to the volume's centre by hand): scan,
    // find the tip as the cloud's far end along the needle's expected tip
    // direction, and correct the scanner's estimated place by the offset,
    // until the tip sits within 0.3 mm of where it was sent
    // the view orientation, then flatter ones (the needle's depth extent
    // 5.8 mm at the view orientation, 5.2 mm at the last)
    // Where the stage stands high in the volume (the scanner placed low), a
    // needle at these meets it with its arc or the driver's jaws: then the
    // tip turned nearer the beam (yaw +0.2 to +0.4 rad, its axis 0.59–0.63
    // rad from the beam), which lifts the arc's lowest point: depth extent
    // 3.8–4.9 mm, and with the nominal grasp at least 0.6 mm between the
    // needle and a stage 3 mm higher than nominal, the driver 1.2 mm or more
    // from the scanner head.
    std::vector<Eigen::Matrix3d> centre_orientations, flat_orientations;
    auto orientations = [&](std::initializer_list<Eigen::Vector3d> d_rpys, std::vector<Eigen::Matrix3d>* out) {
      for (const Eigen::Vector3d& d_rpy : d_rpys) {
        CalibrationProcedureOptions turned = o;
        turned.view_rpy_rad += d_rpy;
        const Eigen::Matrix3d R = ViewOrientation(turned).linear();
        if (TipVisible(R, o)) out->push_back(R);
      }
    };
    orientations({Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.0, -0.3, 0.0), Eigen::Vector3d(-0.2, -0.3, 0.0),
                  Eigen::Vector3d(-0.2, 0.0, 0.0)},
                 &centre_orientations);
    orientations({Eigen::Vector3d(0.0, 0.0, 0.2), Eigen::Vector3d(0.0, -0.3, 0.4), Eigen::Vector3d(-0.1, 0.0, 0.4),
                  Eigen::Vector3d(0.0, -0.6, 0.4)},
                 &flat_orientations);
    // rough view k > 0: X0 turned through the tip about x_O (k = 1) or y_O
    // (k = 2), by +turn, or where that cannot be reached or collides, −turn,
    // then ±turn/2, ±turn/4; view 1 also about z_O, and view 2, where no turn about
    // y_O plans, about whichever of x_O and z_O view 1 did not use (any two
    // distinct axes keep the rough solve determined); each also raised
    // toward zero delay (a turn can bring the far end of the needle down to
    // the stage), as far as the volume's top allows
    struct Turn {
      int axis_index;  // -1: no turn; 0, 1, 2: about x_O, y_O, z_O
      Eigen::Vector3d axis, shift;
    };
    const Turn about_x{0, Eigen::Vector3d::UnitX(), Eigen::Vector3d(o.rough_shift_m, 0, 0)},
        about_y{1, Eigen::Vector3d::UnitY(), Eigen::Vector3d(0, 0, o.rough_shift_m)},
        about_z{2, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(o.rough_shift_m, 0, 0)};
    const std::vector<std::vector<Turn>> turn_tiers[3] = {
        {{{-1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()}}}, {{about_x, about_z}}, {{about_y}, {about_x, about_z}}};
    auto rough_pose = [&](const Pose& Xc, const Turn& turn, double sign, double raise_m) {
      const Eigen::Vector3d tip0 = Xc * s.needle.p_NTip();
      Pose X = Xc;
      if (!turn.axis.isZero()) {
        Pose T = Pose::Identity();
        T.linear() = Eigen::AngleAxisd(sign * o.rough_turn_rad, turn.axis).toRotationMatrix();
        T.translation() = tip0 + sign * turn.shift - T.linear() * tip0;
        X = T * Xc;
      }
      X.translation().y() -= raise_m;
      return X;
    };
    // the same turned as high as the volume's top allows (the farthest from the stage)
    auto rough_pose_top = [&](const Pose& Xc, const Turn& turn, double sign) {
      Pose X = rough_pose(Xc, turn, sign, 0.0);
      double top, bottom;
      VerticalExtent(s.needle, X.linear(), &top, &bottom);
      X.translation().y() = o.top_margin_m - top;
      return X;
    };
    auto fits = [&](const Pose& X) {
      double top, bottom;
      VerticalExtent(s.needle, X.linear(), &top, &bottom);
      return X.translation().y() + top >= o.top_margin_m - 1e-9;  // the top variant sits on it exactly
    };
    // rough view k from the centre view Xc, planned from `from` (null: from
    // where the arm is), about any axis but `exclude` (the axis it used in
    // *used); false with the reasons
    // turned rough views whose registration failed: not planned again
    std::vector<Pose> failed_rough;
    auto failed_before = [&](const Pose& X) {
      return std::any_of(failed_rough.begin(), failed_rough.end(), [&](const Pose& F) {
        return (F.translation() - X.translation()).norm() < 1e-6 && (F.linear() - X.linear()).norm() < 1e-6;
      });
    };
    auto plan_rough = [&](int k, const Pose& Xc, const JointVector* from, int exclude, Pose* X_ON_k, JointVector* q,
                          JointVector* via, int* used, std::string* why_first, std::string* why) {
      // the full turns first, the half turns where none plans, then the
      // quarter turns (squeezed between the stage and the scanner head); of
      // those that plan, the first that clears everything by
      // centre_clearance_m, else the one farthest from everything
      for (const std::vector<Turn>& tier : turn_tiers[k])
        for (const std::vector<double>& signs : {std::vector<double>{1.0, -1.0}, std::vector<double>{0.5, -0.5},
                                                 std::vector<double>{0.25, -0.25}}) {
          bool planned = false;
          double best = -INFINITY;
          for (const Turn& turn : tier) {
            if (turn.axis_index >= 0 && turn.axis_index == exclude) continue;
            for (double raise : {0.0, 0.5e-3, 1.0e-3, -1.0})  // −1: at the top
              for (double sign : signs) {
                if (k == 0 && sign != 1.0) continue;
                const Pose X = raise < 0.0 ? rough_pose_top(Xc, turn, sign) : rough_pose(Xc, turn, sign, raise);
                if (!fits(X) || failed_before(X)) continue;
                JointVector qc, vc;
                double clearance = 0.0;
                if (plan(X, &qc, why, &clearance, from, &vc)) {
                  if (clearance > best)
                    best = clearance, *X_ON_k = X, *q = qc, *via = vc, *used = turn.axis_index, planned = true;
                  // raised no more than needed: nearer zero delay the
                  // needle's far end may be cut off
                  if (clearance >= o.centre_clearance_m) return true;
                } else if (why_first->empty()) {
                  *why_first = *why;
                }
              }
          }
          if (planned) return true;
        }
      return false;
    };
    // the two turned rough views plan from the centre view at Xc, q
    auto rough_views_plan = [&](const Pose& Xc, const JointVector& q) {
      nominal_grasp_only = true;
      struct Restore {
        bool& flag;
        ~Restore() { flag = false; }
      } restore{nominal_grasp_only};
      int used = -1;
      for (int k = 1; k < 3; ++k) {
        Pose X;
        JointVector qk, vk;
        std::string why_first, why;
        if (!plan_rough(k, Xc, &q, used, &X, &qk, &vk, &used, &why_first, &why)) return false;
      }
      return true;
    };
    // The centre view: of the candidates, in this order, the first that
    // clears everything by centre_clearance_m and (check_rough) from which
    // the two turned rough views also plan (the turns can bring the needle
    // or the jaws down to the stage, or the driver up to the scanner head);
    // where none does, the one farthest from everything (those from which
    // the rough views plan first).  Lowered by `lower` (where the needle was
    // seen cut off) before not, in any orientation (the view orientation's
    // needle fills the volume's depth but for 0.35 mm); the view
    // orientation and those near it before the ones turned nearer the beam;
    // at each, the depths (fractions of the allowed range) in order.
    auto choose_centre = [&](const std::vector<double>& depths, double lower, bool check_rough, Pose* X_c,
                             JointVector* q_c, bool* rough_ok_c, std::string* why_first, std::string* why) {
      bool planned = false;
      double best = -INFINITY;
      *rough_ok_c = false;
      const std::vector<double> lowerings = lower > 0.0 ? std::vector<double>{lower, 0.0} : std::vector<double>{0.0};
      for (double lowering : lowerings)
        for (const std::vector<Eigen::Matrix3d>* tier : {&centre_orientations, &flat_orientations})
          for (const Eigen::Matrix3d& R : *tier)
            for (double f : depths) {
              Pose X;
              JointVector qc;
              double clearance = 0.0;
              if (!PlaceTip(s, o, R, 0.5 * s.oct.field_of_view_m.x(), 0.5 * s.oct.field_of_view_m.z(), f, &X)) continue;
              if (lowering > 0.0) {
                double top, bottom;
                VerticalExtent(s.needle, R, &top, &bottom);
                X.translation().y() += lowering;
                if (X.translation().y() + bottom > s.oct.field_of_view_m.y() - o.bottom_margin_m) continue;
              }
              if (plan(X, &qc, why, &clearance)) {
                const bool rough_ok = !check_rough || rough_views_plan(X, qc);
                if (rough_ok > *rough_ok_c || (rough_ok == *rough_ok_c && clearance > best))
                  best = clearance, *rough_ok_c = rough_ok, *X_c = X, *q_c = qc, planned = true;
                if (rough_ok && clearance >= o.centre_clearance_m) {
                  *X_c = X, *q_c = qc, *rough_ok_c = true;
                  return true;
                }
              } else if (&R == &centre_orientations.front() && f == depths.back() && lowering == 0.0) {
                *why_first = *why;
              }
            }
      return planned;
    };
    // where the scan shows the needle cut off at the segmentation's minimum
    // depth (the grasp's tilt has lifted its far end toward zero delay, where
    // the reference's residue and mirror images lie), the next centre view
    // is lowered by lower_step_m
    double lower_m = 0.0;
    std::vector<Eigen::Vector3d> jog_cloud_O;  // the last jog's segmented needle, and the flange then
    Pose jog_X_WE = Pose::Identity();
    for (int jog = 0; jog < 5; ++jog) {
      JointVector q;
      std::string why, why_first;  // why_first: the view orientation's shallowest pose, the reason that matters
      // the first time as high as the volume allows (the scanner's place is
      // uncertain by its placement error, and the stage lies under the
      // volume); once the tip has been seen and the place corrected, in the
      // upper part of the depth range first
      bool rough_ok = false;
      const bool planned = choose_centre(jog == 0 ? std::vector<double>{0.0} : std::vector<double>{0.3, 0.15, 0.0},
                                         lower_m, jog > 0, &X0, &q, &rough_ok, &why_first, &why);
      if (!planned) {
        std::ostringstream e;
        e << "calibration: the centre view (jog " << jog << ")";
        if (jog > 0)
          e << ", the scanner's place corrected by " << std::fixed << std::setprecision(2)
            << (X_WO.translation() - w.X_WO.translation()).transpose() * 1e3 << " mm (W)";
        e << ": at the view orientation and the top of the volume: " << why_first << "; flatter: " << why;
        // where the stage's top stands inside the volume's depth range (the
        // scanner placed low), say how far: that is what leaves no room
        for (const Obstacle& ob : w.obstacles) {
          if (ob.name != "stage") continue;
          double top = INFINITY;  // the box's least depth in O
          for (int c = 0; c < 8; ++c) {
            const Eigen::Vector3d corner((c & 1 ? 1 : -1) * ob.box.half_size_m.x(), (c & 2 ? 1 : -1) * ob.box.half_size_m.y(),
                                         (c & 4 ? 1 : -1) * ob.box.half_size_m.z());
            top = std::min(top, (X_WO.inverse() * ob.box.X_WB * corner).y());
          }
          const double inside = s.oct.field_of_view_m.y() - top;
          if (inside > 0.0)
            e << " (the stage's top stands " << std::fixed << std::setprecision(2) << inside * 1e3
              << " mm inside the volume's depth range, as the scanner's place is now estimated: the scanner sits low "
                 "for this workcell)";
        }
        throw std::runtime_error(e.str());
      }
      move(q, "the centre view");
      // The first jog scans the whole volume coarsely (first_jog_step_m).
      // After the first, each jog scans a region: the last jog's segmented
      // needle carried by the flange's move since (in O as estimated: the
      // estimate's errors, a few tenths of a millimetre in place and 5° in
      // turn, misplace a move of millimetres by less than region_margin_m),
      // grown by region_margin_m; the whole volume where the needle reaches
      // the region's edge
      const Pose X_WE_now = w.robot.FramePose(arm.JointPositions(), w.tool_link);
      ScanPattern pattern = ScanPattern::Volume(s.oct);
      if (jog == 0) pattern = CoarseVolume(s.oct, o.first_jog_step_m);
      if (jog > 0 && !jog_cloud_O.empty()) {
        const Pose M_O = X_WO.inverse() * X_WE_now * jog_X_WE.inverse() * X_WO;
        std::vector<Eigen::Vector3d> moved;
        moved.reserve(jog_cloud_O.size());
        for (const Eigen::Vector3d& p : jog_cloud_O) moved.push_back(M_O * p);
        // (1 mm and a beam more along the B-scans: with the margin alone
        // 8 of 60 jogs in the 25-trial study found the needle at the
        // region's edge and scanned the whole volume again)
        pattern = PointsRegion(s.oct, moved, o.region_margin_m,
                               o.segmentation.line_edge_margin_m + ScanPattern::Volume(s.oct).LateralStep_m());
      }
      SegmentationResult seg;
      {
        const AddElapsed clock{run.jog_s};
        ScanVolumeInto(scanner, pattern, pc, X_WO, &volume);
        seg = SegmentNeedle(volume, RegionSegmentation(o, pattern, o.region_margin_m));
        if (pattern.kind == ScanPattern::Kind::kRegion && (!seg.ok || CloudAtRegionEdge(seg.cloud_O, pattern, s.oct))) {
          ++run.jog_regions_widened;
          run.jog_ascans += pattern.ascans * pattern.bscans;  // (the region's, then the volume's below)
          pattern = ScanPattern::Volume(s.oct);
          ScanVolumeInto(scanner, pattern, pc, X_WO, &volume);
          seg = SegmentNeedle(volume, o.segmentation);
        } else if (jog == 0 && !seg.ok &&
                   (pattern.ascans < s.oct.samples.x() || pattern.bscans < s.oct.samples.z())) {
          run.jog_scout_rescanned = true;
          run.jog_ascans += pattern.ascans * pattern.bscans;  // (the coarse volume's, then the volume's below)
          pattern = ScanPattern::Volume(s.oct);
          ScanVolumeInto(scanner, pattern, pc, X_WO, &volume);
          seg = SegmentNeedle(volume, o.segmentation);
        }
      }
      run.jog_ascans += pattern.ascans * pattern.bscans;
      standing.valid = true, standing.X_ON = X0, standing.X_WO = X_WO, standing.q = q, standing.pattern = pattern,
      standing.segmentation = seg;
      jog_cloud_O = seg.cloud_O, jog_X_WE = X_WE_now;
      if (!seg.ok) throw std::runtime_error("calibration: the centre view: " + seg.message);
      Eigen::Vector3d dir = X0.linear() * Eigen::Vector3d::UnitX();
      dir.y() = 0.0;
      dir.normalize();
      std::vector<std::pair<double, int>> along;
      for (size_t i = 0; i < seg.cloud_O.size(); ++i) along.push_back({-seg.cloud_O[i].dot(dir), static_cast<int>(i)});
      const size_t k = std::min<size_t>(5, along.size());
      std::partial_sort(along.begin(), along.begin() + static_cast<long>(k), along.end());
      Eigen::Vector3d p_obs = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < k; ++i) p_obs += seg.cloud_O[static_cast<size_t>(along[i].second)];
      p_obs /= static_cast<double>(k);
      const Eigen::Vector3d delta = X0 * s.needle.p_NTip() - p_obs;
      ++run.jogs;
      double y_min = INFINITY;
      for (const Eigen::Vector3d& p : seg.cloud_O) y_min = std::min(y_min, p.y());
      const bool cut_off = y_min < o.segmentation.min_depth_m + o.cut_off_depth_m;
      if (cut_off && jog > 0) lower_m += o.lower_step_m;  // (at jog 0 the scanner's place can be the cause)
      if (jog > 0 && delta.norm() < 0.3e-3 && !cut_off) break;  // seen where it was sent, whole, at the working depth
      X_WO.translation() += X_WO.linear() * delta;
    }
    // Where a turned rough view no longer plans once the first view has
    // estimated the grasp (the centre view was chosen with the nominal
    // one), the rough views start again, once, from a centre view chosen
    // with the estimated grasp; the views already taken stay in the solve.
    // Once the first view is registered, the turned views turn the needle
    // as that view saw it (X_seen), not as the centre view meant to place it
    // with the nominal grasp: at the arm's pose the estimated grasp puts the
    // needle at X_seen exactly, so each turned view is a small move from
    // there, where turning the centre view's pose would first undo the
    // grasp's error (up to 10°), a joint move that can sweep the needle's
    // far end through the stage.
    // A turned view whose scan does not register (segmentation or ICP
    // refused it) is taken once more, from the next turned pose that plans.
    int view1_axis = -1, used_axis = -1;
    bool restarted = false;
    std::array<bool, 3> retried{};
    Pose X_seen = X0;
    for (int k = 0; k < 3; ++k) {
      JointVector q, via;
      std::string why, why_first;
      Pose X_ON_k = X0;
      const bool planned = plan_rough(k, k > 0 ? X_seen : X0, nullptr, view1_axis, &X_ON_k, &q, &via, &used_axis,
                                      &why_first, &why);
      if (k == 1) view1_axis = used_axis;
      if (!planned && k > 0 && !restarted && !run.views.empty() && run.views.front().used) {
        Pose X_c;
        JointVector q_c;
        bool rough_ok = false;
        std::string why_c, why_first_c;
        if (choose_centre({0.3, 0.15, 0.0}, lower_m, true, &X_c, &q_c, &rough_ok, &why_first_c, &why_c) && rough_ok) {
          restarted = true, ++run.rough_restarts;
          X0 = X_c, X_seen = X_c, view1_axis = -1, k = -1;
          continue;
        }
      }
      if (!planned && why_first.empty())  // no candidate was even tried
        why_first = "no turned pose keeps the needle's highest point " +
                    std::to_string(static_cast<int>(std::lround(o.top_margin_m * 1e6))) + " µm below zero delay";
      if (!planned)
        throw std::runtime_error("calibration: rough view " + std::to_string(k) + ": " + why_first +
                                 (!why.empty() && why != why_first ? "; turned and raised otherwise: " + why : std::string()) +
                                 (restarted ? " (after starting again from another centre view)" : ""));
      // the first view from several starts; once it is registered, the
      // grasp follows from it (the scanner's place kept as the jog left it:
      // one view cannot tell the two apart, and the grasp is the less
      // certain, ±10° against the placement's ±5°; a scanner's place turned
      // by the grasp's error would misplace the stage in the collision model
      // by most of a millimetre), and the next views, small moves away, are
      // predicted to a few tenths of a mm
      const bool first = run.views.empty() || !run.views.front().used;
      const bool used = take("rough", k, X_ON_k, q, first ? o.rough_slides_m : std::vector<double>{}, &via);
      if (used && first) {
        const CalibrationViewRecord& r = run.views.back();
        X_EN = r.X_WE.inverse() * X_WO * r.icp.X_ON;
        grasp_seen = true;
        X_seen = r.icp.X_ON;
      }
      if (!used && k > 0 && !retried[k]) {
        retried[k] = true;
        failed_rough.push_back(X_ON_k);
        --k;
      }
    }
    std::vector<CalibrationView> rv;
    for (const CalibrationViewRecord& r : run.views)
      if (r.used) rv.push_back({r.X_WE, r.icp.X_ON});
    if (rv.size() < 3) {
      std::string why;
      for (const CalibrationViewRecord& r : run.views)
        if (!r.used) why += " view " + std::to_string(r.index) + ": " + r.message + ";";
      throw std::runtime_error("calibration: the rough calibration needs its three views;" + why);
    }
    run.rough = Calibrate(rv, o.solver);
    if (!run.rough.ok)  // the closed form can fail on three close views: LM from the first view's grasp
      run.rough = RefineCalibration(rv, X_EN, X_WO, o.solver);
    if (!run.rough.ok) throw std::runtime_error("calibration: rough solve: " + run.rough.message);
    X_EN = run.rough.X_EN, X_WO = run.rough.X_WO;
    X_EN_region = X_EN, X_WO_region = X_WO;

    // 2. the desired poses around the centre view's orientation (or the seen needle's, below), each reachable and
    // collision-free from where the previous one leaves the arm (checked again before each move)
    int rejected = 0;
    head_margin_m = o.head_clearance_m;
    // They turn about the centre view's orientation, the one the workcell is
    // laid out for. Where that pose, asked of the estimated grasp, does not
    // plan, they turn about the needle's orientation as the first rough view
    // saw it (X_seen), for the reason the turned rough views do: with the
    // grasp estimated, that is the driver's orientation at the centre view,
    // which was planned clear. The centre view's own orientation turns the
    // driver by the grasp's error first (its tilt in the jaws alone is
    // uncertain by 10°), and where that tilts the driver's shank up into the
    // scanner's head, the turns about it mostly do too (one trial of the
    // exact-bench study: 342 of 396 draws refused so, and 15 poses not found
    // in 400). Where the centre view's pose plans, the turns about it spread
    // the views better than those about X_seen (the same study about X_seen
    // throughout: translation magnification at m = 9 2.50 against 2.07 RMS,
    // and over the other 24 trials 1,477 draws refused against 1,256).
    Eigen::Matrix3d R_views = X0.linear();
    {
      JointVector q, via;
      std::string why;
      if (!plan(X0, &q, &why, nullptr, nullptr, &via)) {
        R_views = X_seen.linear();
        run.views_about_seen = true;
        run.centre_refused = why;
      }
    }
    JointVector q_previous = arm.JointPositions();
    const std::vector<Pose> desired = SampleCalibrationPoses(
        s, o, o.views,
        [&](const Pose& X_ON) {
          JointVector q, via;
          std::string why;
          if (!plan(X_ON, &q, &why, nullptr, &q_previous, &via)) return false;
          q_previous = q;
          return true;
        },
        &rejected, &R_views);
    run.poses_replaced = rejected;
    for (int k = 0; k < o.views; ++k) {
      JointVector q, via;
      std::string why;
      if (!plan(desired[k], &q, &why, nullptr, nullptr, &via)) {  // from here (not from where it was planned)
        CalibrationViewRecord r;
        r.stage = "view", r.index = k, r.X_ON_desired = desired[k], r.message = why;
        run.views.push_back(r);
        continue;
      }
      take("view", k, desired[k], q, {}, &via);
    }
    // 3. the final solve
    const std::vector<CalibrationView> views = UsedViews(run);
    if (const std::string p = CalibrationViewsProblem(views); !p.empty())
      throw std::runtime_error("calibration: " + std::to_string(views.size()) + " of " + std::to_string(o.views) +
                               " views usable: " + p);
    run.translation_magnification = TranslationMagnification(views);
    run.closed_form = ClosedFormCalibration(views);
    run.final_result = Calibrate(views, o.solver);
    if (!run.final_result.ok) throw std::runtime_error("calibration: final solve: " + run.final_result.message);
    run.ok = true;
  } catch (const std::exception& e) {
    run.message = e.what();
  }
  run.wall_s = Seconds(t_start);
  return run;
}

}  // namespace octsuture
