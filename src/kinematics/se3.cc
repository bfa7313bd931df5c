#include "octsuture/kinematics/se3.h"

#include <cmath>
#include <stdexcept>

namespace octsuture {
namespace {

// Below this angle the closed forms with cancellation lose digits; their
// Taylor series, summed to 8 terms, are exact to rounding there.
constexpr double kSeriesAngle = 0.3;
constexpr int kSeriesTerms = 8;

double Factorial(int n) {
  double f = 1.0;
  for (int i = 2; i <= n; ++i) f *= i;
  return f;
}

// sin(t)/t
double Sinc(double t) { return std::abs(t) < 1e-4 ? 1.0 - t * t / 6.0 : std::sin(t) / t; }
// (1 − cos t)/t² = ½ sinc²(t/2), free of cancellation
double OneMinusCosOverT2(double t) {
  const double s = Sinc(0.5 * t);
  return 0.5 * s * s;
}
// (t − sin t)/t³ = Σ_{n≥1} (−1)^{n+1} t^{2n−2}/(2n+1)!
double TMinusSinOverT3(double t) {
  if (t >= kSeriesAngle) return (t - std::sin(t)) / (t * t * t);
  double sum = 0.0, p = 1.0;
  for (int n = 1; n <= kSeriesTerms; ++n, p *= -t * t) sum += p / Factorial(2 * n + 1);
  return sum;
}
// (1 − (t/2) cot(t/2))/t² = 1/12 + t²/720 + t⁴/30240 + t⁶/1209600 + t⁸/47900160 + …
double JlInverseCoefficient(double t) {
  if (t >= kSeriesAngle) {
    const double h = 0.5 * t;
    return (1.0 - h * std::cos(h) / std::sin(h)) / (t * t);
  }
  const double t2 = t * t;
  return 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 * (1.0 / 1209600.0 + t2 / 47900160.0)));
}
// (t² + 2 cos t − 2)/(2 t⁴) = Σ_{n≥2} (−1)^n t^{2n−4}/(2n)!
double QCoefficient2(double t) {
  if (t >= kSeriesAngle) return (t * t + 2.0 * std::cos(t) - 2.0) / (2.0 * t * t * t * t);
  double sum = 0.0, p = 1.0;
  for (int n = 2; n < 2 + kSeriesTerms; ++n, p *= -t * t) sum += p / Factorial(2 * n);
  return sum;
}
// (2t − 3 sin t + t cos t)/(2 t⁵) = Σ_{n≥2} (−1)^n (n − 1) t^{2n−4}/(2n+1)!
double QCoefficient3(double t) {
  if (t >= kSeriesAngle) return (2.0 * t - 3.0 * std::sin(t) + t * std::cos(t)) / (2.0 * std::pow(t, 5));
  double sum = 0.0, p = 1.0;
  for (int n = 2; n < 2 + kSeriesTerms; ++n, p *= -t * t) sum += p * (n - 1) / Factorial(2 * n + 1);
  return sum;
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0.0, -a.z(), a.y(),  //
      a.z(), 0.0, -a.x(),   //
      -a.y(), a.x(), 0.0;
  return S;
}

Eigen::Vector3d Vee(const Eigen::Matrix3d& S) {
  return 0.5 * Eigen::Vector3d(S(2, 1) - S(1, 2), S(0, 2) - S(2, 0), S(1, 0) - S(0, 1));
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& omega) {
  const double t = omega.norm();
  const Eigen::Matrix3d W = Hat(omega);
  return Eigen::Matrix3d::Identity() + Sinc(t) * W + OneMinusCosOverT2(t) * W * W;
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  // the quaternion route is accurate over the whole range, including θ ≈ π
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() *= -1.0;
  const Eigen::Vector3d u = q.vec();
  const double s = u.norm();
  if (s < 1e-300) return Eigen::Vector3d::Zero();
  const double theta = 2.0 * std::atan2(s, q.w());
  return (theta / s) * u;
}

Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& omega) {
  const double t = omega.norm();
  const Eigen::Matrix3d W = Hat(omega);
  return Eigen::Matrix3d::Identity() + OneMinusCosOverT2(t) * W + TMinusSinOverT3(t) * W * W;
}

Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& omega) {
  const Eigen::Matrix3d W = Hat(omega);
  return Eigen::Matrix3d::Identity() - 0.5 * W + JlInverseCoefficient(omega.norm()) * W * W;
}

Eigen::Matrix3d RightJacobianSO3(const Eigen::Vector3d& omega) { return LeftJacobianSO3(-omega); }

Pose ExpSE3(const Vector6d& xi) {
  const Eigen::Vector3d v = xi.head<3>();
  const Eigen::Vector3d w = xi.tail<3>();
  Pose X = Pose::Identity();
  X.linear() = ExpSO3(w);
  X.translation() = LeftJacobianSO3(w) * v;
  return X;
}

Vector6d LogSE3(const Pose& X) {
  const Eigen::Vector3d w = LogSO3(X.linear());
  Vector6d xi;
  xi.head<3>() = LeftJacobianInverseSO3(w) * X.translation();
  xi.tail<3>() = w;
  return xi;
}

Matrix6d Adjoint(const Pose& X) {
  const Eigen::Matrix3d R = X.linear();
  Matrix6d A = Matrix6d::Zero();
  A.topLeftCorner<3, 3>() = R;
  A.topRightCorner<3, 3>() = Hat(X.translation()) * R;
  A.bottomRightCorner<3, 3>() = R;
  return A;
}

Matrix6d LeftJacobianSE3(const Vector6d& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d phi = xi.tail<3>();
  const double t = phi.norm();
  const Eigen::Matrix3d P = Hat(phi);
  const Eigen::Matrix3d Rh = Hat(rho);
  // Barfoot (7.86): Q = ½ρ^ + c1 (φ^ρ^ + ρ^φ^ + φ^ρ^φ^)
  //   + c2 (φ^φ^ρ^ + ρ^φ^φ^ − 3 φ^ρ^φ^) + c3 (φ^ρ^φ^φ^ + φ^φ^ρ^φ^)
  const double c1 = TMinusSinOverT3(t), c2 = QCoefficient2(t), c3 = QCoefficient3(t);
  const Eigen::Matrix3d PR = P * Rh, RP = Rh * P, PRP = P * Rh * P;
  const Eigen::Matrix3d Q = 0.5 * Rh + c1 * (PR + RP + PRP) + c2 * (P * PR + RP * P - 3.0 * PRP) +
                            c3 * (PRP * P + P * PRP);
  const Eigen::Matrix3d J = LeftJacobianSO3(phi);
  Matrix6d out = Matrix6d::Zero();
  out.topLeftCorner<3, 3>() = J;
  out.topRightCorner<3, 3>() = Q;
  out.bottomRightCorner<3, 3>() = J;
  return out;
}

Matrix6d RightJacobianSE3(const Vector6d& xi) { return LeftJacobianSE3(-xi); }

Eigen::Matrix3d RotationFromRpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R) {
  // inverse of Rz(y) Ry(p) Rx(r); pitch in [−π/2, π/2]
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  double roll, yaw;
  if (std::abs(std::cos(pitch)) > 1e-12) {
    roll = std::atan2(R(2, 1), R(2, 2));
    yaw = std::atan2(R(1, 0), R(0, 0));
  } else {  // gimbal lock: only roll ∓ yaw is defined; put it all in yaw
    roll = 0.0;
    yaw = std::atan2(-R(0, 1), R(1, 1));
  }
  return {roll, pitch, yaw};
}

Pose PoseFromXyzRpy(const Eigen::Vector3d& xyz_m, const Eigen::Vector3d& rpy_rad) {
  Pose X = Pose::Identity();
  X.linear() = RotationFromRpy(rpy_rad);
  X.translation() = xyz_m;
  return X;
}

double TranslationError(const Pose& X_A, const Pose& X_B) {
  return (X_A.translation() - X_B.translation()).norm();
}

double RotationError(const Pose& X_A, const Pose& X_B) {
  return LogSO3(X_A.linear().transpose() * X_B.linear()).norm();
}

Pose AveragePoses(std::span<const Pose> poses, std::span<const double> weights) {
  if (poses.empty()) throw std::invalid_argument("AveragePoses: no poses to average");
  if (!weights.empty() && weights.size() != poses.size())
    throw std::invalid_argument("AveragePoses: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(poses.size()) + " poses");
  std::vector<double> w(poses.size(), 1.0);
  double sum = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!weights.empty()) w[i] = weights[i];
    if (!(w[i] >= 0.0)) throw std::invalid_argument("AveragePoses: weight " + std::to_string(i) + " is negative");
    sum += w[i];
  }
  if (!(sum > 0.0)) throw std::invalid_argument("AveragePoses: weights sum to zero");
  for (double& wi : w) wi /= sum;

  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < poses.size(); ++i) p += w[i] * poses[i].translation();

  // Karcher mean: R ← R Exp(Σ wᵢ Log(Rᵀ Rᵢ)) until the step vanishes
  Eigen::Matrix3d R = poses[0].linear();
  for (int it = 0; it < 100; ++it) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < poses.size(); ++i) step += w[i] * LogSO3(R.transpose() * poses[i].linear());
    R = R * ExpSO3(step);
    if (step.norm() < 1e-14) break;
  }
  Pose X = Pose::Identity();
  X.linear() = R;
  X.translation() = p;
  return X;
}

}  // namespace octsuture
