#include "calibration_bench.h"

#include <algorithm>

namespace octsuture::sim {
namespace {

SceneOptions TruthOptions(const TrialTruth& t) {
  SceneOptions so;
  so.has_true_X_WO = true;
  so.true_X_WO = t.X_WO;
  return so;
}

SimArmOptions ArmOptions(const Scenario& s) {
  SimArmOptions ao;
  ao.repeatability_m = s.errors.repeatability ? s.robot.repeatability_m : 0.0;
  ao.seed = s.seed ^ 0xa53ULL;
  return ao;
}

}  // namespace

Scenario CalibrationBench::ForCalibration(Scenario s) {
  s.tissue.mesh.fine_spacing_m = std::max(s.tissue.mesh.fine_spacing_m, 1.0e-3);
  s.tissue.mesh.top_spacing_m = std::max(s.tissue.mesh.top_spacing_m, 0.5e-3);
  return s;
}

CalibrationBench::CalibrationBench(const Scenario& scenario, const std::string& source)
    : s(ForCalibration(scenario)),
      w(Workcell::FromScenario(s, source)),
      truth(SampleTruth(s, w)),
      tissue(s, w.X_LW.inverse() * TissueFrameInBench(s)),
      scene(s, w, truth.X_EN, tissue, TruthOptions(truth)),
      arm((scene.SetJointPositions(s.robot.q_home_rad), &scene), w.robot, nullptr, ArmOptions(s)),
      scanner(s, scene, tissue, truth.X_WO) {
  scanner.set_image_tissue(false);
}

Pose CalibrationBench::TrueX_ON() const {
  return truth.X_WO.inverse() * w.robot.FramePose(scene.JointPositions(), w.tool_link) * truth.X_EN;
}

}  // namespace octsuture::sim
