// Rigid-body geometry in the monogram notation of docs/design.md §3.
//
// A pose X_AB (frame B in frame A) is an Eigen::Isometry3d; compose by
// matching letters: X_AC = X_AB * X_BC, and X_BA = X_AB.inverse().
// Twists are 6-vectors ξ = [v; ω] (translation part first, as in Barfoot,
// "State Estimation for Robotics", §7.1, and Pinocchio), so that
// Exp(ξ) = [[Exp(ω), J_l(ω) v], [0, 1]].
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace octsuture {

using Pose = Eigen::Isometry3d;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// ---- SO(3)
// skew-symmetric matrix: Hat(a) * b = a × b
Eigen::Matrix3d Hat(const Eigen::Vector3d& a);
// inverse of Hat on the skew part of a 3x3 matrix
Eigen::Vector3d Vee(const Eigen::Matrix3d& S);
// rotation by the angle |ω| about ω/|ω| (Rodrigues)
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& omega);
// rotation vector of R, |ω| in [0, π]
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);
// left Jacobian of SO(3): Exp(ω + δ) ≈ Exp(J_l(ω) δ) Exp(ω)
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& omega);
Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& omega);
// right Jacobian of SO(3): Exp(ω + δ) ≈ Exp(ω) Exp(J_r(ω) δ); J_r(ω) = J_l(−ω)
Eigen::Matrix3d RightJacobianSO3(const Eigen::Vector3d& omega);

// ---- SE(3)
Pose ExpSE3(const Vector6d& xi);
Vector6d LogSE3(const Pose& X);
// adjoint: Exp(Ad(X) ξ) = X Exp(ξ) X⁻¹
Matrix6d Adjoint(const Pose& X);
// left Jacobian of SE(3), Barfoot eq. (7.85)–(7.86): Exp(ξ + δ) ≈ Exp(J_l(ξ) δ) Exp(ξ)
Matrix6d LeftJacobianSE3(const Vector6d& xi);
// right Jacobian of SE(3): Exp(ξ + δ) ≈ Exp(ξ) Exp(J_r(ξ) δ)
Matrix6d RightJacobianSE3(const Vector6d& xi);

// ---- construction
// URDF convention: R = Rz(yaw) · Ry(pitch) · Rx(roll), angles in rad
Eigen::Matrix3d RotationFromRpy(const Eigen::Vector3d& rpy_rad);
Eigen::Vector3d RpyFromRotation(const Eigen::Matrix3d& R);
Pose PoseFromXyzRpy(const Eigen::Vector3d& xyz_m, const Eigen::Vector3d& rpy_rad);

// ---- errors between two poses of the same frame
// |p_A − p_B| in m
double TranslationError(const Pose& X_A, const Pose& X_B);
// angle of R_Aᵀ R_B in rad, in [0, π]
double RotationError(const Pose& X_A, const Pose& X_B);

// ---- averaging
// Weighted mean: arithmetic on translations, Karcher (geodesic) mean on
// rotations, iterated to 1e-14 rad.  Weights default to equal; they must be
// non-negative with a positive sum.  Requires at least one pose.
Pose AveragePoses(std::span<const Pose> poses, std::span<const double> weights = {});

}  // namespace octsuture
