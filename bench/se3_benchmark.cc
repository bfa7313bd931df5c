// Speed of the geometry and kinematics primitives the solvers call in their inner loops.
#include <random>

#include <benchmark/benchmark.h>

#include "octsuture/kinematics/robot_model.h"
#include "octsuture/scenario.h"
#include "octsuture/kinematics/se3.h"

namespace octsuture {
namespace {

Vector6d Twist(int i) {
  std::mt19937_64 rng(i);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vector6d xi;
  for (int k = 0; k < 6; ++k) xi[k] = u(rng);
  return xi;
}

void BM_ExpSE3(benchmark::State& state) {
  const Vector6d xi = Twist(1);
  for (auto _ : state) benchmark::DoNotOptimize(ExpSE3(xi));
}
BENCHMARK(BM_ExpSE3);

void BM_LogSE3(benchmark::State& state) {
  const Pose X = ExpSE3(Twist(2));
  for (auto _ : state) benchmark::DoNotOptimize(LogSE3(X));
}
BENCHMARK(BM_LogSE3);

void BM_LeftJacobianSE3(benchmark::State& state) {
  const Vector6d xi = Twist(3);
  for (auto _ : state) benchmark::DoNotOptimize(LeftJacobianSE3(xi));
}
BENCHMARK(BM_LeftJacobianSE3);

void BM_ForwardKinematicsTool0(benchmark::State& state) {
  const RobotModel m = RobotModel::FromUrdfFile(ProjectPath("models/irb120/irb120_suturing.urdf"));
  const int e = m.LinkIndex("tool0");
  const JointVector q = Scenario().robot.q_home_rad;
  for (auto _ : state) benchmark::DoNotOptimize(m.FramePose(q, e));
}
BENCHMARK(BM_ForwardKinematicsTool0);

void BM_PointJacobian(benchmark::State& state) {
  const RobotModel m = RobotModel::FromUrdfFile(ProjectPath("models/irb120/irb120_suturing.urdf"));
  const int e = m.LinkIndex("tool0");
  const JointVector q = Scenario().robot.q_home_rad;
  for (auto _ : state) benchmark::DoNotOptimize(m.PointJacobian(q, e, Eigen::Vector3d(0, 0, 0.155)));
}
BENCHMARK(BM_PointJacobian);

}  // namespace
}  // namespace octsuture

BENCHMARK_MAIN();
