// The simulated world, assembled in one place: the workcell the core
// believes (from the scenario), the trial's sampled truth (the real grasp
// and the real scanner placement), the deformable tissue, the MuJoCo scene,
// the simulated arm and the simulated OCT scanner.
//
// The world couples the needle to the tissue by itself: once the tissue is
// on the stage, every physics step of its arm that brings the needle near
// the tissue runs the needle–tissue interaction (indentation, puncture,
// track, friction) and applies the tissue's force to the needle, whatever
// the move is for.  The caller — the core procedure or a scripted stitch —
// only moves the arm.  The world keeps its own account of what the needle
// did to the tissue (the crossings, in the true O frame), which evaluation
// reads and the pipeline never does.
//
// The steps a person does on the bench are the world's hooks:
// PlaceTissue() (the block goes onto the bare stage after calibration),
// OpenJaws() and CloseJaws() (a regrasp mid-stitch: the needle stays where
// the tissue holds it while the driver slides along it, and the jaws close
// on it wherever they then are) and ReleaseNeedle() (the needle let go,
// pulled through with the suture, the tissue relaxed).
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "octsuture/kinematics/workcell.h"
#include "octsuture/scenario.h"
#include "sim/needle_tissue.h"
#include "sim/oct_sim.h"
#include "sim/scene.h"
#include "sim/sim_arm.h"
#include "sim/tissue.h"
#include "sim/truth.h"

namespace octsuture::sim {

struct WorldOptions {
  bool tissue_placed = true;        // false: on the bare stage until PlaceTissue()
  int offscreen_width = 1280, offscreen_height = 960;  // caps rendered picture sizes
  double coupling_period_s = 0.004;  // needle–tissue solve interval (the tip moves ~6 µm at 20°/s)
  double coupling_reach_m = 0.5e-3;  // the interaction runs while some needle point is this close above the surface
};

// What the needle did to the tissue, from the world's truth.
struct StitchAccount {
  bool released = false;                    // ReleaseNeedle() ran
  std::vector<Crossing> crossings;          // in the order the tip made them
  // the arm's move (SimArm::moves()) each was made in; a regrasp's slide and
  // the leg after it count as the move before them (one stroke)
  std::vector<int> crossing_move;
  int regrasps = 0;                         // CloseJaws() after OpenJaws()
  double regrasp_arc_m = 0.0;               // the true grasp's move back along the needle, over them
  // the four grading points (right bite, right exit, left bite, left exit)
  // when there are exactly four crossings: at the moment of crossing and
  // after relaxation, in the true O frame
  bool four_crossings = false;
  std::array<Eigen::Vector3d, 4> p_O_crossing{}, p_O_relaxed{};
  // at each relaxed crossing: the relaxed surface's outward unit normal (O)
  // and the angle between the relaxed track and that surface (rad; near 0 a
  // track that runs along the wall, whose crossing is ill-defined along it)
  std::array<Eigen::Vector3d, 4> n_O_relaxed{};
  std::array<double, 4> track_angle_rad{};
  // and the length of suture inside, next to the crossing, whose axis lies
  // within one suture radius (75 µm) of the rest surface: there the thread
  // stands out of the tissue, and its crossing is not seen better than this
  std::array<double, 4> shallow_length_m{};
  std::vector<Eigen::Vector3d> suture_O;    // the suture after relaxation, true O
  double max_track_displacement_m = 0.0;
  double max_force_n = 0.0;
  int unconverged_contact_solves = 0;        // NeedleTissue::unconverged_solves over the stitch
  // errors.needle_load: the needle's largest elastic turn about the grasped
  // point, and its turn between the jaws in all (rad)
  double max_needle_bend_rad = 0.0, needle_slip_rad = 0.0;
  double max_untracked_penetration_m = 0.0;  // NeedleTissue::UntrackedPenetration, worst over the stitch
  double untracked_sigma_m = 0.0, untracked_time_s = 0.0;
  std::string untracked_tip;                 // outside | indenting | inside, then
  bool finite = true;                        // no NaN or infinity anywhere
  // one line: "4 crossings in move 7" or what is wrong with the track
  std::string Describe() const;
  // exactly four crossings, bite/exit/bite/exit, all in one move, finite
  bool OneTrack() const;
};

// The suture as the world shows it: the thread does not end at its outer
// crossings; its tail leaves the bite, and the end pulled through leaves the
// last exit, each 1 mm straight out along the track's own direction there
// (under the pull).  Any frame; fewer than two points come back as they are.
std::vector<Eigen::Vector3d> WithSutureTails(std::vector<Eigen::Vector3d> suture);

// The scenario with its tissue mesh coarsened, for worlds whose tissue is
// never imaged or stitched (calibration studies): faster to build.
Scenario WithCoarseTissue(Scenario s);

class World {
 public:
  World(const Scenario& s, const std::string& scenario_source, const WorldOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const Scenario& scenario() const { return s_; }
  // what the core believes about the bench (the nominal grasp and scanner)
  const Workcell& workcell() const { return w_; }
  // the true arm's workcell: the pipeline's with the arm's kinematic errors
  // (the same where errors.robot_accuracy is off); evaluation only
  const Workcell& true_workcell() const { return true_w_; }
  // ground truth: for evaluation and scripted stitches only
  const TrialTruth& truth() const { return truth_; }
  Tissue& tissue() { return *tissue_; }
  const Tissue& tissue() const { return *tissue_; }
  Scene& scene() { return *scene_; }
  SimArm& arm() { return *arm_; }
  SimOctScanner& scanner() { return *scanner_; }

  // hook: the tissue block onto the stage (imaged, in the world's collision
  // model, coupled to the needle)
  void PlaceTissue();
  bool tissue_placed() const { return placed_; }
  // hook: the needle released from the jaws and pulled through with the
  // suture; the tissue relaxes to its residual deformation
  void ReleaseNeedle();
  // hooks: the jaws let go of the needle (it stays where it is, held by the
  // tissue, its force no longer on the arm) and take it again where they are
  void OpenJaws();
  void CloseJaws();
  // the true grasp now (truth().X_EN until a regrasp)
  const Pose& true_X_EN() const { return X_EN_now_; }
  const StitchAccount& stitch() const { return account_; }
  // the tissue block's pose as placed, before any settling (the one the
  // wound scan saw; tissue().X_WT() is the pose now); evaluation only
  const Pose& placed_X_WT() const { return placed_X_WT_; }
  bool tissue_settled() const { return settled_ && !truth_.tissue_settle_T.isZero(); }
  // the needle's pose in T now, and in the true O (truth)
  Pose X_TN() const;
  Pose TrueX_ON() const;

  // called every period_s of simulated time during moves (pictures)
  using FrameCallback = std::function<void(Scene&, double t_s, const char* phase)>;
  void SetFrameCallback(double period_s, FrameCallback cb);

 private:
  void Step(double t_s);
  // the world's collision models (bare stage; tissue placed, the needle
  // allowed in it) on the grasp X_EN
  void MakeCheckers(const Pose& X_EN);
  bool NeedleNearTissue(const Pose& X_TN) const;
  // errors.needle_load: the tissue's force F_W at tip_W bends the needle
  // about the grasped point and, beyond the grip, turns it in the jaws
  void LoadNeedle(const Eigen::Vector3d& F_W, const Eigen::Vector3d& tip_W);

  Scenario s_;
  Workcell w_;
  Workcell true_w_;  // the true arm (w_ with the kinematic errors); the scene, the arm and the checkers hold its robot
  TrialTruth truth_;
  WorldOptions opt_;
  std::unique_ptr<Tissue> tissue_;
  std::unique_ptr<Scene> scene_;
  Workcell bare_w_;  // the workcell without the tissue block (the checker keeps a pointer to its robot)
  std::optional<CollisionChecker> bare_checker_, placed_checker_;  // true grasp
  std::unique_ptr<SimArm> arm_;
  std::unique_ptr<SimOctScanner> scanner_;
  std::unique_ptr<NeedleTissue> contact_;
  StitchAccount account_;
  bool placed_ = false;
  bool jaws_open_ = false;
  bool settled_ = false;        // the settling's moment has come (errors.tissue_settling)
  Eigen::Vector3d bend_E_ = Eigen::Vector3d::Zero();  // errors.needle_load: the needle's elastic turn about the grasped point, E
  Pose placed_X_WT_ = Pose::Identity();
  Pose X_WN_held_ = Pose::Identity();  // the needle while the jaws are open
  Pose X_EN_now_ = Pose::Identity();
  int moves_at_open_ = 0, merged_moves_ = 0;
  double next_update_s_ = 0.0, next_frame_s_ = 0.0, frame_period_s_ = 0.0;
  long updates_ = 0;
  FrameCallback on_frame_;
  int needle_body_ = -1;
  std::vector<Eigen::Vector3d> probe_N_;  // needle centreline samples for the proximity test
};

}  // namespace octsuture::sim
