// Robot–OCT–needle calibration from paired views (docs/design.md §1 step 1).
//
// Each view i pairs the flange pose X_WE,i (forward kinematics of the
// measured joints) with the needle pose X_ON,i registered in an OCT volume.
// Both unknowns are fixed over the views: the grasp X_EN and the scanner's
// pose X_WO, related by X_ON,i = X_WO⁻¹ · X_WE,i · X_EN (the hand–eye /
// robot–world problem AX = ZB with A = X_WE,i, X = X_EN, Z = X_WO, B = X_ON,i).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/calibration/calibration_options.h"
#include "octsuture/kinematics/se3.h"

namespace octsuture {

struct CalibrationView {
  Pose X_WE = Pose::Identity();
  Pose X_ON = Pose::Identity();
};

// The paper's residual: for every view, the translation and rotation
// between the observed X_ON,i and the predicted X_WO⁻¹ · X_WE,i · X_EN.
struct CalibrationResiduals {
  double translation_rmse_m = 0.0;
  double rotation_rmse_rad = 0.0;
  std::vector<double> translation_m, rotation_rad;  // per view
};
CalibrationResiduals EvaluateCalibration(const std::vector<CalibrationView>& views, const Pose& X_EN,
                                         const Pose& X_WO);


struct CalibrationResult {
  bool ok = false;
  std::string message;  // why not, when !ok; the solver's summary otherwise
  Pose X_EN = Pose::Identity();
  Pose X_WO = Pose::Identity();
  int iterations = 0;
  CalibrationResiduals residuals;
};

// Why this view set cannot determine X_EN and X_WO, or "" when it can: at
// least three views, whose flange rotations relative to the first turn
// about at least two distinct axes (rotations about one axis leave the
// grasp's translation along it undetermined).
std::string CalibrationViewsProblem(const std::vector<CalibrationView>& views);

// How well views of these needle orientations R_i (X_ON,i's rotations, or
// equally the flange's) tell the grasp's translation apart from the
// scanner's: with the rotations known, each view's translation is linear in
// t_EN and t_WO, and once t_WO is eliminated the information on t_EN (per
// unit variance of a view's translation error, in the needle's frame up to
// a fixed rotation) is n·I − (Σ R_i)ᵀ(Σ R_i)/n.  Views that all turn about
// one axis leave it singular along that axis; X_WO's translation has the
// same eigenvalues.
Eigen::Matrix3d TranslationInformation(const std::vector<Eigen::Matrix3d>& R);

// The most a view's translation error (σ per axis) is magnified in the
// grasp's translation estimate by the views' orientations: 1/√λ_min of
// TranslationInformation; infinity where it is singular.
double TranslationMagnification(const std::vector<Eigen::Matrix3d>& R);
// The same for views, from their flange rotations.
double TranslationMagnification(const std::vector<CalibrationView>& views);

// Levenberg–Marquardt (Ceres) over X_EN and X_WO on SE(3) from the initial
// guesses, minimising Σ |r_i|² with r_i = [p error; rotation_length · rotation
// vector error] of view i. Refuses (ok = false, message) a view set that
// CalibrationViewsProblem rejects, non-finite input, and a solve that does
// not converge.
CalibrationResult RefineCalibration(const std::vector<CalibrationView>& views, const Pose& X_EN_guess,
                                    const Pose& X_WO_guess, const CalibrationOptions& options = {});

// The closed form of Shah (2013) through OpenCV's
// calibrateRobotWorldHandEye, with X_WE,i and X_ON,i in the slots that make
// its X = X_EN and Z = X_WO; the same refusals as RefineCalibration.
CalibrationResult ClosedFormCalibration(const std::vector<CalibrationView>& views);

// ClosedFormCalibration, then RefineCalibration from it.
CalibrationResult Calibrate(const std::vector<CalibrationView>& views, const CalibrationOptions& options = {});

}  // namespace octsuture
