#include "octsuture/kinematics/se3.h"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace octsuture {
namespace {

constexpr double kTol = 1e-12;          // identities evaluated in double precision
constexpr double kFdStep = 1e-6;        // central differences
constexpr double kFdTol = 1e-8;         // their truncation and rounding error

Vector6d RandomTwist(std::mt19937_64& rng, double max_angle) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d xi;
  for (int i = 0; i < 3; ++i) xi[i] = 0.2 * u(rng);
  Eigen::Vector3d w(u(rng), u(rng), u(rng));
  xi.tail<3>() = w.normalized() * max_angle * std::abs(u(rng));
  return xi;
}

double PoseDistance(const Pose& A, const Pose& B) { return (A.matrix() - B.matrix()).cwiseAbs().maxCoeff(); }

TEST(Se3, InverseComposesToIdentity) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Pose X_AB = ExpSE3(RandomTwist(rng, 3.0));
    const Pose X_BA = X_AB.inverse();
    EXPECT_LT(PoseDistance(X_AB * X_BA, Pose::Identity()), kTol);
    EXPECT_LT(PoseDistance(X_BA * X_AB, Pose::Identity()), kTol);
  }
}

TEST(Se3, LogInvertsExp) {
  std::mt19937_64 rng(2);
  // across the range, including tiny angles and angles just below π
  for (double max_angle : {1e-9, 1e-5, 1e-2, 0.29, 0.31, 1.0, 3.0, std::numbers::pi - 1e-6}) {
    for (int i = 0; i < 100; ++i) {
      const Vector6d xi = RandomTwist(rng, max_angle);
      EXPECT_LT((LogSE3(ExpSE3(xi)) - xi).norm(), 1e-9) << "angle bound " << max_angle;
      EXPECT_LT((LogSO3(ExpSO3(xi.tail<3>())) - xi.tail<3>()).norm(), 1e-9);
    }
  }
}

TEST(Se3, ExpInvertsLog) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 200; ++i) {
    const Pose X = ExpSE3(RandomTwist(rng, 3.1));
    EXPECT_LT(PoseDistance(ExpSE3(LogSE3(X)), X), kTol);
  }
}

TEST(Se3, ExpOfPureRotationIsRodrigues) {
  // Exp of ω = θ ẑ is the rotation by θ about z
  const double theta = 0.7;
  const Eigen::Matrix3d R = ExpSO3(Eigen::Vector3d(0, 0, theta));
  Eigen::Matrix3d expected;
  expected << std::cos(theta), -std::sin(theta), 0, std::sin(theta), std::cos(theta), 0, 0, 0, 1;
  EXPECT_LT((R - expected).norm(), kTol);
}

TEST(Se3, AdjointConjugatesTwists) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < 100; ++i) {
    const Pose X = ExpSE3(RandomTwist(rng, 3.0));
    const Vector6d xi = RandomTwist(rng, 1.0);
    EXPECT_LT(PoseDistance(ExpSE3(Adjoint(X) * xi), X * ExpSE3(xi) * X.inverse()), 1e-11);
  }
}

// J with Exp(ξ + δ) ≈ Exp(J δ) Exp(ξ) (left) or Exp(ξ) Exp(J δ) (right), by central differences
Matrix6d NumericJacobianSE3(const Vector6d& xi, bool left) {
  Matrix6d J;
  for (int k = 0; k < 6; ++k) {
    Vector6d d = Vector6d::Zero();
    d[k] = kFdStep;
    const Pose Xp = ExpSE3(xi + d), Xm = ExpSE3(xi - d);
    const Pose X0 = ExpSE3(xi);
    const Vector6d lp = left ? LogSE3(Xp * X0.inverse()) : LogSE3(X0.inverse() * Xp);
    const Vector6d lm = left ? LogSE3(Xm * X0.inverse()) : LogSE3(X0.inverse() * Xm);
    J.col(k) = (lp - lm) / (2 * kFdStep);
  }
  return J;
}

TEST(Se3, JacobiansMatchFiniteDifferences) {
  std::mt19937_64 rng(5);
  for (double max_angle : {1e-3, 0.2, 0.35, 1.5, 2.8}) {
    for (int i = 0; i < 30; ++i) {
      const Vector6d xi = RandomTwist(rng, max_angle);
      const Matrix6d Jl = NumericJacobianSE3(xi, true), Jr = NumericJacobianSE3(xi, false);
      EXPECT_LT((LeftJacobianSE3(xi) - Jl).cwiseAbs().maxCoeff(), kFdTol) << "angle bound " << max_angle;
      EXPECT_LT((RightJacobianSE3(xi) - Jr).cwiseAbs().maxCoeff(), kFdTol) << "angle bound " << max_angle;
      // the SO(3) blocks, and the inverse
      const Eigen::Vector3d w = xi.tail<3>();
      EXPECT_LT((LeftJacobianSO3(w) - Jl.bottomRightCorner<3, 3>()).cwiseAbs().maxCoeff(), kFdTol);
      EXPECT_LT((RightJacobianSO3(w) - Jr.bottomRightCorner<3, 3>()).cwiseAbs().maxCoeff(), kFdTol);
      EXPECT_LT((LeftJacobianInverseSO3(w) * LeftJacobianSO3(w) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
  }
}

TEST(Se3, SeriesAndClosedFormsAgreeAtTheSwitch) {
  // the Jacobians switch from Taylor series to closed forms at 0.3 rad: no step there
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  Vector6d below, above;
  below << 0.1, -0.2, 0.3, axis * (0.3 - 1e-15);
  above << 0.1, -0.2, 0.3, axis * (0.3 + 1e-15);
  EXPECT_LT((LeftJacobianSE3(below) - LeftJacobianSE3(above)).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT((LeftJacobianInverseSO3(below.tail<3>()) - LeftJacobianInverseSO3(above.tail<3>())).norm(), 1e-13);
}

TEST(Se3, RpyRoundTripsAndFollowsUrdf) {
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-3.0, 3.0), p(-1.5, 1.5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d rpy(u(rng), p(rng), u(rng));
    EXPECT_LT((RotationFromRpy(RpyFromRotation(RotationFromRpy(rpy))) - RotationFromRpy(rpy)).norm(), kTol);
  }
  // URDF: roll about x first, then pitch about y, then yaw about z (fixed axes)
  const Eigen::Matrix3d R = RotationFromRpy({0.0, std::numbers::pi / 2, 0.0});
  EXPECT_LT((R * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), kTol);
}

TEST(Se3, ErrorsMeasureWhatTheySay) {
  const Pose A = PoseFromXyzRpy({1, 2, 3}, {0.1, 0.2, 0.3});
  Pose B = A;
  B.translation() += Eigen::Vector3d(3e-3, 4e-3, 0.0);
  EXPECT_NEAR(TranslationError(A, B), 5e-3, kTol);
  EXPECT_NEAR(RotationError(A, B), 0.0, kTol);
  const Pose C = A * ExpSE3((Vector6d() << 0, 0, 0, 0, 0.25, 0).finished());
  EXPECT_NEAR(RotationError(A, C), 0.25, kTol);
}

TEST(Se3, AverageOfSymmetricPairsIsTheCentre) {
  std::mt19937_64 rng(7);
  const Pose X = ExpSE3(RandomTwist(rng, 2.0));
  std::vector<Pose> poses;
  for (int i = 0; i < 5; ++i) {
    Vector6d d = RandomTwist(rng, 0.3);
    d.head<3>().setZero();  // rotations about X's origin, so that translations also cancel
    poses.push_back(X * ExpSE3(d));
    poses.push_back(X * ExpSE3(-d));
  }
  const Pose M = AveragePoses(poses);
  EXPECT_LT(RotationError(M, X), 1e-12);
  EXPECT_LT(TranslationError(M, X), 1e-12);
  // weights: all weight on one pose gives that pose
  std::vector<double> w(poses.size(), 0.0);
  w[3] = 2.0;
  EXPECT_LT(RotationError(AveragePoses(poses, w), poses[3]), 1e-12);
}

TEST(Se3, AverageRejectsBadInput) {
  EXPECT_THROW(AveragePoses({}), std::invalid_argument);
  const std::vector<Pose> two(2, Pose::Identity());
  const std::vector<double> neg{1.0, -1.0}, zero{0.0, 0.0}, one{1.0};
  EXPECT_THROW(AveragePoses(two, neg), std::invalid_argument);
  EXPECT_THROW(AveragePoses(two, zero), std::invalid_argument);
  EXPECT_THROW(AveragePoses(two, one), std::invalid_argument);
}

}  // namespace
}  // namespace octsuture
