// The suturing needle: a half-circle taper-point needle (docs/design.md §4).
//
// Frame N: origin at the tip/body interface; x_N along the needle's
// direction of travel (toward the tip), y_N toward the circle's centre,
// z_N = x_N × y_N along the rotation axis.  The body is a circular arc of
// radius r = arc_length / π behind the origin,
//     c(θ) = (−r sin θ, r (1 − cos θ), 0),  θ ∈ [0, (arc_length − tip_length)/r],
// and the tip is a straight cone tangent to it, from the origin to the point
// (tip_length, 0, 0).  Along the centreline the needle is arc_length long and
// spans almost exactly 180°; the tip point lies slightly outside the body's
// circle, so tip and body follow different paths when the needle rotates.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "octsuture/kinematics/se3.h"

namespace octsuture {

struct NeedleGeometry {
  double arc_length_m = 13.0e-3;  // centreline length, body plus tip
  double width_m = 0.448e-3;      // wire diameter
  double tip_length_m = 1.0e-3;   // straight taper-point cone
  // > 0: the body's radius in place of arc_length / π (a needle formed off
  // its half circle, as the simulated world's true needle may be; not a
  // scenario key: the model is a half circle)
  double set_radius_m = 0.0;
  bool IsValid(std::string* error) const;

  double radius_m() const;          // arc_length / π, or set_radius_m
  double body_length_m() const;     // arc_length − tip_length
  double body_angle_rad() const;    // body_length / radius
  Eigen::Vector3d p_NC() const;     // centre of the body's circle
  // centreline point at arc distance s behind the origin, s ∈ [0, body_length]
  Eigen::Vector3d BodyPoint(double s_m) const;
  // the planner's three reference points (paper §IV-C): tip, body, tail
  Eigen::Vector3d p_NTip() const;   // cone apex
  Eigen::Vector3d p_NBody() const;  // middle of the body's centreline
  Eigen::Vector3d p_NTail() const;  // end of the body (swage)
};

struct NeedleSurfacePoint {
  Eigen::Vector3d p_N;  // on the surface
  Eigen::Vector3d n_N;  // outward unit normal
  bool tip = false;     // on the tip cone (the apex included)
};

// Dense surface sample (the model cloud for ICP), about spacing_m apart along
// and around the needle; the tip cone's points are labelled.
std::vector<NeedleSurfacePoint> SampleNeedleSurface(const NeedleGeometry& g, double spacing_m);

// Distance (m) from a point in N to the needle's surface (the tube around
// the body's arc, its flat tail end, the tip cone); negative inside.
double NeedleSurfaceDistance(const NeedleGeometry& g, const Eigen::Vector3d& p_N);

// Writes the cloud as ASCII PLY with normals and a 'tip' property (0/1), in mm.
void WriteNeedlePly(const std::vector<NeedleSurfacePoint>& cloud, const std::string& path);

// Capsules that contain the needle, in N: segment ends a_N, b_N and radius.
struct NeedleCapsule {
  Eigen::Vector3d a_N, b_N;
  double radius_m;
};
std::vector<NeedleCapsule> NeedleCollisionCapsules(const NeedleGeometry& g, int body_segments = 24);

// Where the needle sits in the driver's jaws.  Frame D (URDF link
// driver_jaw) has its origin in the middle of the jaw faces, z_D along the
// driver, y_D the direction the jaws close in.  Nominally the needle's plane
// is normal to z_D, the grasped point of the body is D's origin, the
// centreline there runs along x_D (toward the tip) and the centre lies on +y_D.
struct Grasp {
  double arc_position_m = 10.0e-3;  // grasped point: arc distance behind N's origin
  double tilt_rad = 0.0;           // needle rotated about y_D (pivoting between the jaw faces)
  double twist_rad = 0.0;          // needle rotated about x_D (rolling about its wire)
};
Pose GraspToX_DN(const NeedleGeometry& g, const Grasp& grasp);

// The grasped point's arc distance behind N's origin, from a grasp X_EN and
// the jaw frame X_ED (D's origin projected onto the needle's circle).
double GraspArcPosition(const NeedleGeometry& g, const Pose& X_ED, const Pose& X_EN);
// The grasp after the jaws slid back along the needle by arc_m (the needle
// turned forward in the jaws about its centre, in its plane).
Pose RegraspedX_EN(const NeedleGeometry& g, const Pose& X_EN, double arc_m);

}  // namespace octsuture
