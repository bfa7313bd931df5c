#include "octsuture/kinematics/workcell.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <stdexcept>

namespace octsuture {
Box ToBox(const Pose& X_WF, const BoxParam& b) {
  Box out;
  out.X_WB = X_WF * PoseFromXyzRpy(b.center_m, b.rpy_rad);
  out.half_size_m = 0.5 * b.size_m;
  return out;
}

CollisionChecker::CollisionChecker(const RobotModel& model, std::vector<Obstacle> obstacles,
                                   const NeedleGeometry& needle, const std::string& tool_link, const Pose& X_EN,
                                   const CollisionOptions& options)
    : model_(&model), obstacles_(std::move(obstacles)), options_(options) {
  // the root link's shapes stand still: they join the obstacles
  for (int l = 0; l < model.num_links(); ++l) {
    for (const Shape& s : model.link(l).shapes) {
      const bool fixed = model.RigidGroup(l) == model.RigidGroup(0);
      if (fixed) {
        if (s.kind != Shape::Kind::kBox)
          throw std::runtime_error(model.source() + ": link '" + model.link(l).name +
                                   "': shapes of the fixed base must be boxes");
        obstacles_.push_back({model.link(l).name + "/" + s.name, {s.X_LS, 0.5 * s.box_size_m}});
        continue;
      }
      if (s.kind == Shape::Kind::kBox)
        throw std::runtime_error(model.source() + ": link '" + model.link(l).name + "', shape '" + s.name +
                                 "': moving links take capsules (cylinders) and spheres only");
      const Eigen::Vector3d h = s.X_LS.linear() * Eigen::Vector3d(0.0, 0.0, s.half_length_m);
      bodies_.push_back({model.link(l).name + "/" + s.name, l, s.X_LS.translation() - h, s.X_LS.translation() + h,
                         s.radius_m, false});
    }
  }
  const int tool = model.LinkIndex(tool_link);
  int k = 0;
  for (const NeedleCapsule& c : NeedleCollisionCapsules(needle))
    bodies_.push_back({"needle/" + std::to_string(k++), tool, X_EN * c.a_N, X_EN * c.b_N, c.radius_m, true});

  for (const Obstacle& o : obstacles_) obstacle_is_tissue_.push_back(o.name == "tissue");

  // pairs: not within one rigid group, not across one revolute joint
  std::vector<Pair> needle_env, needle_self, robot_env, robot_self;
  for (size_t i = 0; i < bodies_.size(); ++i) {
    const int gi = model.RigidGroup(bodies_[i].link);
    for (size_t j = i + 1; j < bodies_.size(); ++j) {
      const int gj = model.RigidGroup(bodies_[j].link);
      if (gi == gj || model.ParentGroup(gi) == gj || model.ParentGroup(gj) == gi) continue;
      (bodies_[i].needle || bodies_[j].needle ? needle_self : robot_self)
          .push_back({static_cast<int>(i), static_cast<int>(j), false, 0.0, false});
    }
    const bool next_to_base = model.ParentGroup(gi) == model.RigidGroup(0);
    for (size_t o = 0; o < obstacles_.size(); ++o) {
      const bool base_shape = obstacles_[o].name.find('/') != std::string::npos;
      if (base_shape && next_to_base) continue;  // link 1 turns on the base
      if (bodies_[i].needle)
        needle_env.push_back({static_cast<int>(i), static_cast<int>(o), true, options_.needle_padding_m, false});
      else
        robot_env.push_back({static_cast<int>(i), static_cast<int>(o), true, 0.0, true});
    }
  }
  for (const std::vector<Pair>* group : {&needle_env, &needle_self, &robot_env, &robot_self})
    pairs_.insert(pairs_.end(), group->begin(), group->end());
  for (const Obstacle& o : obstacles_) X_BW_.push_back(o.box.X_WB.inverse());

  // reach of each joint: a bound on the distance from its origin to any point
  // it moves, by the triangle inequality along the chain (valid for every q)
  reach_m_.assign(model.num_joints(), 0.0);
  for (const Body& b : bodies_) {
    double r = std::max(b.a_L.norm(), b.b_L.norm()) + b.radius_m;
    for (int l = b.link; l >= 0; l = model.link(l).parent) {
      const int j = model.link(l).joint;
      if (j >= 0) reach_m_[j] = std::max(reach_m_[j], r);
      r += model.link(l).X_PJ.translation().norm();
    }
  }
}

CollisionReport CollisionChecker::CheckImpl(const JointVector& q, bool stop_at_first, double arm_padding_m) const {
  std::vector<Pose> X_WL;
  model_->LinkPoses(q, &X_WL);
  std::vector<Capsule> caps(bodies_.size());
  for (size_t i = 0; i < bodies_.size(); ++i) {
    const Pose& X = X_WL[bodies_[i].link];
    caps[i] = {X * bodies_[i].a_L, X * bodies_[i].b_L, bodies_[i].radius_m};
  }
  CollisionReport r;
  auto consider = [&](double clearance, const std::string& a, const std::string& b, double extra = 0.0) {
    if (clearance < r.min_clearance_m) {
      r.min_clearance_m = clearance;
      r.closest = {a, b, clearance};
    }
    if (clearance < options_.padding_m + extra) {
      r.collision = true;
      r.contacts.push_back({a, b, clearance});
    }
  };
  // A pair is passed over where a lower bound on its clearance (from the
  // capsules' bounding spheres: their centres' distance less their half
  // lengths and radii) clears both the padding and the least clearance so
  // far, so that the collision, the least clearance and its pair are those
  // of every pair computed exactly; the needle's pairs, checked first, leave
  // few (the bounds compared squared)
  std::vector<Eigen::Vector3d> mid(bodies_.size());
  std::vector<double> reach(bodies_.size());
  for (size_t i = 0; i < bodies_.size(); ++i)
    mid[i] = 0.5 * (caps[i].a + caps[i].b), reach[i] = 0.5 * (caps[i].b - caps[i].a).norm() + caps[i].radius_m;
  for (const Pair& p : pairs_) {
    const Body& body = bodies_[p.body];
    const Capsule& c = caps[p.body];
    if (p.obstacle && body.needle && obstacle_is_tissue_[p.other] && options_.allow_needle_in_tissue) continue;
    const double extra = p.arm_env ? arm_padding_m : p.extra;
    const double pass = std::max(std::max(options_.padding_m + extra, 0.0), r.min_clearance_m);  // (may be ∞)
    double d2, at_least;  // the squared distance between the spheres' centres (or the centre and the box), its least
    if (p.obstacle) {
      const Eigen::Vector3d m_B = X_BW_[p.other] * mid[p.body];
      d2 = (m_B.cwiseAbs() - obstacles_[p.other].box.half_size_m).cwiseMax(0.0).squaredNorm();
      at_least = pass + reach[p.body];
    } else {
      d2 = (mid[p.body] - mid[p.other]).squaredNorm();
      at_least = pass + reach[p.body] + reach[p.other];
    }
    if (at_least >= 0.0 && d2 > at_least * at_least) continue;
    if (p.obstacle) {
      const double clearance = Clearance(c, obstacles_[p.other].box);
      consider(clearance, body.name, obstacles_[p.other].name, extra);
      if (p.arm_env && clearance < options_.padding_m + arm_padding_m)
        r.arm_clearance_m = std::min(r.arm_clearance_m, clearance);
    } else
      consider(Clearance(c, caps[p.other]), body.name, bodies_[p.other].name);
    if (stop_at_first && r.collision) return r;
  }
  return r;
}

CollisionReport CollisionChecker::Check(const JointVector& q) const {
  return CheckImpl(q, false, options_.arm_padding_m);
}

PathCollisionReport CollisionChecker::CheckPath(const std::vector<JointVector>& path) const {
  PathCollisionReport out;
  if (path.empty()) return out;
  // an arm that starts within its padding (yet clear of padding_m) is held
  // to the clearance it starts with
  double arm_padding = options_.arm_padding_m;
  if (arm_padding > 0.0) {
    const CollisionReport start = CheckImpl(path[0], false, arm_padding);
    if (start.arm_clearance_m > options_.padding_m)
      arm_padding = std::min(arm_padding, start.arm_clearance_m - options_.padding_m - 1e-9);
  }
  auto check_sample = [&](const JointVector& q, int seg, double frac) {
    ++out.samples_checked;
    CollisionReport r = CheckImpl(q, true, arm_padding);
    out.min_clearance_m = std::min(out.min_clearance_m, r.min_clearance_m);
    if (r.collision) {
      out.collision = true;
      out.first_segment = seg;
      out.first_fraction = frac;
      out.at_first = std::move(r);
    }
    return out.collision;
  };
  if (check_sample(path[0], 0, 0.0)) return out;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    // the largest motion of any point is at most Σ |Δq_j| · reach_j
    double motion = 0.0;
    for (int j = 0; j < model_->num_joints(); ++j) motion += std::abs(path[i + 1][j] - path[i][j]) * reach_m_[j];
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / options_.path_resolution_m)));
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      if (check_sample(path[i] + f * (path[i + 1] - path[i]), static_cast<int>(i), f)) return out;
    }
  }
  return out;
}

Workcell Workcell::FromScenario(const Scenario& s, const std::string& source) {
  Workcell w;
  const std::string urdf = ProjectPath(s.robot.urdf);
  if (!std::filesystem::exists(urdf))
    throw std::runtime_error(source + ": key 'robot.urdf': file not found: " + urdf);
  w.robot = RobotModel::FromUrdfFile(urdf);
  w.needle = s.needle;
  try {
    w.tool_link = w.robot.LinkIndex("tool0");
    w.jaw_link = w.robot.LinkIndex("driver_jaw");
  } catch (const std::out_of_range& e) {
    throw std::runtime_error(source + ": key 'robot.urdf': " + e.what() + " (the tool frames tool0 and driver_jaw are required)");
  }
  for (int i = 0; i < 6; ++i) {
    const JointLimits& lim = w.robot.limits()[i];
    if (s.robot.q_home_rad[i] < lim.lower_rad || s.robot.q_home_rad[i] > lim.upper_rad)
      throw std::runtime_error(source + ": key 'robot.q_home_rad': element " + std::to_string(i) + " = " +
                               std::to_string(s.robot.q_home_rad[i]) + " rad is outside " + w.robot.joint_names()[i] +
                               "'s limits [" + std::to_string(lim.lower_rad) + ", " + std::to_string(lim.upper_rad) + "]");
  }
  w.X_LW = s.robot.X_LW.ToPose();
  const Pose X_WL = w.X_LW.inverse();
  w.X_WO = X_WL * s.oct.X_LO.ToPose();
  w.X_ED = w.robot.FramePose(JointVector::Zero(), w.tool_link).inverse() *
           w.robot.FramePose(JointVector::Zero(), w.jaw_link);
  w.X_EN_nominal = w.X_ED * GraspToX_DN(s.needle, s.grasp.nominal);
  w.obstacles = {{"table", ToBox(X_WL, s.scene.table)},
                 {"stage", ToBox(X_WL, s.scene.stage)},
                 {"tissue", ToBox(X_WL, s.scene.tissue_block)},
                 {"scanner_head", ToBox(w.X_WO, s.oct.head_O)}};
  w.head_O = ToBox(Pose::Identity(), s.oct.head_O);
  w.collision.padding_m = s.collision.padding_m;
  w.collision.arm_padding_m = s.collision.arm_padding_m;
  w.collision.path_resolution_m = s.collision.path_resolution_m;
  w.collision.allow_needle_in_tissue = s.collision.allow_needle_in_tissue;
  return w;
}

CollisionChecker Workcell::MakeChecker(const Pose& X_EN) const { return MakeChecker(X_EN, collision); }

void Workcell::PlaceScannerHead(const Pose& X_WO_at) {
  for (Obstacle& ob : obstacles)
    if (ob.name == "scanner_head") ob.box.X_WB = X_WO_at * head_O.X_WB;
}

CollisionChecker Workcell::MakeChecker(const Pose& X_EN, const CollisionOptions& options) const {
  return CollisionChecker(robot, obstacles, needle, robot.link(tool_link).name, X_EN, options);
}

Eigen::Matrix3d Workcell::NominalR_ON() {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitY();   // x_N: tip down the A-scan
  R.col(2) = Eigen::Vector3d::UnitZ();   // z_N: along the C-scan
  R.col(1) = R.col(2).cross(R.col(0));   // y_N = z × x = −x_O
  return R;
}

Pose Workcell::NominalX_ON(const Scenario& s) const {
  Pose X = Pose::Identity();
  X.linear() = NominalR_ON();
  X.translation() = 0.5 * s.oct.field_of_view_m;
  return X;
}

std::vector<Pose> SampleWorkspaceX_ON(const Scenario& s, int count, double cube_m, double max_angle_rad,
                                      std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5), angle(0.0, max_angle_rad);
  std::normal_distribution<double> gauss;
  const Eigen::Vector3d centre = 0.5 * s.oct.field_of_view_m;
  std::vector<Pose> out;
  out.reserve(count);
  for (int i = 0; i < count; ++i) {
    Pose X = Pose::Identity();
    X.translation() = centre + cube_m * Eigen::Vector3d(u(rng), u(rng), u(rng));
    Eigen::Vector3d axis(gauss(rng), gauss(rng), gauss(rng));
    axis.normalize();
    X.linear() = Eigen::AngleAxisd(angle(rng), axis).toRotationMatrix() * Workcell::NominalR_ON();
    out.push_back(X);
  }
  return out;
}

}  // namespace octsuture
