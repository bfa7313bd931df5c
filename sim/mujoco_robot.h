// The robot as MuJoCo sees it: the same URDF compiled by MuJoCo's own URDF
// reader.  Used by the simulated world and to check that MuJoCo's and the
// core's kinematics agree.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "octsuture/kinematics/robot_model.h"

namespace octsuture::sim {

class MujocoRobot {
 public:
  // Compiles the URDF with MuJoCo; throws with MuJoCo's message on failure.
  static MujocoRobot FromUrdf(const std::string& path);
  ~MujocoRobot();
  MujocoRobot(MujocoRobot&&) noexcept;
  MujocoRobot& operator=(MujocoRobot&&) noexcept;

  int num_joints() const;
  // body names in MuJoCo's order (the world body first)
  std::vector<std::string> body_names() const;
  // poses X_WB of every body (world frame = URDF root) after mj_kinematics at q
  std::vector<Pose> BodyPoses(const JointVector& q);
  // joint names in qpos order
  std::vector<std::string> joint_names() const;

 private:
  struct Impl;
  explicit MujocoRobot(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace octsuture::sim
