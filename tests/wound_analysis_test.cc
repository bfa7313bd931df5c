// Wound analysis on drawn B-scans whose surface is known exactly: keypoints
// against the drawn rims and floor, the refusal of a B-scan without a wound,
// and the shortest path's shortcut across a deep wound that AMAL does not take.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "octsuture/perception/wound_analysis.h"

namespace octsuture {
namespace {

constexpr double kPixel = 5.39e-6, kStep = 12.5e-6;
constexpr int kDepth = 700, kAscans = 480;
constexpr double kKeypointTolerance = 20e-6;  // on clean drawn images (the study's criterion is 50 µm)

// A B-scan drawn from a surface depth y(x) (m below zero delay, x along the
// B-scan): air dark with faint noise, a bright surface line, speckle-like
// tissue below; wall_gain scales the tissue under steep parts (a dim wall).
Volume8 Draw(const std::function<double(double)>& y_of_x, std::uint64_t seed, double tissue_level = 110.0,
             const std::function<double(double)>& level_of_x = {}) {
  Volume8 v;
  v.depth = kDepth;
  v.ascans = kAscans;
  v.bscans = 1;
  v.depth_pixel_m = kPixel;
  v.pattern = ScanPattern::Bscan(0.5 * kStep * (kAscans - 1), 5e-3, 0.0, kStep * (kAscans - 1), kAscans);
  v.voxels.resize(static_cast<size_t>(kDepth) * kAscans);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int a = 0; a < kAscans; ++a) {
    const double ys = y_of_x(a * kStep) / kPixel;  // surface, in pixels
    const double level = level_of_x ? level_of_x(a * kStep) : tissue_level;
    for (int d = 0; d < kDepth; ++d) {
      double val = 6.0 * u(rng);
      const double dd = d - ys;
      val += 220.0 * std::exp(-0.5 * dd * dd / (1.2 * 1.2));  // the surface's return
      if (dd > 0.0) val += level * (0.4 + 1.2 * u(rng)) * std::exp(-dd * kPixel / 2.5e-3);
      v.voxels[static_cast<size_t>(a) * kDepth + d] = static_cast<std::uint8_t>(std::clamp(val, 0.0, 255.0));
    }
  }
  return v;
}

// a V wound in a tilted surface: rims at x_l and x_r on the line y0 + t·x, apex depth D below it
struct VWound {
  double y0 = 1.0e-3, tilt = 0.08, x_l = 2.0e-3, x_r = 4.2e-3, depth = 1.6e-3;
  double Level(double x) const { return y0 + tilt * x; }
  double Y(double x) const {
    const double xc = 0.5 * (x_l + x_r), hw = 0.5 * (x_r - x_l);
    const double u = std::abs(x - xc) / hw;
    return Level(x) + (u < 1.0 ? depth * (1.0 - u) * std::sqrt(1.0 + tilt * tilt) : 0.0);  // depth ⊥ the level
  }
};

Eigen::Vector3d PointO(const Volume8& v, double x, double y) {
  const Eigen::Vector3d p0 = v.PointO(0, 0, 0);
  return {p0.x() + x, y, p0.z()};
}

TEST(WoundAnalysis, VWoundKeypointsMatchTheDrawnRimsAndApex) {
  const VWound w;
  const Volume8 v = Draw([&](double x) { return w.Y(x); }, 7);
  for (LayerSearch search : {LayerSearch::kAmal, LayerSearch::kShortestPath}) {
    WoundAnalysisOptions o;
    o.search = search;
    const WoundAnalysis r = AnalyzeWound(v, 0, o);
    ASSERT_TRUE(r.ok) << LayerSearchName(search) << ": " << r.message;
    EXPECT_LT((r.start.p_O - PointO(v, w.x_l, w.Level(w.x_l))).norm(), kKeypointTolerance) << LayerSearchName(search);
    EXPECT_LT((r.end.p_O - PointO(v, w.x_r, w.Level(w.x_r))).norm(), kKeypointTolerance) << LayerSearchName(search);
    const double xc = 0.5 * (w.x_l + w.x_r);
    EXPECT_LT((r.deepest.p_O - PointO(v, xc, w.Y(xc))).norm(), 2.0 * kKeypointTolerance) << LayerSearchName(search);
    // the level follows the drawn tilt; the depth is the apex's below that line
    EXPECT_NEAR(std::tan(r.level_angle_rad), w.tilt, 2e-3);
    EXPECT_NEAR(r.depth_m, w.depth, 30e-6);
    EXPECT_NEAR(r.width_m, (w.x_r - w.x_l) * std::sqrt(1.0 + w.tilt * w.tilt), 2.0 * kKeypointTolerance);
  }
}

TEST(WoundAnalysis, ThePapersThresholdPointsLieOutsideAGentleWallsRim) {
  // the Gaussian's shoulder crosses the threshold before the rim; the
  // refinement brings the keypoint back to where the level meets the wall
  VWound w;
  w.x_l = 1.2e-3, w.x_r = 4.8e-3, w.depth = 1.2e-3, w.tilt = 0.0;  // wall slope 0.67
  const Volume8 v = Draw([&](double x) { return w.Y(x); }, 8);
  const WoundAnalysis r = AnalyzeWound(v, 0, {});
  ASSERT_TRUE(r.ok) << r.message;
  const Eigen::Vector3d rim = PointO(v, w.x_l, w.Level(w.x_l));
  EXPECT_GT(rim.x() - r.start_threshold.p_O.x(), 40e-6);  // before the rim, outside the wound
  EXPECT_LT((r.start.p_O - rim).norm(), kKeypointTolerance);
  WoundAnalysisOptions paper;
  paper.refine_rims = false;
  const WoundAnalysis p = AnalyzeWound(v, 0, paper);
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.start.p_O.x(), r.start_threshold.p_O.x(), 1e-9);
}

TEST(WoundAnalysis, AFlatSurfaceHasNoWound) {
  const Volume8 v = Draw([](double x) { return 1.2e-3 + 0.05 * x; }, 9);
  const WoundAnalysis r = AnalyzeWound(v, 0, {});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("no wound"), std::string::npos) << r.message;
  // the layer itself is found, to a fraction of a pixel
  for (int a = 10; a < kAscans - 10; a += 37) EXPECT_NEAR(r.layer_px[a] * kPixel, 1.2e-3 + 0.05 * a * kStep, 2.0 * kPixel);
}

TEST(WoundAnalysis, ADropAtTheBscansEndIsNotAWound) {
  // the block's edge: the surface falls away at the last millimetre
  VWound w;
  w.tilt = 0.0;
  const Volume8 v = Draw([&](double x) { return x > 5.0e-3 ? w.Y(x) + 1.5e-3 : w.Y(x); }, 10);
  const WoundAnalysis r = AnalyzeWound(v, 0, {});
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_LT((r.end.p_O - PointO(v, w.x_r, w.Level(w.x_r))).norm(), kKeypointTolerance);
}

TEST(WoundAnalysis, AsTheWallsDimTheShortestPathCutsAcrossTheWoundBeforeAmalDoes) {
  // the paper's narrowest, deepest wound (2.5 mm wide, 3 mm deep) with the
  // tissue under it returning less and less (steep walls): the shortest path
  // saves edges by crossing the wound higher up; the adjusted mean arc length
  // rewards the longer path down the walls
  VWound w;
  w.tilt = 0.0, w.x_l = 1.7e-3, w.x_r = 4.2e-3, w.depth = 3.0e-3, w.y0 = 0.4e-3;
  const double xc = 0.5 * (w.x_l + w.x_r), hw = 0.5 * (w.x_r - w.x_l);
  WoundAnalysisOptions sp;
  sp.search = LayerSearch::kShortestPath;
  bool amal_only = false;
  for (double level : {5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 110.0}) {
    const Volume8 v = Draw([&](double x) { return w.Y(x); }, 11, 110.0,
                           [&](double x) { return std::abs(x - xc) < hw + 40e-6 ? level : 110.0; });
    const WoundAnalysis ra = AnalyzeWound(v, 0, {}), rs = AnalyzeWound(v, 0, sp);
    const double da = ra.ok ? ra.depth_m : 0.0, ds = rs.ok ? rs.depth_m : 0.0;
    EXPECT_GE(da, ds - 10e-6) << "wall level " << level;
    if (da > 2.0 * ds && da > 0.5 * w.depth) amal_only = true;  // AMAL down the walls, the shortest path across
    if (level >= 110.0) {
      EXPECT_NEAR(da, w.depth, 60e-6);
      EXPECT_NEAR(ds, w.depth, 60e-6);
    }
  }
  EXPECT_TRUE(amal_only) << "no wall level at which AMAL follows the walls and the shortest path does not";
}

TEST(WoundAnalysis, RefusesBadInput) {
  Volume8 v = Draw([](double) { return 1e-3; }, 12);
  EXPECT_THROW(AnalyzeWound(v, 1, {}), std::invalid_argument);
  std::vector<std::uint8_t> tiny(4 * 4, 0);
  EXPECT_THROW(FindTopLayer(tiny.data(), 4, 4, kPixel, kStep, {}), std::invalid_argument);
}

}  // namespace
}  // namespace octsuture
