#include "sim/scene.h"

#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <mujoco/mujoco.h>

namespace octsuture::sim {
namespace {

std::string Vec(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o << std::setprecision(17) << v.x() << ' ' << v.y() << ' ' << v.z();
  return o.str();
}

std::string PosQuat(const Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  std::ostringstream o;
  o << std::setprecision(17) << "pos=\"" << Vec(X.translation()) << "\" quat=\"" << q.w() << ' ' << q.x() << ' '
    << q.y() << ' ' << q.z() << "\"";
  return o.str();
}

// camera at `eye` looking at `target`, world z up
std::string CameraAxes(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d f = (target - eye).normalized();
  const Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d up = right.cross(f);
  return "pos=\"" + Vec(eye) + "\" xyaxes=\"" + Vec(right) + " " + Vec(up) + "\"";
}

std::string BoxGeom(const std::string& name, const Box& b, const char* material) {
  return "<geom name=\"" + name + "\" type=\"box\" size=\"" + Vec(b.half_size_m) + "\" " + PosQuat(b.X_WB) +
         " material=\"" + material + "\" contype=\"0\" conaffinity=\"0\"/>\n";
}

const char* LinkMaterial(const std::string& link) {
  if (link == "holder") return "holder";
  if (link == "driver") return "steel";
  return "robot";
}

void EmitBody(std::ostringstream& x, const RobotModel& robot, int l, const Pose& X_EN_true, int tool_link,
              const NeedleGeometry& needle) {
  const Link& link = robot.link(l);
  x << "<body name=\"" << link.name << "\" " << PosQuat(link.X_PJ) << ">\n";
  if (link.joint >= 0) {
    const JointLimits& lim = robot.limits()[link.joint];
    x << "<joint name=\"" << link.joint_name << "\" type=\"hinge\" axis=\"" << Vec(link.axis_J) << "\" range=\""
      << std::setprecision(17) << lim.lower_rad << ' ' << lim.upper_rad << "\" limited=\"true\" damping=\"0.5\" armature=\"0.01\"/>\n";
  }
  if (link.mass_kg > 0.0) {
    const Eigen::Matrix3d& I = link.I_Cm;
    x << std::setprecision(17) << "<inertial pos=\"" << Vec(link.p_LCm) << "\" mass=\"" << link.mass_kg
      << "\" fullinertia=\"" << I(0, 0) << ' ' << I(1, 1) << ' ' << I(2, 2) << ' ' << I(0, 1) << ' ' << I(0, 2) << ' '
      << I(1, 2) << "\"/>\n";
  }
  for (const Shape& s : link.shapes) {
    const char* mat = LinkMaterial(link.name);
    if (s.kind == Shape::Kind::kCapsule) {
      const Eigen::Vector3d h = s.X_LS.linear() * Eigen::Vector3d(0, 0, s.half_length_m);
      x << "<geom name=\"" << link.name << "/" << s.name << "\" type=\"capsule\" fromto=\""
        << Vec(s.X_LS.translation() - h) << ' ' << Vec(s.X_LS.translation() + h) << "\" size=\"" << s.radius_m
        << "\" material=\"" << mat << "\" contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n";
    } else if (s.kind == Shape::Kind::kSphere) {
      x << "<geom name=\"" << link.name << "/" << s.name << "\" type=\"sphere\" size=\"" << s.radius_m << "\" "
        << PosQuat(s.X_LS) << " material=\"" << mat << "\" contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n";
    } else {
      x << "<geom name=\"" << link.name << "/" << s.name << "\" type=\"box\" size=\"" << Vec(0.5 * s.box_size_m)
        << "\" " << PosQuat(s.X_LS) << " material=\"" << mat << "\" contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n";
    }
  }
  if (l == tool_link) {
    // the needle, at its true place in the jaws
    x << "<body name=\"needle\" " << PosQuat(X_EN_true) << ">\n";
    x << "<inertial pos=\"0 0 0\" mass=\"1e-4\" diaginertia=\"1e-10 1e-10 1e-10\"/>\n";
    int k = 0;
    for (const NeedleCapsule& c : NeedleCollisionCapsules(needle, 48)) {
      const bool tip = k == 48;
      // the taper point: drawn as a thin capsule; the OCT traces it as the cone it is
      x << "<geom name=\"needle/" << (tip ? std::string("tip") : std::to_string(k)) << "\" type=\"capsule\" fromto=\"" << Vec(c.a_N) << ' ' << Vec(c.b_N)
        << "\" size=\"" << (tip ? 0.25 : 0.5) * needle.width_m << "\" material=\"needle\" contype=\"0\" conaffinity=\"0\"/>\n";
      ++k;
    }
    x << "<site name=\"needle_tip\" pos=\"" << Vec(needle.p_NTip()) << "\" size=\"5e-5\"/>\n";
    x << "</body>\n";
  }
  for (int c = 0; c < robot.num_links(); ++c)
    if (robot.link(c).parent == l) EmitBody(x, robot, c, X_EN_true, tool_link, needle);
  x << "</body>\n";
}

}  // namespace

std::string SceneMjcf(const Scenario& s, const Workcell& w, const Pose& X_EN_true, const Tissue& tissue,
                      const SceneOptions& opt) {
  std::ostringstream x;
  x << std::setprecision(17);
  x << "<mujoco model=\"octsuture\">\n"
    << "<compiler angle=\"radian\" autolimits=\"true\"/>\n"
    << "<option timestep=\"0.001\" gravity=\"0 0 -9.81\" integrator=\"implicit\"/>\n"
    << "<visual><global offwidth=\"" << opt.offscreen_width << "\" offheight=\"" << opt.offscreen_height
    << "\" fovy=\"40\"/><quality shadowsize=\"4096\" offsamples=\"8\"/><map znear=\"0.001\" zfar=\"50\"/>"
    << "<headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.5 0.5 0.5\" specular=\"0.1 0.1 0.1\"/></visual>\n"
    << "<asset>\n"
    << "<texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\"0.55 0.56 0.58\" rgb2=\"0.5 0.51 0.53\" width=\"512\" height=\"512\"/>\n"
    << "<material name=\"table\" texture=\"grid\" texrepeat=\"12 12\" reflectance=\"0.05\"/>\n"
    << "<material name=\"robot\" rgba=\"0.92 0.92 0.9 1\" specular=\"0.4\" shininess=\"0.4\"/>\n"
    << "<material name=\"holder\" rgba=\"0.25 0.27 0.3 1\" specular=\"0.3\"/>\n"
    << "<material name=\"steel\" rgba=\"0.72 0.74 0.78 1\" specular=\"0.9\" shininess=\"0.9\" reflectance=\"0.2\"/>\n"
    << "<material name=\"needle\" rgba=\"0.85 0.86 0.9 1\" specular=\"1\" shininess=\"1\" reflectance=\"0.3\"/>\n"
    << "<material name=\"scanner\" rgba=\"0.15 0.16 0.18 1\" specular=\"0.3\"/>\n"
    << "<material name=\"stage\" rgba=\"0.35 0.38 0.42 1\"/>\n"
    << (s.tissue.material == "porcine_skin" ? "<material name=\"tissue\" rgba=\"0.93 0.72 0.66 1\" specular=\"0.15\"/>\n"
                                             : "<material name=\"tissue\" rgba=\"0.93 0.9 0.84 1\" specular=\"0.3\"/>\n");
  // the tissue's surface mesh, in T (MuJoCo re-centres it; SyncTissue allows for that)
  x << "<mesh name=\"tissue\" vertex=\"";
  for (int n = 0; n < tissue.grid().num_nodes(); ++n) x << Vec(tissue.grid().X_T[n]) << ' ';
  x << "\" face=\"";
  for (const auto& f : tissue.BoundaryTriangles()) x << f[0] << ' ' << f[1] << ' ' << f[2] << ' ';
  x << "\"/>\n</asset>\n<worldbody>\n";
  x << "<light name=\"key\" pos=\"0.6 -0.8 1.6\" dir=\"-0.3 0.5 -1\" diffuse=\"0.7 0.7 0.7\" castshadow=\"true\"/>\n"
    << "<light name=\"fill\" pos=\"-0.5 0.6 1.2\" dir=\"0.4 -0.3 -1\" diffuse=\"0.3 0.3 0.3\" castshadow=\"false\"/>\n";
  const Pose X_WO = opt.has_true_X_WO ? opt.true_X_WO : w.X_WO;
  for (const Obstacle& o : w.obstacles) {
    if (o.name == "tissue") continue;  // the tissue is the mesh below
    if (o.name == "scanner_head") {    // the scanner where it really stands
      x << BoxGeom(o.name, ToBox(X_WO, s.oct.head_O), "scanner");
      continue;
    }
    x << BoxGeom(o.name, o.box, o.name == "table" ? "table" : "stage");
  }
  // the suture, hidden until the stitch is done
  for (int k = 0; k < opt.suture_segments; ++k)
    x << "<geom name=\"suture/" << k << "\" type=\"capsule\" size=\"7.5e-5 1e-4\" pos=\"0 0 -1\" rgba=\"0.2 0.3 0.9 0\" "
      << "contype=\"0\" conaffinity=\"0\"/>\n";
  x << "<geom name=\"tissue\" type=\"mesh\" mesh=\"tissue\" " << PosQuat(tissue.X_WT())
    << " material=\"tissue\" contype=\"0\" conaffinity=\"0\"/>\n";
  // the OCT volume's frame, for pictures
  x << "<site name=\"oct_origin\" " << PosQuat(X_WO) << " size=\"2e-4\" rgba=\"0.2 0.6 1 1\"/>\n";
  // cameras: the whole bench, and the needle over the wound seen along the wound
  const Eigen::Vector3d p_W_focus = w.X_WO * (0.5 * s.oct.field_of_view_m);
  const Eigen::Vector3d along_W = w.X_WO.linear().col(2);  // the wound's direction (C-scan)
  const Eigen::Vector3d across_W = w.X_WO.linear().col(0);
  x << "<camera name=\"overview\" fovy=\"40\" " << CameraAxes(Eigen::Vector3d(0.95, -0.75, 0.75), Eigen::Vector3d(0.22, 0.05, 0.2))
    << "/>\n";
  x << "<camera name=\"closeup\" fovy=\"32\" "
    << CameraAxes(p_W_focus + 0.032 * along_W + 0.006 * across_W + Eigen::Vector3d(0, 0, 0.008), p_W_focus) << "/>\n";
  x << "<camera name=\"wound\" fovy=\"30\" "
    << CameraAxes(p_W_focus + 0.02 * along_W - 0.018 * across_W + Eigen::Vector3d(0, 0, 0.022), p_W_focus) << "/>\n";
  // the robot, from its root link
  const RobotModel& robot = w.robot;
  x << "<body name=\"" << robot.link(0).name << "\">\n";
  for (const Shape& sh : robot.link(0).shapes)
    if (sh.kind == Shape::Kind::kBox)
      x << "<geom name=\"" << robot.link(0).name << "/" << sh.name << "\" type=\"box\" size=\"" << Vec(0.5 * sh.box_size_m)
        << "\" " << PosQuat(sh.X_LS) << " material=\"robot\" contype=\"0\" conaffinity=\"0\"/>\n";
  for (int c = 1; c < robot.num_links(); ++c)
    if (robot.link(c).parent == 0) EmitBody(x, robot, c, X_EN_true, w.tool_link, s.needle);
  x << "</body>\n</worldbody>\n";
  // position servos on every joint: SimArm drives them
  x << "<actuator>\n";
  for (const auto& j : robot.joint_names()) x << "<motor name=\"" << j << "\" joint=\"" << j << "\" gear=\"1\"/>\n";
  x << "</actuator>\n</mujoco>\n";
  return x.str();
}

Scene::Scene(const Scenario& s, const Workcell& w, const Pose& X_EN_true, const Tissue& tissue, const SceneOptions& opt)
    : mjcf_(SceneMjcf(s, w, X_EN_true, tissue, opt)) {
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* name = "octsuture_scene.xml";
  if (mj_makeEmptyFileVFS(&vfs, name, static_cast<int>(mjcf_.size())) != 0)
    throw std::runtime_error("scene: MuJoCo's virtual file system refused the scene");
  const int idx = mj_findFileVFS(&vfs, name);
  std::memcpy(vfs.filedata[idx], mjcf_.data(), mjcf_.size());
  char error[1000] = "";
  m_ = mj_loadXML(name, &vfs, error, sizeof error);
  mj_deleteVFS(&vfs);
  if (!m_) throw std::runtime_error(std::string("scene: MuJoCo could not compile the scene: ") + error);
  d_ = mj_makeData(m_);
  tissue_mesh_ = mj_name2id(m_, mjOBJ_MESH, "tissue");
  tissue_geom_ = mj_name2id(m_, mjOBJ_GEOM, "tissue");
  if (m_->mesh_vertnum[tissue_mesh_] != tissue.grid().num_nodes())
    throw std::runtime_error("scene: MuJoCo changed the tissue mesh's vertices; cannot update it in place");
  SetJointPositions(s.robot.q_home_rad);
  SyncTissue(tissue);
}

Scene::~Scene() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

void Scene::SetJointPositions(const JointVector& q) {
  for (int i = 0; i < 6; ++i) d_->qpos[i] = q[i];
  mj_forward(m_, d_);
}

JointVector Scene::JointPositions() const {
  JointVector q;
  for (int i = 0; i < 6; ++i) q[i] = d_->qpos[i];
  return q;
}

void Scene::SyncTissue(const Tissue& tissue) {
  // the mesh lives in its geom's frame, which MuJoCo placed at the mesh's
  // inertial frame: v_G = R_WGᵀ (v_W − p_WG)
  Eigen::Quaterniond q(m_->geom_quat[4 * tissue_geom_], m_->geom_quat[4 * tissue_geom_ + 1],
                       m_->geom_quat[4 * tissue_geom_ + 2], m_->geom_quat[4 * tissue_geom_ + 3]);
  const Eigen::Matrix3d R_WG = q.toRotationMatrix();
  const Eigen::Vector3d p_WG(m_->geom_pos[3 * tissue_geom_], m_->geom_pos[3 * tissue_geom_ + 1],
                             m_->geom_pos[3 * tissue_geom_ + 2]);
  float* v = m_->mesh_vert + 3 * m_->mesh_vertadr[tissue_mesh_];
  for (int n = 0; n < tissue.grid().num_nodes(); ++n) {
    const Eigen::Vector3d p = R_WG.transpose() * (tissue.NodeW(n) - p_WG);
    for (int a = 0; a < 3; ++a) v[3 * n + a] = static_cast<float>(p[a]);
  }
}

Pose Scene::BodyPose(const std::string& body) const {
  const int b = mj_name2id(m_, mjOBJ_BODY, body.c_str());
  if (b < 0) throw std::out_of_range("scene: no body '" + body + "'");
  return BodyPose(b);
}

Pose Scene::BodyPose(int b) const {
  Pose X = Pose::Identity();
  X.translation() = Eigen::Vector3d(d_->xpos[3 * b], d_->xpos[3 * b + 1], d_->xpos[3 * b + 2]);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = d_->xmat[9 * b + 3 * r + c];
  return X;
}

Pose Scene::HolderPose() const { return BodyPose(m_->body_parentid[mj_name2id(m_, mjOBJ_BODY, "needle")]); }

void Scene::SetNeedleInHolder(const Pose& X_EN) {
  const int b = mj_name2id(m_, mjOBJ_BODY, "needle");
  const Eigen::Quaterniond q(X_EN.linear());
  for (int a = 0; a < 3; ++a) m_->body_pos[3 * b + a] = X_EN.translation()[a];
  m_->body_quat[4 * b] = q.w(), m_->body_quat[4 * b + 1] = q.x(), m_->body_quat[4 * b + 2] = q.y(),
                   m_->body_quat[4 * b + 3] = q.z();
  mj_kinematics(m_, d_);
}

void Scene::HideNeedle() {
  const int b = mj_name2id(m_, mjOBJ_BODY, "needle");
  for (int g = 0; g < m_->ngeom; ++g)
    if (m_->geom_bodyid[g] == b) m_->geom_rgba[4 * g + 3] = 0.0f;
}

void Scene::ShowSuture(const std::vector<Eigen::Vector3d>& p, double radius) {
  int k = 0;
  for (; k + 1 < static_cast<int>(p.size()); ++k) {
    const int g = mj_name2id(m_, mjOBJ_GEOM, ("suture/" + std::to_string(k)).c_str());
    if (g < 0) break;  // more segments than the scene keeps
    const Eigen::Vector3d mid = 0.5 * (p[k] + p[k + 1]), d = p[k + 1] - p[k];
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d.normalized());
    for (int a = 0; a < 3; ++a) m_->geom_pos[3 * g + a] = mid[a];
    m_->geom_quat[4 * g] = q.w(), m_->geom_quat[4 * g + 1] = q.x(), m_->geom_quat[4 * g + 2] = q.y(), m_->geom_quat[4 * g + 3] = q.z();
    m_->geom_size[3 * g] = radius;
    m_->geom_size[3 * g + 1] = 0.5 * d.norm();
    m_->geom_rgba[4 * g + 3] = 1.0f;
  }
  mj_forward(m_, d_);
}

std::vector<std::string> Scene::CameraNames() const {
  std::vector<std::string> out;
  for (int c = 0; c < m_->ncam; ++c) out.emplace_back(mj_id2name(m_, mjOBJ_CAMERA, c));
  return out;
}

}  // namespace octsuture::sim
