// Distance queries between the primitives of the collision model: capsules
// (segments with a radius; a sphere is a capsule of zero length) that move
// with the robot, and boxes that stand still.  All in one frame, m.
#pragma once

#include <Eigen/Core>

#include "octsuture/kinematics/se3.h"

namespace octsuture {

struct Capsule {
  Eigen::Vector3d a, b;  // axis segment ends
  double radius_m = 0.0;
};

struct Box {
  Pose X_WB = Pose::Identity();                         // box frame, centred
  Eigen::Vector3d half_size_m = Eigen::Vector3d::Zero();  // half edge lengths along the box's axes
};

// closest distance between segments [p0, p1] and [q0, q1] (Ericson,
// Real-Time Collision Detection, §5.1.9); s, t ∈ [0, 1] locate the points
double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                              const Eigen::Vector3d& q1, double* s = nullptr, double* t = nullptr);
// distance from a point to a solid box (0 inside)
double PointBoxDistance(const Eigen::Vector3d& p_W, const Box& box);
// distance from a segment to a solid box (0 if they meet): the distance is a
// convex function along the segment, minimised by golden-section search to
// 1e-12 of the segment's length
double SegmentBoxDistance(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W, const Box& box);

// clearance = distance between the surfaces; negative when they overlap
// (for capsules it is then minus the depth of overlap; for a capsule whose
// axis meets a box it is −radius, a bound on the depth)
double Clearance(const Capsule& c1, const Capsule& c2);
double Clearance(const Capsule& c, const Box& box);

}  // namespace octsuture
