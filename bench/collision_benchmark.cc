// Speed of collision checking: one configuration, and a densely sampled
// stitch path (the needle turned 150° about its axis through the tissue).
#include <numbers>

#include <benchmark/benchmark.h>

#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {
namespace {

void BM_CheckConfiguration(benchmark::State& state) {
  const Scenario s;
  const Workcell w = Workcell::FromScenario(s, "(defaults)");
  const CollisionChecker c = w.MakeChecker(w.X_EN_nominal);
  for (auto _ : state) benchmark::DoNotOptimize(c.Check(s.robot.q_home_rad));
  state.counters["pairs"] = c.num_pairs();
}
BENCHMARK(BM_CheckConfiguration);

void BM_CheckStitchPath(benchmark::State& state) {
  Scenario s;
  s.collision.allow_needle_in_tissue = true;
  const Workcell w = Workcell::FromScenario(s, "(defaults)");
  const CollisionChecker c = w.MakeChecker(w.X_EN_nominal);
  // waypoints: the needle turned about its circle's centre, 0 … 150°, by IK
  std::vector<JointVector> path{s.robot.q_home_rad};
  const Pose X_ON0 = w.NominalX_ON(s);
  const Eigen::Vector3d p_OC = X_ON0 * w.needle.p_NC();
  for (int k = 0; k <= 30; ++k) {
    const double a = (150.0 * std::numbers::pi / 180.0) * k / 30.0;
    Pose turn = Pose::Identity();
    turn.linear() = Eigen::AngleAxisd(a, X_ON0.linear().col(2)).toRotationMatrix();
    turn.translation() = p_OC - turn.linear() * p_OC;
    JointVector q;
    SolveIk(w.robot, w.tool_link, w.X_EN_nominal, w.X_WO * turn * X_ON0, path.back(), &q, s.ik);
    path.push_back(q);
  }
  long samples = 0;
  for (auto _ : state) {
    const PathCollisionReport r = c.CheckPath(path);
    samples = r.samples_checked;
    benchmark::DoNotOptimize(r);
  }
  state.counters["samples_per_path"] = static_cast<double>(samples);
}
BENCHMARK(BM_CheckStitchPath)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace octsuture

BENCHMARK_MAIN();
