// From a suture plan to a joint path (docs/design.md §1 step 3): tip milestones
// uniformly spaced in angle about the plan's fixed centre; at each, the
// needle's tip, body and tail points on the planned circle fix the needle's
// pose in O (a least-squares rigid fit of the model's three points); the
// calibration maps it to the flange, X_WE = X_WO · X_ON · X_EN⁻¹; IK seeded
// from home for the first milestone and from the previous solution after;
// the whole path checked for collisions (the needle may enter the tissue,
// nothing else may); timing at the planned angular speed, slowed wherever a
// joint would exceed its speed limit.  The approach to the first milestone
// is the procedure's (a free move, procedure.h).
#pragma once

#include <string>
#include <vector>

#include "octsuture/kinematics/arm.h"
#include "octsuture/kinematics/ik.h"
#include "octsuture/procedure/suture_options.h"
#include "octsuture/procedure/suture_planner.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture {

struct NeedleMilestone {
  double tip_angle_rad = 0.0;  // of the tip point about the centre, in L
  Pose X_ON = Pose::Identity();
  Eigen::Vector3d tip_O, body_O, tail_O;
};

// The needle's poses along the plan (tip from lead_in before the bite to
// overturn past the exit).
std::vector<NeedleMilestone> NeedleMilestones(const SuturePlan& plan, const WoundAnalysis& wound,
                                              const NeedleGeometry& needle, const SuturePathOptions& options = {});

struct SuturePath {
  bool ok = false;
  std::string message;
  std::vector<NeedleMilestone> milestones;
  std::vector<JointVector> q;        // one per milestone (up to the regrasp, where there is one)
  JointTrajectory approach, stitch;  // the procedure's free move to the first milestone; the milestones
  // Where the driver would reach the tissue before the tip is out: at
  // milestone at_milestone the jaws open (the needle stays, held by the
  // tissue), the driver slides back along the needle by arc_m (slide: the
  // first leg's joints backwards), the jaws close on the grasp X_EN, and the
  // turn goes on from the same milestone (stitch, over milestones and q).
  struct Regrasp {
    bool planned = false;
    int at_milestone = -1;
    double arc_m = 0.0;
    Pose X_EN = Pose::Identity();
    std::vector<JointVector> slide_q;
    std::vector<NeedleMilestone> milestones;
    std::vector<JointVector> q;
    JointTrajectory slide, stitch;
  } regrasp;
  double max_joint_speed_fraction = 0.0;  // of the limits, over the stitch
  double min_clearance_m = 0.0;           // of the stitch (needle–tissue excepted)
  int truncated = 0;                      // milestones past the exit left out (the driver would touch the tissue)
  bool collides_before_exit = false;      // refused: the driver would reach the tissue before the tip is out
};

// X_WO, X_EN: the calibration's estimates; q_seed: the first milestone's IK
// seed (home); stitch_checker: the needle may be in the tissue.
SuturePath PlanSuturePath(const SuturePlan& plan, const WoundAnalysis& wound, const Workcell& w, const Pose& X_WO,
                          const Pose& X_EN, const JointVector& q_seed, const CollisionChecker& stitch_checker,
                          const IkOptions& ik, const SuturePathOptions& options = {});

}  // namespace octsuture
