// Synthetic OCT of the simulated world: shadow under the needle, optical
// depth stretched by the tissue's group index, and one code path for live
// and recorded spectra.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/oct_sim.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/oct/oct.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/world.h"
#include "test_util.h"

namespace octsuture::sim {
namespace {

constexpr double kNeedleDepth_m = 1.0e-3;   // the tip segment's axis below the surface
constexpr double kDepthTol_px = 2.0;        // peaks located to within two depth pixels
constexpr double kShadowExcess_db = 2.0;     // under the needle: within this of the noise floor
constexpr double kTissueAboveFloor_db = 8.0;  // beside it, the tissue at the same depths stands above it

// the simulated world with a needle posed in it
struct NeedleWorld {
  Scenario s;
  World world;
  const Workcell& w;
  const TrialTruth& truth;
  Tissue& tissue;
  Scene& scene;
  Eigen::Vector2d lateral;  // where the beam meets the needle's tip segment, O
  double y_surface_O = 0.0;
  static Scenario Make(const std::string& geometry = "telecentric") {
    Scenario s = octsuture::testing::ExactBench({});
    s.oct.optics.geometry = geometry;
    // the fan test reads the surface's exact height (a smooth surface square
    // to the beam would clip the ADC, which the other tests do not want)
    if (geometry == "fan") s.tissue.roughness_rms_m = 0.0;
    s.errors.grasp = false;
    s.oct.placement_error.position_m = 0.0;
    s.oct.placement_error.angle_rad = 0.0;
    s.tissue.mesh.fine_spacing_m = 0.5e-3;
    s.tissue.material = "phantom";
    return s;
  }
  explicit NeedleWorld(const std::string& geometry = "telecentric")
      : s(Make(geometry)), world(s, "(test)"), w(world.workcell()), truth(world.truth()), tissue(world.tissue()),
        scene(world.scene()) {
    // beside the wound, on the flat
    lateral = Eigen::Vector2d(0.5 * s.oct.field_of_view_m.x() + s.wound.width_m, 0.5 * s.oct.field_of_view_m.z());
    y_surface_O = SurfaceDepthO(lateral);
  }
  // where the vertical beam at `lat` meets the rest surface (y_O), by bisection
  double SurfaceDepthO(const Eigen::Vector2d& lat) const {
    const Pose X_TO = tissue.X_WT().inverse() * truth.X_WO;
    auto inside = [&](double y) {
      const Eigen::Vector3d p = X_TO * Eigen::Vector3d(lat.x(), y, lat.y());
      return p.y() < tissue.wound().TopHeight(p.x(), p.z());
    };
    double a = 0.0, b = s.oct.field_of_view_m.y();
    for (int i = 0; i < 60; ++i) ((inside(0.5 * (a + b))) ? b : a) = 0.5 * (a + b);
    return 0.5 * (a + b);
  }
  // the needle's tip segment level, pointing along x_O, its axis kNeedleDepth_m
  // under the surface at `lateral`, the body curving up out of the tissue
  void PoseNeedle() {
    Pose X_ON = Pose::Identity();
    X_ON.linear().col(0) = Eigen::Vector3d::UnitX();
    X_ON.linear().col(1) = -Eigen::Vector3d::UnitY();
    X_ON.linear().col(2) = -Eigen::Vector3d::UnitZ();
    const double L = s.needle.tip_length_m;
    X_ON.translation() = Eigen::Vector3d(lateral.x() - 0.5 * L, y_surface_O + kNeedleDepth_m, lateral.y());
    JointVector q;
    const IkSummary ik = SolveIk(w.robot, w.tool_link, truth.X_EN, truth.X_WO * X_ON, s.robot.q_home_rad, &q, s.ik);
    ASSERT_TRUE(ik.converged) << ik.message;
    scene.SetJointPositions(q);
  }
};

TEST(OctScene, NoTissueSignalBelowTheNeedleAndDepthStretchedByTheGroupIndex) {
  NeedleWorld world;
  ASSERT_NO_FATAL_FAILURE(world.PoseNeedle());
  SimOctScanner scanner(world.s, world.scene, world.tissue, world.truth.X_WO);
  // the beam's own account: metal, then nothing
  const BeamEvents ev = scanner.Trace(world.lateral);
  ASSERT_TRUE(ev.shadowed_by_metal);
  for (const auto& sc : ev.scatters) EXPECT_LE(sc.delay1_m, ev.metal_delay_m + 1e-12);
  // a B-scan across the needle (along z_O, on the flat beside the wound), 25 um spacing
  const int n = 401, mid = n / 2;
  const ScanPattern p = ScanPattern::Bscan(world.lateral.x(), world.lateral.y(), 0.5 * M_PI, 10e-3, n);
  ProcessorConfig pc = ProcessorConfig::FromScenario(world.s.oct);
  const Volume8 v = ScanVolume(scanner, p, pc, world.w.X_WO);
  const double dz = v.depth_pixel_m;
  // the surface and the needle's top in the middle A-scan
  auto peak_in = [&](int a, int d0, int d1) {
    int best = d0;
    for (int d = d0; d < d1; ++d)
      if (v.at(d, a, 0) > v.at(best, a, 0)) best = d;
    return best;
  };
  // (past the first bins: a clipped A-scan's lost mean lands at zero delay)
  const int surf = peak_in(mid, 20, static_cast<int>((world.y_surface_O + 0.2e-3) / dz));
  EXPECT_NEAR(surf, world.y_surface_O / dz, kDepthTol_px);
  const int metal = peak_in(mid, surf + 20, v.depth);
  const double n_g = world.s.materials.phantom.group_index;
  const double geometric = kNeedleDepth_m - 0.25 * world.s.needle.width_m;  // to the tip capsule's top
  EXPECT_NEAR((metal - surf) * dz, n_g * geometric, kDepthTol_px * dz)
      << "optical depth " << (metal - surf) * dz * 1e3 << " mm, geometric " << geometric * 1e3 << " mm";
  // under the needle: no tissue; 1 mm to the side, tissue at the same depths.
  // (The middle A-scan meets the needle's top square on: its specular return
  // clips the ADC and streaks the whole A-scan — the saturation artefact —
  // so the shadow is read 75 um off the ridge, where the metal's return is
  // diffuse.)
  const double per_level = (pc.db_max - pc.db_min) / 255.0;
  auto mean_db = [&](int a, int d0, int d1) {
    double sum = 0;
    for (int d = d0; d < d1; ++d) sum += v.at(d, a, 0);
    return sum / (d1 - d0) * per_level;
  };
  const int d0 = metal + 30, d1 = std::min(v.depth, metal + 200);
  ASSERT_GT(d1 - d0, 50);
  for (int a : {mid - 3, mid + 3}) {
    const double floor_db = mean_db(a, 50, surf - 30);  // the air above the tissue: noise alone
    EXPECT_LT(mean_db(a, d0, d1) - floor_db, kShadowExcess_db) << "A-scan " << a << " under the needle";
    EXPECT_GT(mean_db(0, d0, d1) - floor_db, kTissueAboveFloor_db) << "tissue beside the needle, at the same depths";
  }
}

TEST(OctScene, RecordedSpectraReplayToTheSameVolume) {
  NeedleWorld world;
  SimOctScanner scanner(world.s, world.scene, world.tissue, world.truth.X_WO);
  const ScanPattern p = ScanPattern::Region(3e-3, 6e-3, 4e-3, 5e-3, 30, 4);
  const ProcessorConfig pc = ProcessorConfig::FromScenario(world.s.oct);
  const std::string path = (std::filesystem::temp_directory_path() / "octsuture_replay_test.octraw").string();
  RawWriter raw(path, scanner.sweep(), p);
  RecordingScanner rec(&scanner, &raw);
  const Volume8 live = ScanVolume(rec, p, pc, world.w.X_WO);
  raw.Close();
  RawReplayScanner replay(path);
  const Volume8 again = ScanVolume(replay, p, pc, world.w.X_WO);
  ASSERT_EQ(live.voxels.size(), again.voxels.size());
  EXPECT_TRUE(live.voxels == again.voxels);
  // and the volume is not empty: the tissue is in it
  EXPECT_GT(*std::max_element(live.voxels.begin(), live.voxels.end()), 100);
  // NRRD round trip
  const std::string nrrd = (std::filesystem::temp_directory_path() / "octsuture_replay_test.nrrd").string();
  WriteNrrd(nrrd, live);
  const Volume8 back = ReadNrrd(nrrd);
  EXPECT_EQ(back.depth, live.depth);
  EXPECT_EQ(back.ascans, live.ascans);
  EXPECT_EQ(back.bscans, live.bscans);
  EXPECT_TRUE(back.voxels == live.voxels);
  EXPECT_LT((back.X_WO.matrix() - live.X_WO.matrix()).cwiseAbs().maxCoeff(), 1e-15);
}

// the simulated scanner hands each B-scan's sums over with it (RawSums):
// they are the sums of the spectra it delivers, and the processor makes the
// same bytes with them as it does reading the spectra itself, over the
// needle in air (most A-scans flagged noise-only) and over the tissue
TEST(OctScene, TheScannersSumsAreItsSpectrasAndLeaveTheImageAsItIs) {
  NeedleWorld world;
  SimOctScanner scanner(world.s, world.scene, world.tissue, world.truth.X_WO);
  const ProcessorConfig pc = ProcessorConfig::FromScenario(world.s.oct);
  const int n = scanner.sweep().k_samples;
  for (bool tissue : {false, true}) {
    scanner.set_image_tissue(tissue);
    const ScanPattern p = ScanPattern::Region(2e-3, 8e-3, 4e-3, 5e-3, 200, 3);
    AscanProcessor with(scanner.sweep(), pc), without(scanner.sweep(), pc);
    long flagged = 0;
    int bscans = 0;
    scanner.Acquire(p, [&](int, const std::uint16_t* spectra, int ascans, const std::uint8_t* noise_only) {
      ++bscans;
      const RawSums* sums = scanner.DeliveredSums();
      ASSERT_NE(sums, nullptr);
      std::vector<std::uint32_t> all(n, 0), fl(n, 0);
      for (int a = 0; a < ascans; ++a) {
        flagged += noise_only[a] != 0;
        for (int i = 0; i < n; ++i) {
          all[i] += spectra[static_cast<size_t>(a) * n + i];
          if (noise_only[a]) fl[i] += spectra[static_cast<size_t>(a) * n + i];
        }
      }
      EXPECT_TRUE(std::equal(all.begin(), all.end(), sums->all));
      EXPECT_TRUE(std::equal(fl.begin(), fl.end(), sums->flagged));
      std::vector<std::uint8_t> a(static_cast<size_t>(ascans) * pc.depth_samples), b(a.size());
      with.Process(spectra, ascans, a.data(), noise_only, sums);
      without.Process(spectra, ascans, b.data(), noise_only);
      EXPECT_TRUE(a == b) << (tissue ? "over the tissue" : "in air");
    });
    EXPECT_EQ(bscans, p.bscans);
    EXPECT_EQ(scanner.DeliveredSums(), nullptr);  // (only while the sink has a B-scan)
    if (!tissue) {
      EXPECT_GT(flagged, 3 * AscanProcessor::kMinNoiseOnly) << "the air's A-scans are flagged";
      EXPECT_GT(with.noise_floor_ascans(), 0);
    }
  }
}

TEST(OctScene, FanBeamsMeetAFlatSurfaceAtTheirSlantDistance) {
  NeedleWorld world("fan");
  SimOctScanner scanner(world.s, world.scene, world.tissue, world.truth.X_WO);
  const auto& op = world.s.oct.optics;
  const Eigen::Vector3d pivot(0.5 * world.s.oct.field_of_view_m.x(), -op.fan_pivot_m, 0.5 * world.s.oct.field_of_view_m.z());
  // along the flat beside the wound, out to 4 mm off the scan's centre
  for (double dz : {-4e-3, -2e-3, 0.0, 2e-3, 4e-3}) {
    const Eigen::Vector2d lat(world.lateral.x(), world.lateral.y() + dz);
    const BeamEvents ev = scanner.Trace(lat);
    ASSERT_GT(ev.surface_delay_m, 0.0);
    // the beam from the pivot through (x, 0, z) meets the plane y = y_s at
    // t = (y_s + pivot height) / pivot height of the way; zero delay is the
    // sphere of radius fan_pivot about the pivot
    const Eigen::Vector3d q(lat.x(), 0.0, lat.y());
    const double t = (world.y_surface_O + op.fan_pivot_m) / op.fan_pivot_m;
    const double expected = t * (q - pivot).norm() - op.fan_pivot_m;
    EXPECT_NEAR(ev.surface_delay_m, expected, 1e-7) << "dz = " << dz;
  }
}

// errors.scanner_geometry: each beam leaves the fan's pivot toward the place
// the galvanometers' errors move its commanded lateral to; the tissue's entry
// point, projected from the pivot onto the zero-delay plane, lands there
TEST(OctScene, TheGalvanometersErrorsMoveEachBeamToItsPredictedPlace) {
  NeedleWorld world("fan");
  Scenario s = world.s;
  s.errors.scanner_geometry = true;
  s.oct.optics.geometry = "telecentric";  // the switch makes the fan itself
  constexpr double kNonlinearity = 0.01, kSkew_rad = 0.02;  // larger than the defaults, to be seen
  constexpr double kPlaceTol_m = 1e-9;
  s.oct.galvo.nonlinearity = kNonlinearity;
  s.oct.galvo.axis_skew_rad = kSkew_rad;
  SimOctScanner scanner(s, world.scene, world.tissue, world.truth.X_WO);
  const double fx = s.oct.field_of_view_m.x(), fz = s.oct.field_of_view_m.z(), h = s.oct.optics.fan_pivot_m;
  const Eigen::Vector3d pivot(0.5 * fx, -h, 0.5 * fz);
  const Pose X_OT = world.truth.X_WO.inverse() * world.tissue.X_WT();
  int seen = 0;
  for (double a : {0.0, 0.25, 0.5, 0.9, 1.0}) {
    for (double b : {0.0, 0.1, 0.5, 1.0}) {
      const Eigen::Vector2d cmd(a * fx, b * fz);
      // the edge of the field is off by the nonlinearity times the field
      const double u = 2.0 * a - 1.0, v = 2.0 * b - 1.0;
      const double z_true = cmd.y() + kNonlinearity * fz * v * v * v;
      const double x_true = cmd.x() + kNonlinearity * fx * u * u * u + kSkew_rad * (z_true - 0.5 * fz);
      const Eigen::Vector2d mapped = scanner.TrueLateral(cmd);
      EXPECT_NEAR(mapped.x(), x_true, 1e-15) << a << ", " << b;
      EXPECT_NEAR(mapped.y(), z_true, 1e-15) << a << ", " << b;
      const BeamEvents ev = scanner.Trace(cmd);
      if (ev.scatters.empty() || ev.shadowed_by_metal) continue;  // under the needle
      const Eigen::Vector3d p0 = X_OT * ev.scatters.front().p0_T;
      const Eigen::Vector3d q = pivot + (p0 - pivot) * (h / (p0.y() + h));
      EXPECT_NEAR(q.x(), x_true, kPlaceTol_m) << a << ", " << b;
      EXPECT_NEAR(q.z(), z_true, kPlaceTol_m) << a << ", " << b;
      ++seen;
    }
  }
  EXPECT_GE(seen, 16);
  // with the switch off the raster is the commanded one
  Scenario off = s;
  off.errors.scanner_geometry = false;
  SimOctScanner exact(off, world.scene, world.tissue, world.truth.X_WO);
  EXPECT_EQ(exact.TrueLateral(Eigen::Vector2d(0.0, fz)), Eigen::Vector2d(0.0, fz));
}

}  // namespace
}  // namespace octsuture::sim
