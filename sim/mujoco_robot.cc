#include "sim/mujoco_robot.h"

#include <stdexcept>

#include <mujoco/mujoco.h>

namespace octsuture::sim {

struct MujocoRobot::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  ~Impl() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

MujocoRobot::MujocoRobot(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MujocoRobot::~MujocoRobot() = default;
MujocoRobot::MujocoRobot(MujocoRobot&&) noexcept = default;
MujocoRobot& MujocoRobot::operator=(MujocoRobot&&) noexcept = default;

MujocoRobot MujocoRobot::FromUrdf(const std::string& path) {
  char error[1000] = "";
  auto impl = std::make_unique<Impl>();
  impl->m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  if (!impl->m) throw std::runtime_error(path + ": MuJoCo could not load the URDF: " + error);
  impl->d = mj_makeData(impl->m);
  if (impl->m->nq != 6) throw std::runtime_error(path + ": MuJoCo sees " + std::to_string(impl->m->nq) + " joint coordinates, expected 6");
  return MujocoRobot(std::move(impl));
}

int MujocoRobot::num_joints() const { return impl_->m->nq; }

std::vector<std::string> MujocoRobot::body_names() const {
  std::vector<std::string> out;
  for (int b = 0; b < impl_->m->nbody; ++b) out.emplace_back(mj_id2name(impl_->m, mjOBJ_BODY, b) ? mj_id2name(impl_->m, mjOBJ_BODY, b) : "");
  return out;
}

std::vector<std::string> MujocoRobot::joint_names() const {
  std::vector<std::string> out;
  for (int j = 0; j < impl_->m->njnt; ++j) out.emplace_back(mj_id2name(impl_->m, mjOBJ_JOINT, j));
  return out;
}

std::vector<Pose> MujocoRobot::BodyPoses(const JointVector& q) {
  for (int i = 0; i < 6; ++i) impl_->d->qpos[i] = q[i];
  mj_kinematics(impl_->m, impl_->d);
  std::vector<Pose> out(impl_->m->nbody);
  for (int b = 0; b < impl_->m->nbody; ++b) {
    const mjtNum* x = impl_->d->xpos + 3 * b;   // (nbody x 3)
    const mjtNum* R = impl_->d->xmat + 9 * b;   // (nbody x 9), row-major
    Pose X = Pose::Identity();
    X.translation() = Eigen::Vector3d(x[0], x[1], x[2]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) X.linear()(r, c) = R[3 * r + c];
    out[b] = X;
  }
  return out;
}

}  // namespace octsuture::sim
