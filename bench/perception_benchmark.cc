// Speed of the calibration's per-view work on full-size volumes (800 × 1327
// × 725, the paper's): needle segmentation, ICP (both passes), and the
// Levenberg–Marquardt solve over nine views.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>

#include "sim/oct_sim.h"
#include "octsuture/calibration/calibration.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/perception/needle_perception.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/world.h"

namespace octsuture::sim {
namespace {

// One full-size calibration volume of the bare stage, scanned once.
struct View {
  Scenario s;
  Volume8 v;
  Pose X_ON;  // the needle's true pose in the scanner's true frame
  View() {
    WorldOptions wo;
    wo.tissue_placed = false;  // the bare stage
    World world(WithCoarseTissue(s), "(benchmark)", wo);
    const Workcell& w = world.workcell();
    const TrialTruth& truth = world.truth();
    // the tip toward +x_O and visible, 5 mm deep, the arc's top 0.6 mm below zero delay
    Pose X = Pose::Identity();
    X.linear() = PoseFromXyzRpy(Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, -0.15, -0.7)).linear() *
                 Workcell::NominalR_ON();
    double y_min = INFINITY;
    for (double u = 0.0; u <= s.needle.body_length_m(); u += 0.1e-3)
      y_min = std::min(y_min, (X.linear() * s.needle.BodyPoint(u)).y());
    const Eigen::Vector3d tip = X.linear() * s.needle.p_NTip();
    X.translation() = Eigen::Vector3d(7e-3 - tip.x(), 0.6e-3 + 0.5 * s.needle.width_m - y_min, 5e-3 - tip.z());
    JointVector q = s.robot.q_home_rad;
    SolveIk(w.robot, w.tool_link, truth.X_EN, truth.X_WO * X, s.robot.q_home_rad, &q, s.ik);
    world.scene().SetJointPositions(q);
    X_ON = truth.X_WO.inverse() * w.robot.FramePose(q, w.tool_link) * truth.X_EN;
    v = ScanVolume(world.scanner(), ScanPattern::Volume(s.oct), ProcessorConfig::FromScenario(s.oct), w.X_WO);
  }
};

const View& TheView() {
  static const View view;
  return view;
}

void BM_SegmentNeedleFullVolume(benchmark::State& state) {
  const View& view = TheView();
  size_t points = 0;
  for (auto _ : state) {
    const SegmentationResult r = SegmentNeedle(view.v, SegmentationOptions());
    if (!r.ok) state.SkipWithError(r.message.c_str());
    points = r.cloud_O.size();
  }
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_SegmentNeedleFullVolume)->Unit(benchmark::kMillisecond);

void BM_RegisterNeedleBothPasses(benchmark::State& state) {
  const View& view = TheView();
  const SegmentationResult seg = SegmentNeedle(view.v, SegmentationOptions());
  const NeedleRegistration reg(view.s.needle, view.s.needle_cloud_spacing_m);
  Pose guess = view.X_ON;  // 0.3 mm and 3° off, as after the rough calibration
  guess.translation() += Eigen::Vector3d(0.2e-3, -0.1e-3, 0.2e-3);
  guess.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * guess.linear();
  double tip_um = 0.0;
  for (auto _ : state) {
    const IcpResult r = reg.Register(seg.cloud_O, guess, IcpOptions());
    if (!r.ok) state.SkipWithError(r.message.c_str());
    tip_um = (r.X_ON * view.s.needle.p_NTip() - view.X_ON * view.s.needle.p_NTip()).norm() * 1e6;
  }
  state.counters["points"] = static_cast<double>(seg.cloud_O.size());
  state.counters["tip_error_um"] = tip_um;
}
BENCHMARK(BM_RegisterNeedleBothPasses)->Unit(benchmark::kMillisecond);

void BM_CalibrationSolveNineViews(benchmark::State& state) {
  // nine views of known X_EN, X_WO with 20 µm / 2 mrad noise on X_ON
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  auto random_pose = [&](double t, double a) {
    Vector6d xi;
    for (int i = 0; i < 3; ++i) xi[i] = a * g(rng), xi[3 + i] = t * g(rng);
    return ExpSE3(xi);
  };
  const Pose X_EN = random_pose(0.05, 0.5), X_WO = random_pose(0.3, 0.5);
  std::vector<CalibrationView> views;
  for (int i = 0; i < 9; ++i) {
    const Pose X_WE = random_pose(0.3, 0.4);
    views.push_back({X_WE, random_pose(20e-6, 2e-3) * X_WO.inverse() * X_WE * X_EN});
  }
  for (auto _ : state) {
    const CalibrationResult r = Calibrate(views);
    if (!r.ok) state.SkipWithError(r.message.c_str());
    benchmark::DoNotOptimize(r.X_EN);
  }
}
BENCHMARK(BM_CalibrationSolveNineViews)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace octsuture::sim

BENCHMARK_MAIN();
