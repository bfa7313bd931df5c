// The calibration solver on synthetic views with known X_EN and X_WO.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "octsuture/calibration/calibration.h"
#include "octsuture/calibration/calibration_procedure.h"

namespace octsuture {
namespace {

constexpr double kExactTol_m = 1e-9;     // recovery from exact views
constexpr double kExactTol_rad = 1e-9;
constexpr double kRotationLength_m = 4.14e-3;
constexpr double kClosedFormTol_m = 1e-6;  // Shah's closed form on exact views (linear least squares, then SVD)
constexpr double kClosedFormTol_rad = 1e-6;

Pose RandomPose(std::mt19937_64& rng, double spread_m, double turn_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d w(n(rng), n(rng), n(rng)), t(n(rng), n(rng), n(rng));
  Pose X = Pose::Identity();
  X.linear() = ExpSO3(w.normalized() * turn_rad * std::uniform_real_distribution<double>(0.2, 1.0)(rng));
  X.translation() = spread_m * t;
  return X;
}

struct Truth {
  Pose X_EN, X_WO;
  std::vector<CalibrationView> views;
};

// nine flange poses about a working point, turned up to 30° about random axes
Truth MakeViews(std::uint64_t seed, int m = 9) {
  std::mt19937_64 rng(seed);
  Truth t;
  t.X_EN = RandomPose(rng, 5e-3, 1.0);
  t.X_WO = RandomPose(rng, 0.2, 3.0);
  Pose centre = Pose::Identity();
  centre.translation() = Eigen::Vector3d(0.4, 0.0, 0.3);
  for (int i = 0; i < m; ++i) {
    CalibrationView v;
    v.X_WE = centre * RandomPose(rng, 3e-3, 30.0 * M_PI / 180.0);
    v.X_ON = t.X_WO.inverse() * v.X_WE * t.X_EN;
    t.views.push_back(v);
  }
  return t;
}

Pose Perturb(const Pose& X, double dt_m, double dr_rad, std::mt19937_64& rng) {
  return X * RandomPose(rng, dt_m, dr_rad);
}

TEST(Calibration, RecoversKnownTransformsFromExactViews) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Truth t = MakeViews(seed);
    std::mt19937_64 rng(100 + seed);
    const CalibrationResult r =
        RefineCalibration(t.views, Perturb(t.X_EN, 1e-3, 0.17, rng), Perturb(t.X_WO, 2e-3, 0.09, rng));
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_LT(TranslationError(r.X_EN, t.X_EN), kExactTol_m) << "seed " << seed;
    EXPECT_LT(RotationError(r.X_EN, t.X_EN), kExactTol_rad) << "seed " << seed;
    EXPECT_LT(TranslationError(r.X_WO, t.X_WO), kExactTol_m) << "seed " << seed;
    EXPECT_LT(RotationError(r.X_WO, t.X_WO), kExactTol_rad) << "seed " << seed;
    EXPECT_LT(r.residuals.translation_rmse_m, kExactTol_m);
    EXPECT_LT(r.residuals.rotation_rmse_rad, kExactTol_rad);
  }
}

TEST(Calibration, ClosedFormRecoversExactViewsAndLmNeedsNoGuess) {
  for (std::uint64_t seed = 11; seed <= 13; ++seed) {
    const Truth t = MakeViews(seed);
    const CalibrationResult c = ClosedFormCalibration(t.views);
    ASSERT_TRUE(c.ok) << c.message;
    EXPECT_LT(TranslationError(c.X_EN, t.X_EN), kClosedFormTol_m) << "seed " << seed;
    EXPECT_LT(RotationError(c.X_EN, t.X_EN), kClosedFormTol_rad) << "seed " << seed;
    EXPECT_LT(TranslationError(c.X_WO, t.X_WO), kClosedFormTol_m) << "seed " << seed;
    EXPECT_LT(RotationError(c.X_WO, t.X_WO), kClosedFormTol_rad) << "seed " << seed;
    const CalibrationResult r = Calibrate(t.views);
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_LT(TranslationError(r.X_EN, t.X_EN), kExactTol_m) << "seed " << seed;
    EXPECT_LT(TranslationError(r.X_WO, t.X_WO), kExactTol_m) << "seed " << seed;
    EXPECT_LT(RotationError(r.X_WO, t.X_WO), kExactTol_rad) << "seed " << seed;
  }
  // the closed form refuses what the refinement refuses
  const Truth t = MakeViews(14);
  const std::vector<CalibrationView> two(t.views.begin(), t.views.begin() + 2);
  EXPECT_FALSE(ClosedFormCalibration(two).ok);
}

TEST(Calibration, ErrorGrowsInProportionToTheNoise) {
  // the same unit noise pattern scaled by σ: in the linear regime the error
  // of the estimate scales with σ (each tenfold step: between 5× and 20×)
  const Truth t = MakeViews(7);
  std::mt19937_64 rng(77);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Vector6d> unit(t.views.size());
  for (auto& u : unit)
    for (int a = 0; a < 6; ++a) u[a] = n(rng);
  double previous = 0.0;
  for (const double sigma_m : {1e-7, 1e-6, 1e-5, 1e-4}) {
    std::vector<CalibrationView> noisy = t.views;
    for (size_t i = 0; i < noisy.size(); ++i) {
      Vector6d xi;
      xi << sigma_m * unit[i].head<3>(), (sigma_m / kRotationLength_m) * unit[i].tail<3>();
      noisy[i].X_ON = noisy[i].X_ON * ExpSE3(xi);
    }
    const CalibrationResult r = RefineCalibration(noisy, t.X_EN, t.X_WO);
    ASSERT_TRUE(r.ok) << r.message;
    const double err = TranslationError(r.X_EN, t.X_EN) + TranslationError(r.X_WO, t.X_WO);
    EXPECT_GT(err, 0.0);
    EXPECT_LT(err, 100.0 * sigma_m) << "σ = " << sigma_m;  // the estimate is no worse than the views allow
    if (previous > 0.0) {
      EXPECT_GT(err / previous, 5.0) << "σ = " << sigma_m;
      EXPECT_LT(err / previous, 20.0) << "σ = " << sigma_m;
    }
    previous = err;
    // the residual RMSE reports the noise: within a factor of 3 of σ
    EXPECT_GT(r.residuals.translation_rmse_m, sigma_m / 3.0);
    EXPECT_LT(r.residuals.translation_rmse_m, 3.0 * sigma_m);
  }
}

TEST(Calibration, RefusesTooFewDegenerateAndNonFiniteViews) {
  const Truth t = MakeViews(3);
  {
    const std::vector<CalibrationView> two(t.views.begin(), t.views.begin() + 2);
    const CalibrationResult r = RefineCalibration(two, t.X_EN, t.X_WO);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("at least 3 views"), std::string::npos) << r.message;
  }
  {
    // every flange rotation about one axis (the last joint's, say)
    std::vector<CalibrationView> one_axis;
    const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
    for (int i = 0; i < 6; ++i) {
      CalibrationView v;
      v.X_WE = t.views[0].X_WE;
      v.X_WE.linear() = v.X_WE.linear() * ExpSO3(axis * (0.2 * i));
      v.X_WE.translation() += Eigen::Vector3d(1e-3 * i, 0.0, 0.0);
      v.X_ON = t.X_WO.inverse() * v.X_WE * t.X_EN;
      one_axis.push_back(v);
    }
    const CalibrationResult r = RefineCalibration(one_axis, t.X_EN, t.X_WO);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("degenerate"), std::string::npos) << r.message;
  }
  {
    std::vector<CalibrationView> bad = t.views;
    bad[4].X_ON.translation().x() = NAN;
    const CalibrationResult r = RefineCalibration(bad, t.X_EN, t.X_WO);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.message.find("view 4"), std::string::npos) << r.message;
  }
}

// Two views a turn θ about a apart: the grasp's translation along a is not
// told from the scanner's at all, across it by 1 − cos θ (I − aaᵀ exactly);
// a rotation common to every view, on either side, changes nothing.
TEST(TranslationInformation, TwoViewsAreBlindAlongTheirTurnsAxis) {
  constexpr double kTol = 1e-12;
  const Eigen::Vector3d a = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  const double theta = 0.3;
  const Eigen::Matrix3d A = ExpSO3(Eigen::Vector3d(0.4, 1.1, -0.7)), B = ExpSO3(Eigen::Vector3d(-2.0, 0.3, 0.9));
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(theta, a).toRotationMatrix();
  const Eigen::Matrix3d expected = (1.0 - std::cos(theta)) * (Eigen::Matrix3d::Identity() - a * a.transpose());
  EXPECT_LT((TranslationInformation({Eigen::Matrix3d::Identity(), Q}) - expected).norm(), kTol);
  EXPECT_LT((TranslationInformation({A, A * Q}) - expected).norm(), kTol);
  // turned on the right, the information turns with it: Bᵀ (…) B
  EXPECT_LT((TranslationInformation({B, Q * B}) - B.transpose() * expected * B).norm(), kTol);
  EXPECT_TRUE(std::isinf(TranslationMagnification({A, A * Q})));
  // a third view about the same axis: still blind along it
  EXPECT_TRUE(std::isinf(TranslationMagnification({A, A * Q, A * Q * Q})));
  EXPECT_LT((TranslationInformation({A, A * Q, A * Q * Q}) * a).norm(), kTol);
  // a third turned about another axis sees it
  EXPECT_TRUE(std::isfinite(TranslationMagnification({A, A * Q, A * Eigen::AngleAxisd(theta, a.unitOrthogonal())})));
  EXPECT_TRUE(TranslationInformation({}).isZero());
}

// With the views' rotations exact and their translations off by σ per axis,
// the solver's grasp translation errs along the information's weakest
// direction by σ · TranslationMagnification (RMS over the draws, within the
// statistics of 400 draws: a relative standard error of about 4 %).
TEST(TranslationInformation, MagnificationIsTheSolversErrorAlongTheWeakestDirection) {
  constexpr int kDraws = 400;
  constexpr double kSigma_m = 10e-6;
  constexpr double kStatisticalTol = 0.15;
  const Truth t = MakeViews(21, 6);
  std::vector<Eigen::Matrix3d> R;
  for (const CalibrationView& v : t.views) R.push_back(v.X_WE.linear());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(TranslationInformation(R));
  const Eigen::Vector3d weak = eig.eigenvectors().col(0);  // in E
  const double magnification = TranslationMagnification(t.views);
  EXPECT_NEAR(magnification, 1.0 / std::sqrt(eig.eigenvalues()(0)), 1e-12);
  std::mt19937_64 rng(2121);
  std::normal_distribution<double> n(0.0, kSigma_m);
  double sum2 = 0.0;
  for (int d = 0; d < kDraws; ++d) {
    std::vector<CalibrationView> noisy = t.views;
    for (CalibrationView& v : noisy) v.X_ON.translation() += Eigen::Vector3d(n(rng), n(rng), n(rng));
    const CalibrationResult r = RefineCalibration(noisy, t.X_EN, t.X_WO);
    ASSERT_TRUE(r.ok) << r.message;
    sum2 += std::pow(weak.dot(r.X_EN.translation() - t.X_EN.translation()), 2);
  }
  const double rms = std::sqrt(sum2 / kDraws);
  EXPECT_NEAR(rms / (kSigma_m * magnification), 1.0, kStatisticalTol) << "RMS " << rms << " m, magnification " << magnification;
}

// The desired poses, each orientation tried first the one of its draws that
// spreads the views' turns most, tell the grasp from the scanner better than
// the first draws do (the mean magnification over ten seeds), and stay
// within the spread of the view orientation with the tip visible.
TEST(SampleCalibrationPoses, ChoosingAmongDrawsSpreadsTheViewsTurns) {
  const Scenario s;
  double mean_first = 0.0, mean_chosen = 0.0;
  constexpr int kSeeds = 10;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    CalibrationProcedureOptions o = CalibrationProcedureOptions::FromScenario(s);
    o.seed = static_cast<std::uint64_t>(seed);
    o.views = 6;
    double magnification[2];
    for (int c : {1, 16}) {
      o.view_candidates = c;
      const std::vector<Pose> poses = SampleCalibrationPoses(s, o, o.views, nullptr);
      ASSERT_EQ(poses.size(), 6u);
      std::vector<Eigen::Matrix3d> R;
      for (const Pose& X : poses) {
        R.push_back(X.linear());
        const Eigen::Matrix3d R_view = PoseFromXyzRpy(Eigen::Vector3d::Zero(), o.view_rpy_rad).linear() * Workcell::NominalR_ON();
        EXPECT_LE(Eigen::AngleAxisd(R_view.transpose() * X.linear()).angle(), o.view_spread_rad + 1e-9);
        EXPECT_GE(std::acos(std::clamp((X.linear() * Eigen::Vector3d::UnitX()).y(), -1.0, 1.0)), o.min_tip_angle_rad - 1e-12);
      }
      magnification[c == 16] = TranslationMagnification(R);
    }
    mean_first += magnification[0] / kSeeds, mean_chosen += magnification[1] / kSeeds;
  }
  std::cout << "mean magnification over " << kSeeds << " seeds: first draws " << mean_first << ", chosen " << mean_chosen << "\n";
  EXPECT_LT(mean_chosen, 0.8 * mean_first);
}

// The needle in the volume's middle, its plane tilted as the calibration's
// views hold it.
Pose NeedleInTheMiddle(const Scenario& s) {
  Pose X = Pose::Identity();
  X.linear() = (Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.6, Eigen::Vector3d::UnitY())).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.5 * s.oct.field_of_view_m.x(), 0.0, 0.5 * s.oct.field_of_view_m.z());
  // centre the needle's lateral footprint on the volume's middle
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const NeedleSurfacePoint& p : SampleNeedleSurface(s.needle, 0.1e-3)) {
    lo = lo.cwiseMin(X * p.p_N), hi = hi.cwiseMax(X * p.p_N);
  }
  X.translation() += Eigen::Vector3d(0.5 * s.oct.field_of_view_m.x(), 0.0, 0.5 * s.oct.field_of_view_m.z()) - 0.5 * (lo + hi);
  return X;
}

TEST(NeedleRegion, HoldsTheNeedleWithItsMarginOnTheVolumesBeams) {
  const Scenario s;
  const double margin = 0.5e-3;
  const Pose X_ON = NeedleInTheMiddle(s);
  const ScanPattern full = ScanPattern::Volume(s.oct);
  const ScanPattern r = NeedleRegion(s.oct, s.needle, X_ON, margin);
  ASSERT_EQ(r.kind, ScanPattern::Kind::kRegion);
  EXPECT_LT(r.ascans * r.bscans, full.ascans * full.bscans);
  // the same beams as the volume's: the region's first beam is one of them
  const double dx = full.LateralStep_m(), dz = full.BscanStep_m();
  EXPECT_NEAR(r.LateralStep_m(), dx, 1e-12);
  EXPECT_NEAR(r.BscanStep_m(), dz, 1e-12);
  const double a0 = r.x0_m / dx, b0 = r.z0_m / dz;
  EXPECT_NEAR(a0, std::round(a0), 1e-6);
  EXPECT_NEAR(b0, std::round(b0), 1e-6);
  // every point of the needle at least the margin inside it
  for (const NeedleSurfacePoint& p : SampleNeedleSurface(s.needle, 0.1e-3)) {
    const Eigen::Vector3d q = X_ON * p.p_N;
    EXPECT_GE(q.x() - r.x0_m, margin - 1e-12);
    EXPECT_GE(r.x1_m - q.x(), margin - 1e-12);
    EXPECT_GE(q.z() - r.z0_m, margin - 1e-12);
    EXPECT_GE(r.z1_m - q.z(), margin - 1e-12);
  }
  // and no wider than a beam more than that on each side
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const NeedleSurfacePoint& p : SampleNeedleSurface(s.needle, 0.1e-3)) lo = lo.cwiseMin(X_ON * p.p_N), hi = hi.cwiseMax(X_ON * p.p_N);
  EXPECT_LE(r.x1_m - r.x0_m, hi.x() - lo.x() + 2.0 * margin + 2.0 * dx + 1e-12);
  EXPECT_LE(r.z1_m - r.z0_m, hi.z() - lo.z() + 2.0 * margin + 2.0 * dz + 1e-12);
}

TEST(NeedleRegion, GrowsOnlyAlongTheBscansByTheExtra) {
  const Scenario s;
  const Pose X_ON = NeedleInTheMiddle(s);
  const double margin = 0.5e-3, extra = 1.0e-3, dx = ScanPattern::Volume(s.oct).LateralStep_m();
  const ScanPattern r = NeedleRegion(s.oct, s.needle, X_ON, margin);
  const ScanPattern wide = NeedleRegion(s.oct, s.needle, X_ON, margin, extra);
  ASSERT_EQ(wide.kind, ScanPattern::Kind::kRegion);
  EXPECT_NEAR(r.x0_m - wide.x0_m, extra, dx + 1e-12);
  EXPECT_NEAR(wide.x1_m - r.x1_m, extra, dx + 1e-12);
  EXPECT_GE(r.x0_m - wide.x0_m, extra - 1e-12);
  EXPECT_EQ(wide.bscans, r.bscans);
  EXPECT_DOUBLE_EQ(wide.z0_m, r.z0_m);
}

TEST(NeedleRegion, IsTheWholeVolumeWithoutAMarginOrANeedleOverIt) {
  const Scenario s;
  const ScanPattern full = ScanPattern::Volume(s.oct);
  const Pose X_ON = NeedleInTheMiddle(s);
  const ScanPattern none = NeedleRegion(s.oct, s.needle, X_ON, 0.0);
  EXPECT_EQ(none.kind, ScanPattern::Kind::kVolume);
  EXPECT_EQ(none.ascans, full.ascans);
  Pose away = X_ON;
  away.translation().x() += 0.1;  // 10 cm off to the side
  EXPECT_EQ(NeedleRegion(s.oct, s.needle, away, 1e-3).kind, ScanPattern::Kind::kVolume);
  // a margin wider than the volume: the volume itself
  EXPECT_EQ(NeedleRegion(s.oct, s.needle, X_ON, 20e-3).kind, ScanPattern::Kind::kVolume);
}

TEST(NeedleRegion, TheCloudAtAnInnerEdgeCallsForTheWholeVolume) {
  const Scenario s;
  const ScanPattern r = ScanPattern::Region(2e-3, 6e-3, 0.0, 5e-3, 320, 363);  // its z0 is the volume's edge
  const double dx = r.LateralStep_m();
  const Eigen::Vector3d middle(4e-3, 1e-3, 2.5e-3);
  EXPECT_FALSE(CloudAtRegionEdge({middle}, r, s.oct));
  EXPECT_TRUE(CloudAtRegionEdge({middle, Eigen::Vector3d(2e-3 + dx, 1e-3, 2.5e-3)}, r, s.oct));   // at x0
  EXPECT_TRUE(CloudAtRegionEdge({Eigen::Vector3d(6e-3 - dx, 1e-3, 2.5e-3)}, r, s.oct));           // at x1
  EXPECT_TRUE(CloudAtRegionEdge({Eigen::Vector3d(4e-3, 1e-3, 5e-3 - 0.5 * dx)}, r, s.oct));       // at z1
  EXPECT_FALSE(CloudAtRegionEdge({Eigen::Vector3d(4e-3, 1e-3, 0.5 * dx)}, r, s.oct));             // z0: the volume ends there
  EXPECT_FALSE(CloudAtRegionEdge({Eigen::Vector3d(2e-3, 1e-3, 2.5e-3)}, ScanPattern::Volume(s.oct), s.oct));
}

TEST(CoarseVolume, TheWholeRasterAtTheStepNoFinerThanTheVolumes) {
  const Scenario s;  // 800 × 725 A-scans over 10 × 10 mm
  const ScanPattern full = ScanPattern::Volume(s.oct);
  const ScanPattern c = CoarseVolume(s.oct, 25e-6);
  EXPECT_EQ(c.kind, ScanPattern::Kind::kVolume);
  EXPECT_EQ(c.ascans, 400);
  EXPECT_EQ(c.bscans, 400);
  EXPECT_DOUBLE_EQ(c.x0_m, full.x0_m);
  EXPECT_DOUBLE_EQ(c.x1_m, full.x1_m);
  EXPECT_DOUBLE_EQ(c.z0_m, full.z0_m);
  EXPECT_DOUBLE_EQ(c.z1_m, full.z1_m);
  EXPECT_NEAR(c.LateralStep_m(), 25e-6, 1e-12);
  EXPECT_NEAR(c.BscanStep_m(), 25e-6, 1e-12);
  // finer than the volume's own, or none: the volume
  for (double step : {0.0, 5e-6, 12.5e-6}) {
    const ScanPattern v = CoarseVolume(s.oct, step);
    EXPECT_EQ(v.ascans, full.ascans) << step;
    EXPECT_EQ(v.bscans, full.bscans) << step;
  }
  // 20 µm: 500 × 500
  const ScanPattern d = CoarseVolume(s.oct, 20e-6);
  EXPECT_EQ(d.ascans, 500);
  EXPECT_EQ(d.bscans, 500);
  // the test resolution's 400 × 360 is already 25 µm × 27.8 µm apart
  Scenario r = s;
  r.oct.samples.x() = 400, r.oct.samples.z() = 360;
  EXPECT_EQ(CoarseVolume(r.oct, 25e-6).ascans, 400);
  EXPECT_EQ(CoarseVolume(r.oct, 25e-6).bscans, 360);
  // never fewer than two
  EXPECT_EQ(CoarseVolume(s.oct, 1.0).ascans, 2);
}

TEST(RegionSegmentation, ARegionTestsLinesAgainstItsOwnEndsAndIsNotGrownForThem) {
  const Scenario s;
  CalibrationProcedureOptions o;
  o.region_line_edge_fraction = 0.25;  // (the default is 0; line margin 1 mm)
  const ScanPattern full = ScanPattern::Volume(s.oct);
  const ScanPattern region = ScanPattern::Region(2e-3, 6e-3, 1e-3, 5e-3, 320, 290);
  EXPECT_DOUBLE_EQ(RegionSegmentation(o, region, 0.3e-3).line_edge_margin_m, 0.25 * 0.3e-3);
  EXPECT_DOUBLE_EQ(RegionSegmentation(o, full, 0.3e-3).line_edge_margin_m, o.segmentation.line_edge_margin_m);
  EXPECT_DOUBLE_EQ(RegionExtraX(o, full), 0.0);
  // never wider than the volume's own test
  EXPECT_DOUBLE_EQ(RegionSegmentation(o, region, 10e-3).line_edge_margin_m, o.segmentation.line_edge_margin_m);
  // fraction 0: the volume's test, the region grown by it and a beam
  o.region_line_edge_fraction = 0.0;
  EXPECT_DOUBLE_EQ(RegionSegmentation(o, region, 0.3e-3).line_edge_margin_m, o.segmentation.line_edge_margin_m);
  EXPECT_DOUBLE_EQ(RegionExtraX(o, full), o.segmentation.line_edge_margin_m + full.LateralStep_m());
}

}  // namespace
}  // namespace octsuture
