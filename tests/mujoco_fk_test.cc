// One source of truth: MuJoCo compiles the same URDF the core reads, and
// both must put every link in the same place.
#include <algorithm>
#include <iostream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "sim/mujoco_robot.h"
#include "octsuture/kinematics/robot_model.h"
#include "test_util.h"

namespace octsuture {
namespace {

constexpr double kPositionTol_m = 1e-9;
constexpr double kRotationTol_rad = 1e-9;
constexpr int kConfigurations = 1000;

TEST(MujocoAgreesWithCore, OnEveryLinkAtRandomConfigurations) {
  const std::string urdf = testing::DefaultUrdf();
  const RobotModel core = RobotModel::FromUrdfFile(urdf);
  sim::MujocoRobot mj = sim::MujocoRobot::FromUrdf(urdf);
  ASSERT_EQ(mj.num_joints(), 6);
  ASSERT_EQ(mj.joint_names(), core.joint_names());

  // every link of the URDF, including the fixed tool frames, is a MuJoCo body
  const std::vector<std::string> names = mj.body_names();
  std::vector<std::pair<int, int>> pairs;  // core link, MuJoCo body
  for (int l = 0; l < core.num_links(); ++l) {
    const auto it = std::find(names.begin(), names.end(), core.link(l).name);
    ASSERT_NE(it, names.end()) << "MuJoCo has no body '" << core.link(l).name << "'";
    pairs.emplace_back(l, static_cast<int>(it - names.begin()));
  }

  std::mt19937_64 rng(42);
  std::vector<Pose> X_WL;
  double worst_p = 0.0, worst_r = 0.0;
  for (int t = 0; t < kConfigurations; ++t) {
    const JointVector q = testing::RandomConfiguration(core, rng);
    core.LinkPoses(q, &X_WL);
    const std::vector<Pose> X_WB = mj.BodyPoses(q);
    for (const auto& [l, b] : pairs) {
      worst_p = std::max(worst_p, TranslationError(X_WL[l], X_WB[b]));
      worst_r = std::max(worst_r, RotationError(X_WL[l], X_WB[b]));
    }
  }
  EXPECT_LT(worst_p, kPositionTol_m);
  EXPECT_LT(worst_r, kRotationTol_rad);
  std::ostringstream report;
  report << std::scientific << worst_p << " m, " << worst_r << " rad";
  RecordProperty("worst_error", report.str());
  std::cout << "worst disagreement over " << kConfigurations << " configurations and " << pairs.size()
            << " links: " << report.str() << "\n";
}

}  // namespace
}  // namespace octsuture
