#include "octsuture/calibration/calibration.h"

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>

namespace octsuture {
namespace {

// r = [p_pred − p_obs; s · rotvec(R_obsᵀ R_pred)], X_pred = X_WO⁻¹ X_WE X_EN
struct ViewResidual {
  ViewResidual(const CalibrationView& v, double s) : view(v), scale(s) {}
  template <class T>
  bool operator()(const T* q_EN, const T* p_EN, const T* q_WO, const T* p_WO, T* r) const {
    using Q = Eigen::Quaternion<T>;
    using V = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Q> R_EN(q_EN), R_WO(q_WO);
    const Eigen::Map<const V> t_EN(p_EN), t_WO(p_WO);
    const Q R_WE(view.X_WE.linear().cast<T>());
    const V t_WE = view.X_WE.translation().cast<T>();
    // X_WN = X_WE X_EN, then X_ON = X_WO⁻¹ X_WN
    const Q R_WN = R_WE * R_EN;
    const V t_WN = R_WE * t_EN + t_WE;
    const Q R_OW = R_WO.conjugate();
    const Q R_ON = R_OW * R_WN;
    const V t_ON = R_OW * (t_WN - t_WO);
    const Q R_obs(view.X_ON.linear().cast<T>());
    const V t_obs = view.X_ON.translation().cast<T>();
    for (int a = 0; a < 3; ++a) r[a] = t_ON[a] - t_obs[a];
    const Q E = R_obs.conjugate() * R_ON;
    const T wxyz[4] = {E.w(), E.x(), E.y(), E.z()};
    T aa[3];
    ceres::QuaternionToAngleAxis(wxyz, aa);
    for (int a = 0; a < 3; ++a) r[3 + a] = T(scale) * aa[a];
    return true;
  }
  CalibrationView view;
  double scale;
};

bool Finite(const Pose& X) { return X.matrix().allFinite(); }

cv::Mat ToCv(const Eigen::Matrix3d& R) {
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = R(r, c);
  return m;
}
cv::Mat ToCv(const Eigen::Vector3d& t) { return (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z()); }
Pose FromCv(const cv::Mat& R, const cv::Mat& t) {
  Pose X = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R.at<double>(r, c);
    X.translation()[r] = t.at<double>(r, 0);
  }
  return X;
}

}  // namespace

Eigen::Matrix3d TranslationInformation(const std::vector<Eigen::Matrix3d>& R) {
  if (R.empty()) return Eigen::Matrix3d::Zero();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : R) sum += r;
  const double n = static_cast<double>(R.size());
  const Eigen::Matrix3d info = n * Eigen::Matrix3d::Identity() - sum.transpose() * sum / n;
  return 0.5 * (info + info.transpose());
}

double TranslationMagnification(const std::vector<Eigen::Matrix3d>& R) {
  const double lambda = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(TranslationInformation(R)).eigenvalues()(0);
  return lambda > 1e-12 ? 1.0 / std::sqrt(lambda) : std::numeric_limits<double>::infinity();
}

double TranslationMagnification(const std::vector<CalibrationView>& views) {
  std::vector<Eigen::Matrix3d> R;
  for (const CalibrationView& v : views) R.push_back(v.X_WE.linear());
  return TranslationMagnification(R);
}

CalibrationResiduals EvaluateCalibration(const std::vector<CalibrationView>& views, const Pose& X_EN,
                                         const Pose& X_WO) {
  CalibrationResiduals r;
  double st = 0.0, sr = 0.0;
  for (const CalibrationView& v : views) {
    const Pose X_pred = X_WO.inverse() * v.X_WE * X_EN;
    r.translation_m.push_back(TranslationError(v.X_ON, X_pred));
    r.rotation_rad.push_back(RotationError(v.X_ON, X_pred));
    st += r.translation_m.back() * r.translation_m.back();
    sr += r.rotation_rad.back() * r.rotation_rad.back();
  }
  if (!views.empty()) {
    r.translation_rmse_m = std::sqrt(st / static_cast<double>(views.size()));
    r.rotation_rmse_rad = std::sqrt(sr / static_cast<double>(views.size()));
  }
  return r;
}

std::string CalibrationViewsProblem(const std::vector<CalibrationView>& views) {
  if (views.size() < 3)
    return "calibration needs at least 3 views, got " + std::to_string(views.size());
  for (size_t i = 0; i < views.size(); ++i)
    if (!Finite(views[i].X_WE) || !Finite(views[i].X_ON))
      return "calibration view " + std::to_string(i) + " has a non-finite pose";
  // the axes of the flange's rotations relative to view 0, for those that turn by more than 1°
  constexpr double kMinTurn_rad = std::numbers::pi / 180.0, kMinAxisAngle_rad = 5.0 * std::numbers::pi / 180.0;
  std::vector<Eigen::Vector3d> axes;
  for (size_t i = 1; i < views.size(); ++i) {
    const Eigen::Vector3d w = LogSO3(views[0].X_WE.linear().transpose() * views[i].X_WE.linear());
    if (w.norm() > kMinTurn_rad) axes.push_back(w.normalized());
  }
  for (size_t i = 0; i < axes.size(); ++i)
    for (size_t j = i + 1; j < axes.size(); ++j)
      if (axes[i].cross(axes[j]).norm() > std::sin(kMinAxisAngle_rad)) return "";
  return "calibration views are degenerate: the flange's rotations between them turn about one axis "
         "(or not at all); add views turned about a second axis at least 5° away";
}

CalibrationResult ClosedFormCalibration(const std::vector<CalibrationView>& views) {
  CalibrationResult res;
  res.message = CalibrationViewsProblem(views);
  if (!res.message.empty()) return res;
  // OpenCV solves A_i X = Z B_i; ours is X_WE,i · X_EN = X_WO · X_ON,i:
  // A_i = X_WE,i in the world→camera slot, B_i = X_ON,i in the
  // base→gripper slot, so that X (base→world) = X_EN and Z (gripper→camera) = X_WO
  std::vector<cv::Mat> R_A, t_A, R_B, t_B;
  for (const CalibrationView& v : views) {
    R_A.push_back(ToCv(Eigen::Matrix3d(v.X_WE.linear())));
    t_A.push_back(ToCv(Eigen::Vector3d(v.X_WE.translation())));
    R_B.push_back(ToCv(Eigen::Matrix3d(v.X_ON.linear())));
    t_B.push_back(ToCv(Eigen::Vector3d(v.X_ON.translation())));
  }
  cv::Mat R_X, t_X, R_Z, t_Z;
  try {
    cv::calibrateRobotWorldHandEye(R_A, t_A, R_B, t_B, R_X, t_X, R_Z, t_Z, cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH);
  } catch (const cv::Exception& e) {
    res.message = std::string("calibration: the closed form failed: ") + e.what();
    return res;
  }
  res.X_EN = FromCv(R_X, t_X);
  res.X_WO = FromCv(R_Z, t_Z);
  res.residuals = EvaluateCalibration(views, res.X_EN, res.X_WO);
  res.ok = Finite(res.X_EN) && Finite(res.X_WO);
  res.message = res.ok ? "closed form (Shah 2013, OpenCV)" : "calibration: the closed form gave a non-finite pose";
  return res;
}

CalibrationResult Calibrate(const std::vector<CalibrationView>& views, const CalibrationOptions& options) {
  const CalibrationResult init = ClosedFormCalibration(views);
  if (!init.ok) return init;
  return RefineCalibration(views, init.X_EN, init.X_WO, options);
}

CalibrationResult RefineCalibration(const std::vector<CalibrationView>& views, const Pose& X_EN_guess,
                                    const Pose& X_WO_guess, const CalibrationOptions& options) {
  CalibrationResult res;
  res.message = CalibrationViewsProblem(views);
  if (!res.message.empty()) return res;
  if (!Finite(X_EN_guess) || !Finite(X_WO_guess)) {
    res.message = "calibration: the initial guess is not finite";
    return res;
  }
  Eigen::Quaterniond q_EN(X_EN_guess.linear()), q_WO(X_WO_guess.linear());
  Eigen::Vector3d p_EN = X_EN_guess.translation(), p_WO = X_WO_guess.translation();
  ceres::Problem problem;
  for (const CalibrationView& v : views) {
    auto* cost = new ceres::AutoDiffCostFunction<ViewResidual, 6, 4, 3, 4, 3>(
        new ViewResidual(v, options.rotation_length_m));
    ceres::LossFunction* loss = options.robust_scale_m > 0.0 ? new ceres::HuberLoss(options.robust_scale_m) : nullptr;
    problem.AddResidualBlock(cost, loss, q_EN.coeffs().data(), p_EN.data(), q_WO.coeffs().data(), p_WO.data());
  }
  problem.SetManifold(q_EN.coeffs().data(), new ceres::EigenQuaternionManifold);
  problem.SetManifold(q_WO.coeffs().data(), new ceres::EigenQuaternionManifold);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-16;
  so.gradient_tolerance = 1e-16;
  so.parameter_tolerance = 1e-14;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  res.iterations = static_cast<int>(summary.iterations.size());
  res.X_EN.linear() = q_EN.normalized().toRotationMatrix();
  res.X_EN.translation() = p_EN;
  res.X_WO.linear() = q_WO.normalized().toRotationMatrix();
  res.X_WO.translation() = p_WO;
  res.residuals = EvaluateCalibration(views, res.X_EN, res.X_WO);
  res.ok = summary.IsSolutionUsable() && summary.termination_type == ceres::CONVERGENCE && Finite(res.X_EN) &&
           Finite(res.X_WO);
  res.message = res.ok ? summary.BriefReport()
                       : "calibration: the Levenberg–Marquardt solve did not converge: " + summary.BriefReport();
  return res;
}

}  // namespace octsuture
