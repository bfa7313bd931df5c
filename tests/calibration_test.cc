// The calibration solver on synthetic views with known X_EN and X_WO.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "octsuture/calibration/calibration.h"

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

}  // namespace
}  // namespace octsuture
