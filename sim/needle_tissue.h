// Needle–tissue interaction, quasi-static, on the tissue's finite elements.
//
// The needle is a rigid curve (its centreline, parameter σ = arc length back
// from the tip point).  Outside the tissue the tip indents the surface: a
// patch of the surface the size of the needle's cross-section (a point load
// would make the indentation depend on the mesh) follows the tip until the
// contact force reaches the material's puncture force; then the tip enters.  Inside, the needle leaves
// a track of material points, one every track_spacing_m; each stays on the
// needle's centreline across the needle (the body pushes the tissue aside)
// and sticks to the needle along it until its share of the friction
// (friction per length × spacing) is exceeded, then slips.  The tip crosses
// out of the tissue where the track reaches a surface (a wound wall, the far
// top surface), and in again at the next puncture.  Every crossing's
// material point is recorded.  Withdrawal releases the track; the tissue
// relaxes to the scenario's residual fraction of its deformation.
// Wherever the needle's body (not its tip) comes into the deformed tissue
// away from the points that hold it — the curved body behind an indenting
// tip reaching the undented surface beside the dimple — it presses the
// surface: frictionless one-sided contacts at the surface points above it,
// held at the centreline's level while they push and let go when they pull.
//
// Rigid mode (errors.tissue_deformation off): no deformation; the crossings
// are the geometric intersections of the tip's path with the rest surface.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "octsuture/kinematics/needle.h"
#include "octsuture/kinematics/se3.h"
#include "sim/tissue.h"

namespace octsuture::sim {

struct NeedleTissueParams {
  double puncture_force_n = 0.25;
  double friction_n_per_m = 20.0;
  double track_spacing_m = 0.2e-3;
  bool deformable = true;
  bool body_contact = true;  // the body presses the surface it comes down on (off: passes into it)
};

struct Crossing {
  bool entry = true;       // into the tissue (a bite) or out of it (an exit)
  Eigen::Vector3d X_T;     // the material point, at rest, in T
  Eigen::Vector3d p_T;     // where it was when the tip crossed it, in T
  double time_s = 0.0;
};

class NeedleTissue {
 public:
  NeedleTissue(Tissue* tissue, const NeedleGeometry& needle, const NeedleTissueParams& params);

  // the needle moved to X_TN (needle frame in T) at time t
  void Update(const Pose& X_TN, double t_s);
  // the force the tissue exerts on the needle, in T (N), and the point it acts at
  Eigen::Vector3d Force_T() const { return force_T_; }
  // ends the stitch: the needle is withdrawn and the suture pulled through;
  // the deformation at that moment times `residual` stays
  void WithdrawAndRelax(double residual);

  enum class Tip { kOutside, kIndenting, kInside };
  Tip tip_state() const { return state_; }
  const std::vector<Crossing>& crossings() const { return crossings_; }
  int track_points() const { return static_cast<int>(track_.size()); }
  // the suture: the track's material points where they are now, in T, in
  // the order the needle made them
  std::vector<Eigen::Vector3d> Suture_T() const;
  // the same material points at rest, in T
  const std::vector<Eigen::Vector3d>& SutureRest_T() const { return suture_rest_; }
  // the rest surface's outward unit normal at (above or below) X_T, in T
  Eigen::Vector3d SurfaceNormal_T(const Eigen::Vector3d& X_T) const;
  // is the rest point X_T inside the tissue's rest shape?
  bool InsideRest(const Eigen::Vector3d& X_T) const;
  // the rest point that is now at p_T (inverse of the deformation)
  Eigen::Vector3d RestPointAt(const Eigen::Vector3d& p_T) const;
  // current displacement at a rest point
  Eigen::Vector3d DisplacementAt(const Eigen::Vector3d& X_T) const;
  // the largest |displacement| over the track and contact points (m)
  double MaxTrackDisplacement() const;
  // How deep the needle is in tissue it has not made a track through: over
  // centreline samples inside the deformed tissue and farther than one
  // track spacing plus the needle's width from every track point (and from
  // the indenting patch), the largest depth of the sample's material point
  // below the rest surface, along the surface's normal (0 when the needle
  // lies only in its own track, on the surface, or outside).
  double UntrackedPenetration(double* sigma_at_worst = nullptr) const;
  // writes the current deformation into the tissue (for pictures); costs a
  // product over the whole mesh, so it is not done on every update
  void SyncTissue();
  bool withdrawn() const { return withdrawn_; }
  // contact solves whose active set was still changing at the pass limit
  // (their forces are the last pass's); 0 but for a pathological case
  int unconverged_solves() const { return unconverged_solves_; }

 private:
  struct Point {
    Eigen::Vector3d X_T;      // rest position
    GridPoint gp;
    double sigma = 0.0;       // where on the needle it sits
    bool slipping = false;
    double slip_sign = 0.0;   // direction of the friction force along the needle while slipping
    bool contact = false;     // part of the indenting patch under the tip
    // a surface point the needle's body lies on (frictionless, one-sided):
    // held at the centreline's level along its rest normal while pressed
    bool body = false;
    bool pressed = false;
    Eigen::Vector3d n_T = Eigen::Vector3d::Zero();  // rest outward normal of a body point
    Eigen::Vector3d offset_T = Eigen::Vector3d::Zero();  // from the patch's centre, rest
    Eigen::Matrix<double, Eigen::Dynamic, 3> G;  // (ndof x 3) displacement fields of unit forces along x, y, z at the point
    Eigen::Vector3d f = Eigen::Vector3d::Zero();  // force on the tissue at the point, T
    Eigen::Vector3d x_T = Eigen::Vector3d::Zero();  // where it is now (after the last solve), T
  };
  Eigen::Vector3d Centreline_T(double sigma) const;   // c(σ) in T at the current pose
  Eigen::Vector3d Tangent_T(double sigma) const;      // direction of travel at σ, T
  double ProjectOntoNeedle(const Eigen::Vector3d& x_T, double sigma) const;  // σ of the closest centreline point, near σ
  bool AddPoint(const Eigen::Vector3d& X_T, double sigma, bool suture = true);  // false: not on the mesh
  bool StartContact(const Eigen::Vector3d& X_T);  // the indenting patch around a surface point
  bool StartContactPoints(const Eigen::Vector3d& X_T);
  // the unit responses of the points made since defer_responses_ was set, in
  // one solve (a solve's cost is mostly reading the factor, once for any
  // number of right-hand sides); clears defer_responses_
  void FlushResponses();
  void DropContact(bool keep_centre);
  void SolveForces();
  // body points where the centreline lies in the deformed tissue away from
  // every point that holds it (track, patch, body): the body presses the surface
  bool AddBodyContacts();
  void UpdateField();
  // is the surface point Xs (rest) on the rim of the newest crossing, when
  // that crossing was an entry (`entry`) or an exit?
  bool NearOwnHole(const Eigen::Vector3d& Xs, bool entry) const;
  Eigen::Vector3d BoundaryBetween(const Eigen::Vector3d& inside, const Eigen::Vector3d& outside) const;
  // a boundary point on the block's sides or bottom, millimetres from any needle: where the
  // rest map jumped out of the block, never a crossing
  bool OnBlockSide(const Eigen::Vector3d& X) const;
  // the rest surface point over a rest point inside, along the surface's normal (X itself if outside)
  Eigen::Vector3d SurfacePointOver(const Eigen::Vector3d& X) const;

  Tissue* tissue_;
  double mesh_step_m_ = 0.0;        // the mesh's finest lateral node spacing
  NeedleGeometry needle_;
  NeedleTissueParams params_;
  Pose X_TN_ = Pose::Identity();
  Tip state_ = Tip::kOutside;
  bool have_prev_ = false;
  int unconverged_solves_ = 0;
  bool defer_responses_ = false;  // AddPoint leaves G empty (its force is 0) until FlushResponses
  Eigen::Vector3d prev_tip_rest_;   // the tip's rest-mapped position at the last update
  // a change of side the guard against map jumps refused: for how many
  // updates it has persisted, and its boundary point when it began
  int side_change_updates_ = 0;
  Eigen::Vector3d side_change_rest_ = Eigen::Vector3d::Zero();
  std::vector<Point> track_;        // with the indenting contact as its last point while indenting
  std::vector<Crossing> crossings_;
  Eigen::Vector3d force_T_ = Eigen::Vector3d::Zero();
  double t_ = 0.0;
  bool withdrawn_ = false;
  Eigen::Vector3d last_point_rest_ = Eigen::Vector3d::Zero();  // the newest track point
  Eigen::Vector3d contact_rest_ = Eigen::Vector3d::Zero();     // the indented surface point
  std::vector<Eigen::Vector3d> suture_rest_;                    // every track point ever made and each exit crossing, in order
};

}  // namespace octsuture::sim
