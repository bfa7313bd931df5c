// The bench as the core knows it: the robot with its tool, the needle at its
// (estimated) grasp, the OCT frame and the static obstacles, and collision
// checking of configurations and joint paths against all of them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "octsuture/kinematics/collision.h"
#include "octsuture/kinematics/needle.h"
#include "octsuture/kinematics/robot_model.h"
#include "octsuture/scenario.h"

namespace octsuture {

struct Obstacle {
  std::string name;  // table, stage, tissue, scanner_head, or a root-link shape
  Box box;           // in W
};

struct CollisionOptions {
  double padding_m = 0.0;
  double needle_padding_m = 0.0;  // more clearance between the needle and the obstacles (an uncertain grasp)
  // more clearance between the arm's links (the driver's included, not the
  // needle) and the obstacles: the arm's absolute accuracy, which puts its
  // true links elsewhere than its kinematic model does. A path that starts
  // nearer than this (but clear of padding_m) is held only to the clearance
  // it starts with: leaving is no closer than staying.
  double arm_padding_m = 0.0;
  double path_resolution_m = 0.2e-3;
  bool allow_needle_in_tissue = false;
};

struct Contact {
  std::string body_a, body_b;  // "link/shape" names, or obstacle names
  double clearance_m = 0.0;    // < padding: a collision
};

struct CollisionReport {
  bool collision = false;
  std::vector<Contact> contacts;     // every pair closer than the padding
  double min_clearance_m = INFINITY; // over all checked pairs
  Contact closest;                   // the pair with min_clearance_m
  // the least clearance between an arm link and an obstacle, where under
  // padding_m + arm_padding_m (else ∞)
  double arm_clearance_m = INFINITY;
};

struct PathCollisionReport {
  bool collision = false;
  int samples_checked = 0;
  int first_segment = -1;        // index i of the path segment q_i → q_{i+1} that collides
  double first_fraction = 0.0;   // where along it, in [0, 1]
  CollisionReport at_first;      // the report at that sample
  double min_clearance_m = INFINITY;
};

class CollisionChecker {
 public:
  // The needle (model capsules) is attached to link `tool_link` at X_EN.
  CollisionChecker(const RobotModel& model, std::vector<Obstacle> obstacles, const NeedleGeometry& needle,
                   const std::string& tool_link, const Pose& X_EN, const CollisionOptions& options);

  CollisionReport Check(const JointVector& q) const;
  // Checks the piecewise-linear joint path densely: between samples no point
  // of the robot, tool or needle moves more than path_resolution_m.
  PathCollisionReport CheckPath(const std::vector<JointVector>& path) const;

  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  const CollisionOptions& options() const { return options_; }
  int num_moving_bodies() const { return static_cast<int>(bodies_.size()); }
  int num_pairs() const { return static_cast<int>(pairs_.size()); }

 private:
  struct Body {  // a capsule fixed in a link
    std::string name;
    int link;
    Eigen::Vector3d a_L, b_L;
    double radius_m;
    bool needle;
  };
  // arm_padding_m: the arm's extra padding for this check (options_' or less)
  CollisionReport CheckImpl(const JointVector& q, bool stop_at_first, double arm_padding_m) const;

  const RobotModel* model_;
  std::vector<Obstacle> obstacles_;
  std::vector<bool> obstacle_is_tissue_;
  CollisionOptions options_;
  std::vector<Body> bodies_;
  struct Pair {
    int body;
    int other;      // a body (self), or an obstacle
    bool obstacle;
    double extra;   // more padding (the needle's against the obstacles)
    bool arm_env;   // an arm link's against an obstacle (extra: the arm's padding)
  };
  // the needle's pairs with the obstacles first, then its pairs with the
  // robot, then the robot's: the closest pairs come first, so that most of
  // the rest are passed over by a bound alone (CheckImpl)
  std::vector<Pair> pairs_;
  std::vector<Pose> X_BW_;  // each obstacle's box frame from W
  std::vector<double> reach_m_;                  // (num_joints) bound on |p − p_joint| of any point moved by joint i
};

// A scenario box (centre, orientation, full sizes, in frame F) as a Box in W.
Box ToBox(const Pose& X_WF, const BoxParam& b);

// Everything the core needs about the bench, resolved from a scenario.
struct Workcell {
  RobotModel robot;
  NeedleGeometry needle;
  int tool_link = -1;  // E = tool0
  int jaw_link = -1;   // D = driver_jaw
  Pose X_LW, X_WO, X_ED;
  Pose X_EN_nominal;   // the nominal grasp: X_ED · X_DN(grasp)
  std::vector<Obstacle> obstacles;  // in W
  CollisionOptions collision;
  Box head_O;  // the scanner's head, rigid with O (the obstacle scanner_head: X_WO · head_O)

  // Loads the URDF and checks the scenario against it (home configuration
  // within the joint limits).  Throws naming the scenario file and key.
  static Workcell FromScenario(const Scenario& s, const std::string& scenario_source);
  CollisionChecker MakeChecker(const Pose& X_EN) const;
  CollisionChecker MakeChecker(const Pose& X_EN, const CollisionOptions& options) const;
  // Moves the obstacle scanner_head to where the scanner stands at X_WO (an
  // estimate of the scanner's place, or the true one); X_WO itself, the
  // scenario's, is kept.
  void PlaceScannerHead(const Pose& X_WO);

  // the nominal needle orientation in O: tip (x_N) down the A-scan (+y_O),
  // rotation axis (z_N) along the C-scan (+z_O), the body toward −x_O
  static Eigen::Matrix3d NominalR_ON();
  // the needle at the volume's centre in the nominal orientation
  Pose NominalX_ON(const Scenario& s) const;
};

// Random needle poses X_ON for workspace studies: positions uniform in a cube
// of edge cube_m centred on the volume's centre, orientations the nominal one
// turned by an angle uniform in [0, max_angle_rad] about a uniform axis.
// Deterministic in seed.
std::vector<Pose> SampleWorkspaceX_ON(const Scenario& s, int count, double cube_m, double max_angle_rad,
                                      std::uint64_t seed);

}  // namespace octsuture
