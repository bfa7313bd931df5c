// The simulated world as one MuJoCo model: the IRB 120 with holder and
// driver (generated from the same URDF model the core reads), the needle at
// its true grasp, the scanner head, the table, the stage and the tissue
// block, whose deformed surface is a mesh updated from the finite elements.
// MuJoCo's world frame is W, the robot base.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "octsuture/scenario.h"
#include "octsuture/kinematics/workcell.h"
#include "sim/tissue.h"

struct mjModel_;
struct mjData_;

namespace octsuture::sim {

struct SceneOptions {
  int offscreen_width = 1280, offscreen_height = 960;  // caps the offscreen picture size
  // where the scanner really is (ground truth); without it, the nominal X_WO
  bool has_true_X_WO = false;
  Pose true_X_WO = Pose::Identity();
  int suture_segments = 160;  // capsules kept hidden until ShowSuture
};

class Scene {
 public:
  // X_EN_true: where the needle really is in the jaws (ground truth).
  Scene(const Scenario& s, const Workcell& w, const Pose& X_EN_true, const Tissue& tissue,
        const SceneOptions& options = {});
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  const mjModel_* model() const { return m_; }
  mjData_* data() { return d_; }
  const std::string& mjcf() const { return mjcf_; }

  // joint positions into the model, then forward kinematics
  void SetJointPositions(const JointVector& q);
  JointVector JointPositions() const;
  // copies the tissue's deformed surface into the model's mesh
  void SyncTissue(const Tissue& tissue);
  // pose X_WB of a body by name
  Pose BodyPose(const std::string& body) const;
  Pose BodyPose(int body_id) const;
  std::vector<std::string> CameraNames() const;
  // after withdrawal the needle leaves the picture
  void HideNeedle();
  // the needle's pose in the body that holds it (the tool link's: X_EN),
  // set: the needle moved in the jaws (the kinematics recomputed)
  void SetNeedleInHolder(const Pose& X_EN);
  // the pose in W the needle would have held by the jaws at X_EN, now
  Pose HolderPose() const;
  // the suture thread through the points (W), as a chain of capsules
  void ShowSuture(const std::vector<Eigen::Vector3d>& p_W, double radius_m = 75e-6);
  int tissue_mesh() const { return tissue_mesh_; }

 private:
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::string mjcf_;
  int tissue_mesh_ = -1, tissue_geom_ = -1;
};

// The MJCF text of the scene (the model above is compiled from it).
std::string SceneMjcf(const Scenario& s, const Workcell& w, const Pose& X_EN_true, const Tissue& tissue,
                      const SceneOptions& options);

}  // namespace octsuture::sim
