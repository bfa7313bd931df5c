// octsuture wound-analysis: the wound analysis (top layer by AMAL or by the
// shortest path, levelling, keypoints) on synthetic B-scans of random wounds
// across the paper's range, graded against the simulated world's rest shape.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include "common.h"
#include "octsuture/output_file.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/oct/picture.h"
#include "octsuture/perception/wound_analysis.h"
#include "octsuture/progress.h"
#include "sim/insertion.h"
#include "sim/world.h"
#include "sim/wound_truth.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  StudyArgs study;
  int bscans = 10;
  std::string materials = "both";
  std::vector<double> undercut;  // lip, depth (m)
  int pictures = 4;
  int total = 0;  // > 0: stop once this many B-scans are analysed
  double tolerance_m = 50e-6;
  double mesh_m = 25e-6;
};

struct Grade {
  bool ok = false;
  double start_m = NAN, end_m = NAN, deepest_m = NAN, depth_error_m = NAN;
  double start_thr_m = NAN, end_thr_m = NAN;
  Eigen::Vector3d start_d = Eigen::Vector3d::Constant(NAN), end_d = Eigen::Vector3d::Constant(NAN);
  bool success = false, paper_success = false;
};

Grade GradeAnalysis(const WoundAnalysis& w, const sim::TrueWoundProfile& t, double tol, double deep_tol) {
  Grade g;
  g.ok = w.ok;
  if (!w.ok) return g;
  g.start_d = w.start.p_O - t.start_O;
  g.end_d = w.end.p_O - t.end_O;
  g.start_m = (w.start.p_O - t.start_O).norm();
  g.end_m = (w.end.p_O - t.end_O).norm();
  g.deepest_m = t.DeepestDistance(w.deepest.p_O, deep_tol);
  g.depth_error_m = w.depth_m - t.depth_m;
  g.start_thr_m = (w.start_threshold.p_O - t.start_O).norm();
  g.end_thr_m = (w.end_threshold.p_O - t.end_O).norm();
  g.success = g.start_m <= tol && g.end_m <= tol && g.deepest_m <= tol;
  g.paper_success = g.start_thr_m <= tol && g.end_thr_m <= tol && g.deepest_m <= tol;
  return g;
}

void DrawAnalysis(Picture& pic, const WoundAnalysis& w, const Rgb& path_colour) {
  pic.Polyline([&] {
    std::vector<Eigen::Vector2d> p;
    for (const auto& q : w.path_px) p.emplace_back(q.x(), q.y());
    return p;
  }(), path_colour, 1.0);
  if (w.smooth_m.empty()) return;
  std::vector<Eigen::Vector2d> smooth;
  for (size_t i = 0; i < w.smooth_m.size(); i += 2) {
    const Eigen::Vector3d p = w.LtoO({w.x0_m + static_cast<double>(i) * w.step_m, w.smooth_m[i]});
    const Eigen::Vector3d d = p - w.origin_O;
    smooth.emplace_back(d.dot(w.along_O) / w.step_m, d.dot(w.depth_O) / w.depth_pixel_m);
  }
  pic.Polyline(smooth, {0, 0, 0}, 2.0);
  if (!w.ok) return;
  pic.Dot(w.start.ascan, w.start.depth_px, 5, kGreen);
  pic.Dot(w.end.ascan, w.end.depth_px, 5, kGreen);
  pic.Dot(w.deepest.ascan, w.deepest.depth_px, 5, kRed);
}

void Run(const Args& a) {
  const Scenario base = LoadFromArgs(a.common);
  const std::string dir = PrepareOutDir(a.common, "wound-analysis", base);
  const bool undercut = a.undercut.size() == 2;
  if (!a.undercut.empty() && !undercut) throw std::invalid_argument("--undercut takes LIP,DEPTH (m)");
  std::vector<std::string> materials;
  if (a.materials == "both") materials = {"phantom", "porcine_skin"};
  else materials = {a.materials};
  OutputFile csv_file(dir + "/wound_analysis.csv");
  std::ostream& csv = csv_file.stream();
  csv << "wound,bscan,seed,material,shape,width_m,depth_m,roll_rad,pitch_rad,z_T_m,true_depth_m";
  const LayerSearch searches[2] = {LayerSearch::kAmal, LayerSearch::kShortestPath};
  for (LayerSearch m : searches) {
    const std::string p = LayerSearchName(m);
    for (const char* c : {"ok", "success", "paper_success", "start_err_m", "end_err_m", "deepest_err_m",
                          "depth_err_m", "start_dx_m", "start_dy_m", "end_dx_m", "end_dy_m", "start_threshold_err_m", "end_threshold_err_m", "settled_nodes", "time_ms", "message"})
      csv << ',' << p << '_' << c;
  }
  csv << "\n" << std::setprecision(9);
  struct Tally {
    int n = 0, ok = 0, success = 0, paper = 0;
    std::vector<double> start, end, deepest;
  };
  std::map<std::string, Tally> tally;  // "<method>", "<method>/<material>", "<method>/<shape>"
  int pictures = 0, failure_pictures = 0, skipped = 0, analysed = 0, wounds = 0;
  const size_t planned = a.total > 0 ? static_cast<size_t>(a.total) : static_cast<size_t>(a.study.trials) * a.bscans;
  Progress progress("wound-analysis", planned);
  auto progress_done = [&] { return a.total > 0 ? static_cast<size_t>(analysed) : static_cast<size_t>(analysed + skipped); };
  for (int i = a.study.start; i < a.study.start + a.study.trials && (a.total <= 0 || analysed < a.total); ++i) {
    ++wounds;
    Scenario s = TrialScenario(base, a.study, i);
    s.tissue.material = materials[static_cast<size_t>(i) % materials.size()];
    s.tissue.mesh.fine_spacing_m = std::min(s.tissue.mesh.fine_spacing_m, a.mesh_m);
    sim::World world(s, a.common.scenario_path);
    const sim::TrialTruth& truth = world.truth();
    sim::Tissue& tissue = world.tissue();
    if (undercut) {
      sim::ApplyUndercut(tissue, a.undercut[0], a.undercut[1]);
      world.scene().SyncTissue(tissue);
    }
    // the arm turned away, so that only the tissue is imaged
    JointVector q_away = s.robot.q_home_rad;
    q_away[0] += 1.0;
    world.scene().SetJointPositions(q_away);
    sim::SimOctScanner& scanner = world.scanner();
    const Pose X_OT = truth.X_WO.inverse() * tissue.X_WT();
    for (int k = 0; k < a.bscans && (a.total <= 0 || analysed < a.total); ++k) {
      // B-scans along x_O across the wound, centred on it, spread over ±2 mm of
      // its length (where the mesh is fine)
      const double z_T = a.bscans > 1 ? -2e-3 + 4e-3 * k / (a.bscans - 1) : 0.0;
      const Eigen::Vector3d c_O = X_OT * Eigen::Vector3d(tissue.wound().CentreX(z_T), 0.0, z_T);
      const ScanPattern pat = ScanPattern::Bscan(c_O.x(), c_O.z(), 0.0, s.oct.field_of_view_m.x(), s.oct.samples.x());
      sim::TrueWoundProfile t = sim::TrueWoundAlongBscan(tissue, truth.X_WO, pat, undercut ? a.undercut[0] : 0.0);
      if (undercut) sim::TraceRims(t, scanner, pat);
      // the wound must lie in the imaged depth, clear of the zero-delay band
      // (the operator sets the scanner so; here its placement error can put
      // the wound out of view)
      const double depth_range = s.oct.samples.y() * SweepModel::FromScenario(s.oct).depth_pixel_m;
      std::string why = t.message;
      if (t.ok && std::min(t.start_O.y(), t.end_O.y()) < 0.3e-3) why = "a rim lies within 0.3 mm of zero delay";
      if (t.ok && t.deepest_O.y() > depth_range - 0.15e-3) why = "the wound's floor lies below the imaged depth";
      if (!why.empty()) {
        ++skipped;
        std::cerr << "wound " << i << " B-scan " << k << " skipped: " << why << "\n";
        progress.Update(progress_done());
        continue;
      }
      ++analysed;
      const Volume8 v = ScanVolume(scanner, pat, ProcessorConfig::FromScenario(s.oct), truth.X_WO);
      csv << i << ',' << k << ',' << s.seed << ',' << s.tissue.material << ',' << s.wound.shape << ',' << s.wound.width_m
          << ',' << s.wound.depth_m << ',' << s.scene.tissue_block.rpy_rad.x() << ',' << s.scene.tissue_block.rpy_rad.y()
          << ',' << z_T << ',' << t.depth_m;
      WoundAnalysis results[2];
      Grade grades[2];
      for (int m = 0; m < 2; ++m) {
        WoundAnalysisOptions opt = s.wound_analysis;  // the scenario's thresholds; both searches compared
        opt.search = searches[m];
        const auto t0 = std::chrono::steady_clock::now();
        results[m] = AnalyzeWound(v, 0, opt);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        const Grade g = GradeAnalysis(results[m], t, a.tolerance_m, 10e-6);
        grades[m] = g;
        std::string msg = results[m].message;
        for (char& ch : msg)
          if (ch == ',' || ch == '"') ch = ';';
        csv << ',' << g.ok << ',' << g.success << ',' << g.paper_success << ',' << g.start_m << ',' << g.end_m << ','
            << g.deepest_m << ',' << g.depth_error_m << ',' << g.start_d.x() << ',' << g.start_d.y() << ','
            << g.end_d.x() << ',' << g.end_d.y() << ',' << g.start_thr_m << ',' << g.end_thr_m << ','
            << results[m].settled_nodes << ',' << ms << ",\"" << msg << '"';
        for (const std::string& key : {std::string(LayerSearchName(searches[m])),
                                       std::string(LayerSearchName(searches[m])) + "/" + s.tissue.material,
                                       std::string(LayerSearchName(searches[m])) + "/" + s.wound.shape}) {
          Tally& T = tally[key];
          ++T.n;
          T.ok += g.ok;
          T.success += g.success;
          T.paper += g.paper_success;
          if (g.ok) T.start.push_back(g.start_m), T.end.push_back(g.end_m), T.deepest.push_back(g.deepest_m);
        }
      }
      csv << "\n";
    csv_file.Flush();
      const bool failed = !grades[0].success || !grades[1].success;
      if (pictures < a.pictures || (failed && failure_pictures < 30)) {
        const std::vector<std::uint8_t> img = BscanImage(v, 0);
        Picture pic(img.data(), v.depth, v.ascans);
        DrawAnalysis(pic, results[1], kCyan);
        DrawAnalysis(pic, results[0], kYellow);
        for (const Eigen::Vector3d& p : {t.start_O, t.end_O, t.deepest_O}) {
          const Eigen::Vector3d d = p - results[0].origin_O;
          pic.Cross(d.dot(results[0].along_O) / pat.LateralStep_m(), d.y() / v.depth_pixel_m, 6, kWhite);
        }
        std::ostringstream name;
        name << dir << "/bscan_w" << i << "_b" << k << (failed ? "_failed" : "") << ".png";
        pic.Write(name.str());
        (failed && pictures >= a.pictures ? failure_pictures : pictures)++;
      }
      progress.Update(progress_done());
    }
  }
  progress.Finish();
  auto worst = [](const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m = std::max(m, x);
    return v.empty() ? NAN : m;
  };
  nlohmann::json j = {{"wounds", wounds},
                      {"analysed_bscans", analysed},
                      {"bscans_per_wound", a.bscans},
                      {"skipped_bscans", skipped},
                      {"tolerance_m", a.tolerance_m},
                      {"mesh_fine_spacing_m", a.mesh_m},
                      {"undercut", undercut ? nlohmann::json{{"lip_m", a.undercut[0]}, {"depth_m", a.undercut[1]}} : nlohmann::json()}};
  for (const auto& [key, T] : tally)
    j["results"][key] = {{"bscans", T.n},
                         {"analysed", T.ok},
                         {"success", T.success},
                         {"success_rate", T.n ? static_cast<double>(T.success) / T.n : NAN},
                         {"paper_threshold_points_success", T.paper},
                         {"start_rms_m", Rms(T.start)}, {"end_rms_m", Rms(T.end)}, {"deepest_rms_m", Rms(T.deepest)},
                         {"start_max_m", worst(T.start)}, {"end_max_m", worst(T.end)}, {"deepest_max_m", worst(T.deepest)}};
  csv_file.Commit();
  WriteFileAtomically(dir + "/wound_analysis.json", j.dump(2) + "\n");
  std::cout << std::fixed << std::setprecision(1);
  for (LayerSearch m : searches) {
    const Tally& T = tally[LayerSearchName(m)];
    std::cout << std::setw(14) << LayerSearchName(m) << ": " << T.success << " / " << T.n << " B-scans with start, end and deepest point within "
              << a.tolerance_m * 1e6 << " um (" << (T.n ? 100.0 * T.success / T.n : 0.0) << " %); the paper's threshold points: "
              << T.paper << "; RMS start " << Rms(T.start) * 1e6 << ", end " << Rms(T.end) * 1e6 << ", deepest "
              << Rms(T.deepest) * 1e6 << " um\n";
  }
  std::cout << "wrote " << dir << "/wound_analysis.csv, wound_analysis.json and bscan_*.png\n";
}

const Register reg{{"wound-analysis",
                    "Wound analysis (AMAL and shortest path) on synthetic B-scans of random wounds, graded against the rest shape",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      AddStudyOptions(sub, &a->study, "wound", 1, true, false);
                      sub->add_option("--bscans", a->bscans, "B-scans per wound, spread over 4 mm of its length")
                          ->capture_default_str()->check(CLI::Range(1, 1000));
                      sub->add_option("--materials", a->materials, "both (alternating), phantom or porcine_skin")
                          ->capture_default_str()->check(CLI::IsMember({"both", "phantom", "porcine_skin"}));
                      sub->add_option("--undercut", a->undercut, "undercut walls: LIP,DEPTH (m): the rims hang LIP over the wound, fading to nothing at DEPTH")
                          ->delimiter(',')->expected(2);
                      sub->add_option("--pictures", a->pictures, "B-scan pictures to write (failures are drawn too, up to 30)")
                          ->capture_default_str()->check(CLI::NonNegativeNumber);
                      sub->add_option("--total", a->total, "stop once this many B-scans are analysed (B-scans whose wound is out of view do not count)")
                          ->check(CLI::NonNegativeNumber);
                      sub->add_option("--tolerance", a->tolerance_m, "success: every keypoint within this of the truth (m)")
                          ->capture_default_str()->check(CLI::PositiveNumber);
                      sub->add_option("--mesh", a->mesh_m, "the tissue's fine mesh spacing for these scans (m): the imaged surface follows the rest shape to within it")
                          ->capture_default_str()->check(CLI::PositiveNumber);
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
