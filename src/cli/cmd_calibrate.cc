// octsuture calibrate: the calibration procedure in the simulated world, one
// trial or a study of many, each graded against the trial's ground truth
// (which the procedure never sees): the paper's residuals, the true errors
// of X_EN and X_WO, and the needle tip's true position error in O.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

#include "sim/world.h"
#include "common.h"
#include "octsuture/output_file.h"
#include "json_records.h"
#include "octsuture/calibration/calibration_procedure.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/progress.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::cli {
namespace {

using nlohmann::json;

struct Args {
  CommonArgs common;
  StudyArgs study;
  int views = 0;        // 0: the scenario's calibration.views
  int validation = 50;  // poses at which the calibrated tip is checked
  bool pictures = true;
  bool ply = false;     // the segmented clouds of the pictured views as PLY
};

// the MIP grey, the needle's component red, what was removed as the driver blue
void SegmentationPicture(const std::string& path, const SegmentationResult& seg) {
  std::vector<std::uint8_t> rgb(static_cast<size_t>(seg.rows) * seg.cols * 3);
  for (size_t i = 0; i < static_cast<size_t>(seg.rows) * seg.cols; ++i) {
    const std::uint8_t g = seg.mip.empty() ? 0 : seg.mip[i];
    std::uint8_t r = g, gr = g, b = g;
    if (!seg.component.empty() && seg.component[i]) r = 255, gr = static_cast<std::uint8_t>(g / 3), b = static_cast<std::uint8_t>(g / 3);
    else if (!seg.binary.empty() && seg.binary[i] && !seg.clipped[i]) r = static_cast<std::uint8_t>(g / 3), gr = static_cast<std::uint8_t>(g / 2), b = 255;
    rgb[3 * i] = r, rgb[3 * i + 1] = gr, rgb[3 * i + 2] = b;
  }
  WritePngRgb(path, rgb.data(), seg.rows, seg.cols);
}

// observed cloud (yellow), the fitted model (blue), both in one pixel
// (green), seen from above (x_O across, z_O down) and from the side (x_O
// across, y_O down), 20 µm pixels
void IcpPicture(const std::string& path, const Scenario& s, const std::vector<Eigen::Vector3d>& cloud,
                const std::vector<NeedleSurfacePoint>& model, const Pose& X_ON) {
  const double px = 20e-6;
  const int W = static_cast<int>(s.oct.field_of_view_m.x() / px);
  const int H1 = static_cast<int>(s.oct.field_of_view_m.z() / px), H2 = static_cast<int>(s.oct.field_of_view_m.y() / px);
  const int H = H1 + 4 + H2;
  std::vector<std::uint8_t> mask(static_cast<size_t>(W) * H, 0);  // bit 1: observed, bit 2: model
  auto mark = [&](const Eigen::Vector3d& p, std::uint8_t bit) {
    const int c = static_cast<int>(std::floor(p.x() / px));
    const int r1 = static_cast<int>(std::floor(p.z() / px)), r2 = H1 + 4 + static_cast<int>(std::floor(p.y() / px));
    if (c < 0 || c >= W) return;
    if (r1 >= 0 && r1 < H1) mask[static_cast<size_t>(r1) * W + c] |= bit;
    if (r2 >= H1 + 4 && r2 < H) mask[static_cast<size_t>(r2) * W + c] |= bit;
  };
  for (const NeedleSurfacePoint& m : model) mark(X_ON * m.p_N, 2);
  for (const Eigen::Vector3d& p : cloud) mark(p, 1);
  std::vector<std::uint8_t> rgb(static_cast<size_t>(W) * H * 3, 16);
  const std::uint8_t colour[4][3] = {{16, 16, 16}, {255, 220, 0}, {60, 110, 255}, {40, 220, 90}};
  for (size_t i = 0; i < mask.size(); ++i)
    for (int k = 0; k < 3; ++k) rgb[3 * i + k] = colour[mask[i]][k];
  for (int r = H1; r < H1 + 4; ++r)
    for (int c = 0; c < W; ++c)
      for (int k = 0; k < 3; ++k) rgb[(static_cast<size_t>(r) * W + c) * 3 + k] = 90;
  WritePngRgb(path, rgb.data(), H, W);
}

void Run(const Args& a) {
  Scenario base = LoadFromArgs(a.common);
  if (!base.calibration.enabled)
    throw std::runtime_error("calibrate: the scenario has calibration.enabled false; the calibration study calibrates (drop the switch, or use `run` for trials without calibration)");
  ApplyReduced(a.study.reduced, &base);
  const std::string dir = PrepareOutDir(a.common, "calibrate", base);
  OutputFile csv_file(dir + "/calibration_trials.csv");
  std::ostream& csv = csv_file.stream();
  // the metric columns
  std::vector<std::string> keys = {"residual_translation_rmse_m", "residual_rotation_rmse_rad", "X_EN_translation_error_m",
                                   "X_EN_rotation_error_rad", "X_WO_translation_error_m", "X_WO_rotation_error_rad",
                                   "tip_error_views_rmse_m", "tip_error_validation_rmse_m", "plain_icp_tip_error_m",
                                   "closed_form_tip_error_m", "view_tip_icp_error_rmse_m", "view_plain_icp_error_rmse_m",
                                   "translation_magnification"};
  for (int mv : {3, 6, 9, 15})
    for (const char* k : {"tip_error_m", "residual_translation_rmse_m", "residual_rotation_rmse_rad",
                          "X_EN_translation_error_m", "X_EN_rotation_error_rad", "X_WO_translation_error_m",
                          "X_WO_rotation_error_rad", "closed_form_tip_error_m", "plain_icp_tip_error_m",
                          "translation_magnification"})
      keys.push_back("m" + std::to_string(mv) + "_" + k);
  csv << "trial,seed,ok,message,views_used,poses_replaced,jogs";
  for (const std::string& k : keys) csv << ',' << k;
  csv << ",wall_s\n" << std::setprecision(9);

  std::map<std::string, std::vector<double>> col;
  int ok_count = 0;
  json trials = json::array();
  Progress progress("calibrate", a.study.trials);
  for (int t = a.study.start; t < a.study.start + a.study.trials; ++t) {
    Scenario st = TrialScenario(base, a.study, t);  // the bare stage: the wound does not matter
    if (a.views > 0) st.calibration.views = a.views;
    sim::WorldOptions wo;
    wo.tissue_placed = false;  // the bare stage
    sim::World world(sim::WithCoarseTissue(st), a.common.scenario_path, wo);
    const Scenario& s = world.scenario();
    const Workcell& w = world.workcell();
    const sim::TrialTruth& truth = world.truth();
    const Workcell& tw = world.true_workcell();  // the true arm (evaluation only)
    const CalibrationProcedureOptions opt = CalibrationProcedureOptions::FromScenario(s);
    // the true flange pose of every view (evaluation only)
    std::map<std::pair<std::string, int>, Pose> X_WE_true;  // by (stage, index)
    int pictures_done = 0;
    const std::vector<NeedleSurfacePoint> model = SampleNeedleSurface(s.needle, s.needle_cloud_spacing_m);
    const CalibrationRun run = RunCalibration(world.arm(), world.scanner(), w, s, opt, [&](const CalibrationViewRecord& r, const Volume8&) {
      X_WE_true[{r.stage, r.index}] = tw.robot.FramePose(world.scene().JointPositions(), tw.tool_link);
      if (a.pictures && t == a.study.start && r.segmentation.ok && pictures_done < 2 && (r.stage == "view" || pictures_done == 0)) {
        const std::string tag = r.stage + std::to_string(r.index);
        SegmentationPicture(dir + "/segmentation_" + tag + ".png", r.segmentation);
        if (r.icp.ok) IcpPicture(dir + "/icp_" + tag + ".png", s, r.segmentation.cloud_O, model, r.icp.X_ON);
        if (a.ply) WriteCloudPly(r.segmentation.cloud_O, dir + "/cloud_" + tag + ".ply");
        ++pictures_done;
      }
    });
    progress.Update(t - a.study.start + 1);
    json rec = {{"trial", t}, {"seed", s.seed}, {"ok", run.ok}, {"message", run.message}, {"wall_s", run.wall_s}, {"jog_s", run.jog_s}, {"plan_s", run.plan_s}, {"move_s", run.move_s},
                {"poses_replaced", run.poses_replaced}, {"views_about_seen", run.views_about_seen},
                {"centre_refused", run.centre_refused}, {"jogs", run.jogs}, {"jog_ascans", run.jog_ascans},
                {"jog_regions_widened", run.jog_regions_widened},
                {"jog_scout_rescanned", run.jog_scout_rescanned}, {"true_X_EN", PoseJson(truth.X_EN)},
                {"true_X_WO", PoseJson(truth.X_WO)}};
    const Eigen::Vector3d tip = s.needle.p_NTip();
    // the tip as the robot believes it (estimates, commanded joints) against
    // where it is, over validation poses across the volume
    std::vector<Pose> val = SampleWorkspaceX_ON(s, a.validation, 6e-3, 0.3, s.seed ^ 0x7a1ULL);
    auto validation_tip = [&](const Pose& X_EN, const Pose& X_WO) {
      std::vector<double> e;
      for (const Pose& X_ON : val) {
        JointVector q = s.robot.q_home_rad;
        if (!SolveIk(w.robot, w.tool_link, X_EN, X_WO * X_ON, s.robot.q_home_rad, &q, s.ik).converged) continue;
        const Pose X_ON_true = truth.X_WO.inverse() * tw.robot.FramePose(q, tw.tool_link) * truth.X_EN;
        e.push_back((X_ON * tip - X_ON_true * tip).norm());
      }
      return Rms(e);
    };
    std::map<std::string, double> m;
    if (run.ok) {
      ++ok_count;
      const CalibrationResult& f = run.final_result;
      m["residual_translation_rmse_m"] = f.residuals.translation_rmse_m;
      m["residual_rotation_rmse_rad"] = f.residuals.rotation_rmse_rad;
      m["X_EN_translation_error_m"] = TranslationError(f.X_EN, truth.X_EN);
      m["X_EN_rotation_error_rad"] = RotationError(f.X_EN, truth.X_EN);
      m["X_WO_translation_error_m"] = TranslationError(f.X_WO, truth.X_WO);
      m["X_WO_rotation_error_rad"] = RotationError(f.X_WO, truth.X_WO);
      m["translation_magnification"] = run.translation_magnification;
      std::vector<double> tv, icp_tip, icp_plain;
      for (const CalibrationViewRecord& r : run.views) {
        const auto it = X_WE_true.find({r.stage, r.index});
        if (it == X_WE_true.end() || !r.used) continue;
        const Pose X_ON_true = truth.X_WO.inverse() * it->second * truth.X_EN;
        icp_tip.push_back((r.icp.X_ON * tip - X_ON_true * tip).norm());
        icp_plain.push_back((r.icp.X_ON_plain * tip - X_ON_true * tip).norm());
        if (r.stage == "view") tv.push_back(((f.X_WO.inverse() * r.X_WE * f.X_EN) * tip - X_ON_true * tip).norm());
      }
      m["tip_error_views_rmse_m"] = Rms(tv);
      m["view_tip_icp_error_rmse_m"] = Rms(icp_tip);
      m["view_plain_icp_error_rmse_m"] = Rms(icp_plain);
      m["tip_error_validation_rmse_m"] = validation_tip(f.X_EN, f.X_WO);
      // ablations on the same views
      const CalibrationResult plain = Calibrate(UsedViews(run, false), opt.solver);
      m["plain_icp_tip_error_m"] = plain.ok ? validation_tip(plain.X_EN, plain.X_WO) : NAN;
      m["closed_form_tip_error_m"] = run.closed_form.ok ? validation_tip(run.closed_form.X_EN, run.closed_form.X_WO) : NAN;
      // m = 3, 6, 9, 15: the first m views (a prefix of the Halton-ordered
      // poses covers the volume evenly), each with the whole set of figures
      for (int mv : {3, 6, 9, 15}) {
        const std::vector<CalibrationView> sub = UsedViews(run, true, mv);
        const std::string p = "m" + std::to_string(mv) + "_";
        m[p + "tip_error_m"] = NAN;
        if (static_cast<int>(sub.size()) != mv || !CalibrationViewsProblem(sub).empty()) continue;
        const CalibrationResult c = Calibrate(sub, opt.solver);
        if (!c.ok) continue;
        m[p + "tip_error_m"] = validation_tip(c.X_EN, c.X_WO);
        m[p + "residual_translation_rmse_m"] = c.residuals.translation_rmse_m;
        m[p + "residual_rotation_rmse_rad"] = c.residuals.rotation_rmse_rad;
        m[p + "X_EN_translation_error_m"] = TranslationError(c.X_EN, truth.X_EN);
        m[p + "X_EN_rotation_error_rad"] = RotationError(c.X_EN, truth.X_EN);
        m[p + "X_WO_translation_error_m"] = TranslationError(c.X_WO, truth.X_WO);
        m[p + "X_WO_rotation_error_rad"] = RotationError(c.X_WO, truth.X_WO);
        m[p + "translation_magnification"] = TranslationMagnification(sub);
        const CalibrationResult cf = ClosedFormCalibration(sub);
        m[p + "closed_form_tip_error_m"] = cf.ok ? validation_tip(cf.X_EN, cf.X_WO) : NAN;
        std::vector<CalibrationView> sub_plain = UsedViews(run, false, mv);
        const CalibrationResult pl = Calibrate(sub_plain, opt.solver);
        m[p + "plain_icp_tip_error_m"] = pl.ok ? validation_tip(pl.X_EN, pl.X_WO) : NAN;
      }
      rec["X_EN"] = PoseJson(f.X_EN);
      rec["X_WO"] = PoseJson(f.X_WO);
      rec["residual_per_view_m"] = f.residuals.translation_m;
      rec["residual_per_view_rad"] = f.residuals.rotation_rad;
    }
    json vj = json::array();
    int used = 0;
    for (const CalibrationViewRecord& r : run.views) {
      used += r.used && r.stage == "view";
      vj.push_back({{"stage", r.stage}, {"index", r.index}, {"used", r.used}, {"message", r.message},
                    {"points", r.segmentation.cloud_O.size()}, {"icp_iterations", r.icp.iterations_plain + r.icp.iterations_tip},
                    {"inlier_rms_m", r.icp.inlier_rms_m}, {"inlier_fraction", r.icp.inlier_fraction},
                    {"tip_points", r.icp.tip_points}, {"tip_residual_m", r.icp.tip_residual_m},
                    {"scan_s", r.scan_s}, {"segment_s", r.segment_s}, {"icp_s", r.icp_s},
                    {"scanned", r.scan_reused ? "none: the jog's last scan (" + r.pattern.Describe() + ")" : r.pattern.Describe()},
                    {"scanned_ascans", r.scan_reused ? 0 : r.pattern.ascans * r.pattern.bscans},
                    {"region_widened", r.region_widened}, {"scan_reused", r.scan_reused},
                    {"region_margin_m", r.region_margin_m},
                    {"prediction_error_m", std::isfinite(r.prediction_error_m) ? json(r.prediction_error_m) : json()}});
    }
    rec["views"] = vj;
    rec["metrics"] = m;
    trials.push_back(rec);
    csv << t << ',' << s.seed << ',' << run.ok << ',' << CsvField(run.message) << ',' << used << ',' << run.poses_replaced
        << ',' << run.jogs;
    for (const std::string& k : keys) {
      const double v = m.count(k) ? m[k] : NAN;
      csv << ',' << v;
      if (std::isfinite(v)) col[k].push_back(v);
    }
    csv << ',' << run.wall_s << '\n';
    csv_file.Flush();
    if (a.study.trials == 1) {
      std::cout << (run.ok ? "calibrated" : "calibration failed: " + run.message) << "\n";
      for (const auto& [k, v] : m) std::cout << "  " << k << " = " << v << "\n";
    }
  }
  // the study's summary: RMSE over trials of each error, range of the residuals
  json summary = {{"trials", a.study.trials}, {"ok", ok_count}};
  for (const auto& [k, v] : col) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    summary[k] = {{"rms", Rms(v)}, {"min", *lo}, {"max", *hi}, {"n", v.size()}};
  }
  csv_file.Commit();
  WriteFileAtomically(dir + "/calibration_summary.json", summary.dump(2) + "\n");
  WriteFileAtomically(dir + "/calibration_trials.json", trials.dump(1) + "\n");
  std::cout << ok_count << " of " << a.study.trials << " calibrations succeeded\n";
  for (const auto& [k, v] : col)
    std::cout << "  " << std::left << std::setw(30) << k << " rms " << Rms(v) << "  [" << *std::min_element(v.begin(), v.end())
              << ", " << *std::max_element(v.begin(), v.end()) << "]\n";
  std::cout << "wrote " << dir << "/calibration_trials.{csv,json}, calibration_summary.json"
            << (a.pictures ? ", segmentation_*.png, icp_*.png" : "") << "\n";
}

const Register reg{{"calibrate",
                    "Robot–OCT–needle calibration in the simulated world, graded against its ground truth",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddStudyOptions(sub, &a->study, "trial", 1, false, true);
                      sub->add_option("--views", a->views, "m, the desired poses (default: calibration.views)")
                          ->check(CLI::Range(3, 100));
                      sub->add_option("--validation", a->validation, "poses at which the calibrated tip is checked")
                          ->capture_default_str()->check(CLI::Range(1, 10000));
                      sub->add_flag("!--no-pictures", a->pictures, "skip the segmentation and ICP pictures");
                      sub->add_flag("--ply", a->ply, "also write the pictured views' segmented clouds (PLY, mm, in O)");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
