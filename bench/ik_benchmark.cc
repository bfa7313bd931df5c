// IK speed and success on needle poses in the OCT workspace: octsuture's
// solver beside KDL's ChainIkSolverPos_LMA on the same chain (built from the
// same URDF) and the same poses.  Success for both is judged by the same
// forward kinematics: position residual < 1 µm, rotation residual < 1e-6 rad,
// joints within limits.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <numbers>

#include <benchmark/benchmark.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <urdf_parser/urdf_parser.h>

#include "octsuture/kinematics/ik.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {
namespace {

constexpr int kPoses = 10000;
constexpr double kPositionOk_m = 1e-6;
constexpr double kRotationOk_rad = 1e-6;

struct Fixture {
  Scenario s;
  Workcell w = Workcell::FromScenario(s, "(defaults)");
  std::vector<Pose> X_WN;  // targets of the needle frame
  Fixture() {
    for (const Pose& X_ON : SampleWorkspaceX_ON(s, kPoses, 10e-3, 30.0 * std::numbers::pi / 180.0, 2024))
      X_WN.push_back(w.X_WO * X_ON);
  }
  bool Ok(const JointVector& q, const Pose& target) const {
    const Pose X = w.robot.FramePose(q, w.tool_link) * w.X_EN_nominal;
    return TranslationError(X, target) < kPositionOk_m && RotationError(X, target) < kRotationOk_rad &&
           w.robot.WithinLimits(q, 1e-12);
  }
};

const Fixture& F() {
  static const Fixture f;
  return f;
}

KDL::Frame ToKdl(const Pose& X) {
  const Eigen::Matrix3d& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(X.translation().x(), X.translation().y(), X.translation().z()));
}

KDL::Frame ToKdl(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w), KDL::Vector(p.position.x, p.position.y, p.position.z));
}

// base_link → tool0 from the URDF, then the needle grasp as a fixed segment
KDL::Chain KdlChain(const Fixture& f) {
  const auto urdf = urdf::parseURDFFile(ProjectPath(f.s.robot.urdf));
  if (!urdf) std::abort();
  std::vector<urdf::JointConstSharedPtr> joints;
  for (auto l = urdf->getLink("tool0"); l && l->parent_joint; l = urdf->getLink(l->parent_joint->parent_link_name))
    joints.push_back(l->parent_joint);
  std::reverse(joints.begin(), joints.end());
  KDL::Chain chain;
  for (const auto& j : joints) {
    const KDL::Frame origin = ToKdl(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::REVOLUTE) {
      const KDL::Vector axis = origin.M * KDL::Vector(j->axis.x, j->axis.y, j->axis.z);
      chain.addSegment(KDL::Segment(j->child_link_name, KDL::Joint(j->name, origin.p, axis, KDL::Joint::RotAxis), origin));
    } else {
      chain.addSegment(KDL::Segment(j->child_link_name, KDL::Joint(j->name, KDL::Joint::None), origin));
    }
  }
  chain.addSegment(KDL::Segment("needle", KDL::Joint(KDL::Joint::None), ToKdl(f.w.X_EN_nominal)));
  // the chain must agree with the core before its timings mean anything
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::JntArray q(6);
  for (int i = 0; i < 6; ++i) q(i) = f.s.robot.q_home_rad[i];
  KDL::Frame X;
  fk.JntToCart(q, X);
  const Pose ours = f.w.robot.FramePose(f.s.robot.q_home_rad, f.w.tool_link) * f.w.X_EN_nominal;
  const Eigen::Vector3d p(X.p.x(), X.p.y(), X.p.z());
  if ((p - ours.translation()).norm() > 1e-12) {
    std::cerr << "KDL chain disagrees with the core's forward kinematics\n";
    std::abort();
  }
  return chain;
}

void Report(benchmark::State& state, std::vector<double>& times, long ok, long total) {
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  state.counters["median_us"] = times[times.size() / 2] * 1e6;
  state.counters["success_rate"] = static_cast<double>(ok) / static_cast<double>(total);
  state.SetItemsProcessed(total);
}

void BM_IkOctsuture(benchmark::State& state) {
  const Fixture& f = F();
  std::vector<double> times;
  long ok = 0, total = 0;
  for (auto _ : state) {
    for (const Pose& target : f.X_WN) {
      JointVector q;
      const auto t0 = std::chrono::steady_clock::now();
      SolveIk(f.w.robot, f.w.tool_link, f.w.X_EN_nominal, target, f.s.robot.q_home_rad, &q, f.s.ik);
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      ok += f.Ok(q, target);
      ++total;
    }
  }
  Report(state, times, ok, total);
}
BENCHMARK(BM_IkOctsuture)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_IkKdlLma(benchmark::State& state) {
  const Fixture& f = F();
  const KDL::Chain chain = KdlChain(f);
  // eps on the weighted error norm; weights: KDL's defaults (1 for m, 0.01 for rad)
  KDL::ChainIkSolverPos_LMA solver(chain, 1e-10, 500, 1e-15);
  KDL::JntArray seed(6), out(6);
  for (int i = 0; i < 6; ++i) seed(i) = f.s.robot.q_home_rad[i];
  std::vector<double> times;
  long ok = 0, total = 0;
  for (auto _ : state) {
    for (const Pose& target : f.X_WN) {
      const KDL::Frame goal = ToKdl(target);
      const auto t0 = std::chrono::steady_clock::now();
      solver.CartToJnt(seed, goal, out);
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      JointVector q;
      for (int i = 0; i < 6; ++i) q[i] = out(i);
      ok += f.Ok(q, target);
      ++total;
    }
  }
  Report(state, times, ok, total);
}
BENCHMARK(BM_IkKdlLma)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace
}  // namespace octsuture

BENCHMARK_MAIN();
