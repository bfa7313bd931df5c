// octsuture scan: synthetic OCT of the simulated world (or the replay of a
// recorded raw-spectra file) through the A-scan processor: NRRD volume,
// B-scan and projection PNGs, optionally the raw spectra.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "common.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"
#include "octsuture/oct/oct.h"
#include "octsuture/progress.h"
#include "sim/insertion.h"
#include "sim/world.h"

namespace octsuture::cli {
namespace {

struct Args {
  CommonArgs common;
  std::string pattern = "volume";
  std::string pose = "over-wound";
  std::vector<double> needle_at;  // N's origin in the nominal O (m)
  std::vector<double> bscan;   // x, z, angle, length
  std::vector<double> region;  // x0, x1, z0, z1
  int ascans = 0, bscans = 0;
  bool reduced = false, raw = false, no_tissue = false;
  std::string replay;
  double during_stitch_s = -1.0;
};

void Run(const Args& a) {
  Scenario s = LoadFromArgs(a.common);
  ApplyReduced(a.reduced, &s);
  const std::string dir = PrepareOutDir(a.common, "scan", s, {a.replay});
  const Workcell w = Workcell::FromScenario(s, a.common.scenario_path);
  const ProcessorConfig pc = ProcessorConfig::FromScenario(s.oct);
  ScanPattern pattern = ScanPattern::Volume(s.oct);
  if (a.pattern == "bscan") {
    const std::vector<double> b = a.bscan.empty() ? std::vector<double>{0.5 * s.oct.field_of_view_m.x(), 0.5 * s.oct.field_of_view_m.z(), 0.0, s.oct.field_of_view_m.x()} : a.bscan;
    pattern = ScanPattern::Bscan(b[0], b[1], b[2], b[3], a.ascans > 0 ? a.ascans : s.oct.samples.x());
  } else if (a.pattern == "region") {
    if (a.region.size() != 4) throw std::runtime_error("--pattern region needs --region X0 X1 Z0 Z1 (m, in O)");
    pattern = ScanPattern::Region(a.region[0], a.region[1], a.region[2], a.region[3], a.ascans > 0 ? a.ascans : 200,
                                  a.bscans > 0 ? a.bscans : 200);
  } else {
    if (a.ascans > 0) pattern.ascans = a.ascans;
    if (a.bscans > 0) pattern.bscans = a.bscans;
  }
  std::unique_ptr<OctScanner> scanner;
  std::unique_ptr<sim::World> world;  // kept alive while its scanner images it
  if (!a.replay.empty()) {
    auto replay = std::make_unique<RawReplayScanner>(a.replay);
    pattern = replay->pattern();
    scanner = std::move(replay);
    std::cout << "replaying " << a.replay << ": " << pattern.Describe() << "\n";
  } else {
    world = std::make_unique<sim::World>(s, a.common.scenario_path);
    JointVector q = s.robot.q_home_rad;
    if (a.pose == "over-wound" && a.during_stitch_s < 0.0) {
      Pose X_ON = w.NominalX_ON(s);
      // by default 1 mm above the tissue's nominal surface, over the wound
      X_ON.translation().y() = s.oct.field_of_view_m.y() * 0.35 - 1.0e-3;
      if (a.needle_at.size() == 3) X_ON.translation() = Eigen::Vector3d(a.needle_at[0], a.needle_at[1], a.needle_at[2]);
      const IkSummary ik = SolveIk(w.robot, w.tool_link, world->truth().X_EN, w.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
      if (!ik.converged) throw std::runtime_error("scan: the over-wound pose is out of reach: " + ik.message);
    }
    world->scene().SetJointPositions(q);
    world->scanner().set_image_tissue(!a.no_tissue);
    std::cout << "scanning the simulated world (" << a.pose << "): " << pattern.Describe() << "\n";
  }
  OctScanner& input = world ? static_cast<OctScanner&>(world->scanner()) : *scanner;
  std::unique_ptr<RawWriter> raw;
  // (never over the recording replayed: PrepareOutDir refuses a folder holding it)
  if (a.raw) raw = std::make_unique<RawWriter>(dir + "/spectra.octraw", input.sweep(), pattern);
  // record the raw spectra on the way through, if asked
  RecordingScanner source(&input, raw.get());
  Progress progress("scan", pattern.bscans);
  double wall = 0.0;
  Volume8 v;
  auto scan = [&] {
    const auto t0 = std::chrono::steady_clock::now();
    v = ScanVolume(source, pattern, pc, w.X_WO, [&](int done, int) { progress.Update(done); });
    wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  if (a.during_stitch_s >= 0.0) {
    if (!world) throw std::runtime_error("--during-stitch needs the simulated world (not --replay)");
    // a scripted stitch; the scan is taken once the needle has been in the tissue this long
    double stitch_t0 = -1.0;
    bool taken = false;
    world->SetFrameCallback(0.02, [&](sim::Scene&, double t, const char* phase) {
      if (taken || std::string(phase) != "in tissue") return;
      if (stitch_t0 < 0.0) stitch_t0 = t;
      if (t - stitch_t0 < a.during_stitch_s) return;
      scan();
      taken = true;
    });
    std::cout << "running a scripted stitch; scanning " << a.during_stitch_s << " s after the needle enters\n";
    const sim::InsertionResult r = sim::RunInsertion(*world);
    if (!taken)
      throw std::runtime_error("--during-stitch: the stitch ended before " + std::to_string(a.during_stitch_s) + " s" +
                               (r.message.empty() ? std::string() : ": " + r.message));
  } else {
    scan();
  }
  progress.Finish();
  if (raw) raw->Close();
  std::cout << pattern.ascans * pattern.bscans << " A-scans in " << wall << " s ("
            << pattern.ascans * pattern.bscans / wall << " A-scans/s)\n";
  WriteNrrd(dir + "/volume.nrrd", v);
  if (pattern.kind != ScanPattern::Kind::kBscan) {
    const auto mip = DepthMip(v);
    WritePngGray(dir + "/mip.png", mip.data(), v.bscans, v.ascans);
    std::cout << "wrote " << dir << "/volume.nrrd (" << v.depth << " x " << v.ascans << " x " << v.bscans << ") and mip.png\n";
  }
  const int mid = v.bscans / 2;
  const auto img = BscanImage(v, mid);
  WritePngGray(dir + "/bscan.png", img.data(), v.depth, v.ascans);
  std::cout << "wrote " << dir << "/bscan.png (B-scan " << mid << ")";
  if (v.bscans > 1) {
    // and the B-scan with the most saturated voxels: through the needle, when it is in the volume
    int best = 0;
    size_t best_n = 0;
    for (int b = 0; b < v.bscans; ++b) {
      const auto* p0 = v.voxels.data() + static_cast<size_t>(b) * v.ascans * v.depth;
      const size_t n = static_cast<size_t>(std::count(p0, p0 + static_cast<size_t>(v.ascans) * v.depth, 255));
      if (n > best_n) best_n = n, best = b;
    }
    if (best_n > 0) {
      const auto bright = BscanImage(v, best);
      WritePngGray(dir + "/bscan_brightest.png", bright.data(), v.depth, v.ascans);
      std::cout << ", bscan_brightest.png (B-scan " << best << ")";
    }
  }
  if (raw) std::cout << " and spectra.octraw";
  std::cout << "\n";
}

const Register reg{{"scan", "Synthetic OCT of the simulated world (or --replay of raw spectra): NRRD, B-scan and MIP PNGs",
                    [](CLI::App* sub) {
                      auto a = std::make_shared<Args>();
                      AddCommonOptions(sub, &a->common);
                      sub->add_option("--pattern", a->pattern, "volume, bscan or region")->capture_default_str()
                          ->check(CLI::IsMember({"volume", "bscan", "region"}));
                      sub->add_option("--pose", a->pose, "robot pose: home, or over-wound (needle tip over the wound)")
                          ->capture_default_str()->check(CLI::IsMember({"home", "over-wound"}));
                      sub->add_option("--needle-at", a->needle_at, "over-wound: the needle frame's origin X Y Z in the nominal O (m; default over the wound, 1 mm above the tissue)")
                          ->expected(3);
                      sub->add_option("--bscan", a->bscan, "bscan: X Z ANGLE LENGTH (m, m, rad, m in O; default: across the middle)")
                          ->expected(4);
                      sub->add_option("--region", a->region, "region: X0 X1 Z0 Z1 (m in O)")->expected(4);
                      sub->add_option("--ascans", a->ascans, "A-scans per B-scan (default: the scenario's)")->check(CLI::PositiveNumber);
                      sub->add_option("--bscans", a->bscans, "B-scans (volume, region)")->check(CLI::PositiveNumber);
                      sub->add_flag("--reduced", a->reduced, "test resolution: 400 × 360 A-scans per volume");
                      sub->add_flag("--no-tissue", a->no_tissue, "image the needle and driver without the tissue block (calibration on the bare stage)");
                      sub->add_option("--during-stitch", a->during_stitch_s, "run a scripted stitch and scan this many seconds after the needle first enters the tissue")
                          ->check(CLI::NonNegativeNumber);
                      sub->add_flag("--raw", a->raw, "also write the raw spectra (spectra.octraw)");
                      sub->add_option("--replay", a->replay, "process a recorded spectra.octraw instead of scanning");
                      sub->callback([a] { Run(*a); });
                    }}};

}  // namespace
}  // namespace octsuture::cli
