// The needle under the tissue's load (errors.needle_load): the steel wire
// bends, and where the tissue's moment about the jaws' pivot exceeds what
// the grip holds, the needle turns between the jaws for good.
//
// The needle is taken as a cantilever from the grasped point to its tip, of
// the wire's section (I = π d⁴ / 64) and steel's modulus E: a force F at
// the tip, at a lever L from the grasped point, deflects it F L³ / (3 E I),
// which is the needle turned about the grasped point by θ = c M with
// M = L × F and the compliance c = L / (3 E I).  Torsion about the wire (far
// stiffer) is left out.  The part of M about the jaws' pivot axis beyond
// the grip turns the needle in the jaws by c times the excess, each update,
// until the tissue's moment falls to the grip.
#pragma once

#include <Eigen/Core>

#include "octsuture/kinematics/needle.h"

namespace octsuture::sim {

// rad per N·m, for a lever of L from the grasped point
double NeedleCompliance(const NeedleGeometry& g, double youngs_modulus_pa, double lever_m);

struct NeedleLoadStep {
  Eigen::Vector3d bend_W = Eigen::Vector3d::Zero();  // the elastic rotation about the grasped point (rotation vector, W)
  double slip_rad = 0.0;                               // the turn between the jaws this update, about pivot_W
};

// The needle's response to the tissue's force F_W at tip_W: grasped_W the
// grasped point, wire_W the wire's direction there, pivot_W the jaws'
// pivot axis (their closing direction), grip_n_m the moment the grip holds.
NeedleLoadStep NeedleUnderLoad(const NeedleGeometry& g, double youngs_modulus_pa, double grip_n_m,
                               const Eigen::Vector3d& grasped_W, const Eigen::Vector3d& wire_W,
                               const Eigen::Vector3d& pivot_W, const Eigen::Vector3d& tip_W,
                               const Eigen::Vector3d& F_W);

}  // namespace octsuture::sim
