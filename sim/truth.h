// The ground truth of one trial: where the needle really sits in the jaws and
// where the scanner really stands, drawn from the scenario's error
// distributions with its seed.  Evaluation code reads it; the pipeline under
// test never does.
#pragma once

#include "octsuture/scenario.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::sim {

struct TrialTruth {
  Grasp grasp;      // the true grasp parameters
  Pose X_EN;        // true needle frame in the flange frame
  Pose X_WO;        // true OCT frame in W
  KinematicErrors kinematics;  // the true arm's parameters against the URDF's (empty: none)
  NeedleGeometry needle;       // the true needle (the model where errors.needle_manufacture is off)
  // the tissue block's settling before the insertion, in T (zero where
  // errors.tissue_settling is off): the block's frame moves by it
  Eigen::Vector3d tissue_settle_T = Eigen::Vector3d::Zero();
  // the tissue's true group index (its material's where errors.group_index is off)
  double group_index = 0.0;
};

// Grasp: uniform within grasp.error around the nominal (when errors.grasp);
// scanner: uniform within oct.placement_error (position per axis, and a
// rotation of uniform angle about a uniform axis); the arm's kinematic
// errors (when errors.robot_accuracy): per joint, its origin shift uniform
// per axis, its zero offset uniform, its axis tilted by a uniform angle
// about a uniform direction perpendicular to it — from a stream of their
// own, so that switching them leaves the other draws as they were; so are
// the true needle's radius and length (errors.needle_manufacture: each the
// model's times 1 + a uniform draw within ±needle_manufacture.*; the grasp
// holds the true needle) and the tissue's settling (errors.tissue_settling:
// down by a uniform draw in [0, tissue.settling.sink_m], along x_T and z_T
// by uniform draws within ±tissue.settling.shift_m) and the tissue's group
// index (errors.group_index: its material's plus a uniform draw within
// ±materials.group_index_error).
TrialTruth SampleTruth(const Scenario& s, const Workcell& w);

}  // namespace octsuture::sim
