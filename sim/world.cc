#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <mujoco/mujoco.h>

#include "sim/needle_load.h"

namespace octsuture::sim {

std::string StitchAccount::Describe() const {
  std::ostringstream o;
  const size_t n = crossings.size();
  o << n << (n == 1 ? " crossing" : " crossings");
  if (n > 0) {
    o << " (";
    for (size_t i = 0; i < n; ++i) o << (i ? " " : "") << (crossings[i].entry ? "in" : "out");
    std::vector<int> moves = crossing_move;
    moves.erase(std::unique(moves.begin(), moves.end()), moves.end());
    o << "; move" << (moves.size() > 1 ? "s" : "");
    for (int m : moves) o << ' ' << m;
    o << ")";
  }
  if (!finite) o << ", not finite";
  return o.str();
}

bool StitchAccount::OneTrack() const {
  if (crossings.size() != 4 || !finite) return false;
  for (size_t i = 0; i < 4; ++i)
    if (crossings[i].entry != (i % 2 == 0)) return false;
  return std::all_of(crossing_move.begin(), crossing_move.end(), [&](int m) { return m == crossing_move.front(); });
}

std::vector<Eigen::Vector3d> WithSutureTails(std::vector<Eigen::Vector3d> suture) {
  if (suture.size() < 2) return suture;
  static constexpr double kTail_m = 1.0e-3;
  auto tail = [](const Eigen::Vector3d& end, const Eigen::Vector3d& inside) {
    return Eigen::Vector3d(end + kTail_m * (end - inside).normalized());
  };
  const Eigen::Vector3d first = tail(suture[0], suture[1]);
  const Eigen::Vector3d last = tail(suture.back(), suture[suture.size() - 2]);
  suture.insert(suture.begin(), first);
  suture.push_back(last);
  return suture;
}

namespace {

NeedleTissueParams ContactParams(const Scenario& s) {
  NeedleTissueParams np;
  const bool skin = s.tissue.material == "porcine_skin";
  np.puncture_force_n = skin ? s.materials.porcine_skin.puncture_force_n : s.materials.phantom.puncture_force_n;
  np.friction_n_per_m = skin ? s.materials.porcine_skin.friction_n_per_m : s.materials.phantom.friction_n_per_m;
  np.deformable = s.errors.tissue_deformation;
  return np;
}

}  // namespace

World::World(const Scenario& s, const std::string& source, const WorldOptions& opt)
    : s_(s), w_(Workcell::FromScenario(s, source)), truth_(SampleTruth(s_, w_)), opt_(opt) {
  tissue_ = std::make_unique<Tissue>(s_, w_.X_LW.inverse() * TissueFrameInBench(s_));
  placed_X_WT_ = tissue_->X_WT();
  SceneOptions so;
  so.offscreen_width = opt.offscreen_width;
  so.offscreen_height = opt.offscreen_height;
  so.has_true_X_WO = true;
  so.true_X_WO = truth_.X_WO;
  // the true arm: the URDF's kinematics off by the drawn errors (the
  // pipeline's workcell keeps the URDF's)
  true_w_ = w_;
  true_w_.robot = w_.robot.WithKinematicErrors(truth_.kinematics);
  // the world checks the true arm against the scanner's head where it really
  // stands, and contact alone: the planner's margins are the pipeline's
  true_w_.PlaceScannerHead(truth_.X_WO);
  true_w_.collision.arm_padding_m = 0.0;
  // the scene holds the true needle (errors.needle_manufacture)
  Scenario true_s = s_;
  true_s.needle = truth_.needle;
  scene_ = std::make_unique<Scene>(true_s, true_w_, truth_.X_EN, *tissue_, so);
  scene_->SetJointPositions(s_.robot.q_home_rad);
  // the world's own collision model: the true arm and grasp; the needle may
  // go into the tissue (the interaction below takes over), nothing else may
  bare_w_ = true_w_;
  std::erase_if(bare_w_.obstacles, [](const Obstacle& ob) { return ob.name == "tissue"; });
  MakeCheckers(truth_.X_EN);
  SimArmOptions ao;
  ao.repeatability_m = s_.errors.repeatability ? s_.robot.repeatability_m : 0.0;
  ao.latency_s = s_.errors.servo_tracking ? s_.robot.servo.latency_s : 0.0;
  ao.filter_time_s = s_.errors.servo_tracking ? s_.robot.servo.filter_time_s : 0.0;
  ao.seed = s_.seed ^ 0xa53ULL;
  arm_ = std::make_unique<SimArm>(scene_.get(), true_w_.robot, &*bare_checker_, ao);
  // the scanner images the tissue's true group index (errors.group_index)
  Scenario scan_s = s_;
  (s_.tissue.material == "porcine_skin" ? scan_s.materials.porcine_skin.group_index : scan_s.materials.phantom.group_index) =
      truth_.group_index;
  scanner_ = std::make_unique<SimOctScanner>(scan_s, *scene_, *tissue_, truth_.X_WO);
  scanner_->set_image_tissue(false);
  contact_ = std::make_unique<NeedleTissue>(tissue_.get(), truth_.needle, ContactParams(s_));
  needle_body_ = mj_name2id(scene_->model(), mjOBJ_BODY, "needle");
  const NeedleGeometry& g = truth_.needle;
  probe_N_.push_back(g.p_NTip());
  const double L = g.body_length_m();
  const int n = std::max(2, static_cast<int>(std::ceil(L / 0.5e-3)));
  for (int i = 0; i <= n; ++i) probe_N_.push_back(g.BodyPoint(L * i / n));
  X_EN_now_ = truth_.X_EN;
  arm_->SetStepCallback([this](double t) { Step(t); });
  if (opt.tissue_placed) PlaceTissue();
}

World::~World() = default;

void World::MakeCheckers(const Pose& X_EN) {
  bare_checker_.emplace(bare_w_.MakeChecker(X_EN));
  CollisionOptions in_tissue = true_w_.collision;
  in_tissue.allow_needle_in_tissue = true;
  placed_checker_.emplace(true_w_.MakeChecker(X_EN, in_tissue));
}

void World::PlaceTissue() {
  if (placed_) return;
  placed_ = true;
  scanner_->set_image_tissue(true);
  arm_->SetChecker(&*placed_checker_);
}

Pose World::X_TN() const { return tissue_->X_WT().inverse() * scene_->BodyPose("needle"); }

Pose World::TrueX_ON() const { return truth_.X_WO.inverse() * scene_->BodyPose("needle"); }

Scenario WithCoarseTissue(Scenario s) {
  s.tissue.mesh.fine_spacing_m = std::max(s.tissue.mesh.fine_spacing_m, 1.0e-3);
  s.tissue.mesh.top_spacing_m = std::max(s.tissue.mesh.top_spacing_m, 0.5e-3);
  return s;
}

void World::SetFrameCallback(double period_s, FrameCallback cb) {
  frame_period_s_ = period_s;
  on_frame_ = std::move(cb);
  next_frame_s_ = 0.0;
}

bool World::NeedleNearTissue(const Pose& X_TN) const {
  const Eigen::Vector3d& size = tissue_->size_T();
  const double r = opt_.coupling_reach_m + 0.5 * s_.needle.width_m;
  for (const Eigen::Vector3d& p_N : probe_N_) {
    const Eigen::Vector3d p = X_TN * p_N;
    if (p.y() < r && std::abs(p.x()) < 0.5 * size.x() + r && std::abs(p.z()) < 0.5 * size.z() + r) return true;
  }
  return false;
}

void World::OpenJaws() {
  if (jaws_open_ || account_.released) return;
  jaws_open_ = true;
  X_WN_held_ = scene_->BodyPose("needle");
  moves_at_open_ = arm_->moves();
  mjData* d = scene_->data();
  for (int a = 0; a < 6; ++a) d->xfrc_applied[6 * needle_body_ + a] = 0.0;
}

void World::CloseJaws() {
  if (!jaws_open_) return;
  jaws_open_ = false;
  X_EN_now_ = scene_->HolderPose().inverse() * X_WN_held_;
  bend_E_.setZero();  // (the grasp taken where the needle, bent as it was, now is)
  scene_->SetNeedleInHolder(X_EN_now_);
  account_.regrasps += 1;
  account_.regrasp_arc_m =
      GraspArcPosition(truth_.needle, w_.X_ED, X_EN_now_) - GraspArcPosition(truth_.needle, w_.X_ED, truth_.X_EN);
  // the slide and the leg after it continue the stroke before them
  merged_moves_ += arm_->moves() - moves_at_open_ + 1;
  // the world's collision model on the grasp the jaws now hold
  MakeCheckers(X_EN_now_);
  arm_->SetChecker(placed_ ? &*placed_checker_ : &*bare_checker_);
}

void World::Step(double t) {
  // jaws open: the needle stays where the tissue holds it, whatever the driver does
  if (jaws_open_) scene_->SetNeedleInHolder(scene_->HolderPose().inverse() * X_WN_held_);
  const bool coupled = placed_ && !account_.released;
  if (coupled && t >= next_update_s_) {
    next_update_s_ = t + opt_.coupling_period_s;
    mjData* d = scene_->data();
    Pose X_WT = tissue_->X_WT();
    const Pose X_WN = scene_->BodyPose("needle");
    Pose X_TN = X_WT.inverse() * X_WN;
    // far from the tissue with nothing held, the interaction has nothing to do
    bool idle = contact_->tip_state() == NeedleTissue::Tip::kOutside && contact_->track_points() == 0 &&
                !NeedleNearTissue(X_TN);
    // the block has settled by the time the needle first comes near it
    // (errors.tissue_settling; after the wound scan, before the insertion)
    if (!idle && !settled_) {
      settled_ = true;
      if (!truth_.tissue_settle_T.isZero()) {
        Pose settle = Pose::Identity();
        settle.translation() = truth_.tissue_settle_T;
        tissue_->SetX_WT(X_WT * settle);
        scene_->SyncTissue(*tissue_);
        X_WT = tissue_->X_WT();
        X_TN = X_WT.inverse() * X_WN;
        idle = !NeedleNearTissue(X_TN);  // (sunk, it may be out of reach for a moment yet)
      }
    }
    Eigen::Vector3d F_W = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
    if (!idle) {
      const size_t before = contact_->crossings().size();
      contact_->Update(X_TN, t);
      for (size_t k = before; k < contact_->crossings().size(); ++k)
        account_.crossing_move.push_back(arm_->moves() - merged_moves_);
      F_W = X_WT.linear() * contact_->Force_T();
      // the tissue's force on the needle, applied at the tip
      const Eigen::Vector3d tip_W = X_WN * truth_.needle.p_NTip();
      const Eigen::Vector3d com(d->xipos[3 * needle_body_], d->xipos[3 * needle_body_ + 1],
                                d->xipos[3 * needle_body_ + 2]);
      torque = (tip_W - com).cross(F_W);
      account_.max_force_n = std::max(account_.max_force_n, contact_->Force_T().norm());
      account_.unconverged_contact_solves = contact_->unconverged_solves();
      if (++updates_ % 10 == 0) {
        account_.max_track_displacement_m = std::max(account_.max_track_displacement_m, contact_->MaxTrackDisplacement());
        double sigma = 0.0;
        const double pen = contact_->UntrackedPenetration(&sigma);
        if (pen > account_.max_untracked_penetration_m) {
          account_.max_untracked_penetration_m = pen;
          account_.untracked_sigma_m = sigma;
          account_.untracked_time_s = t;
          const NeedleTissue::Tip tip = contact_->tip_state();
          account_.untracked_tip = tip == NeedleTissue::Tip::kOutside     ? "outside"
                                   : tip == NeedleTissue::Tip::kIndenting ? "indenting"
                                                                          : "inside";
        }
      }
      account_.finite = account_.finite && contact_->Force_T().allFinite();
      if (s_.errors.needle_load && !jaws_open_) LoadNeedle(F_W, tip_W);
    }
    if (jaws_open_) F_W.setZero(), torque.setZero();  // held by the tissue alone
    for (int a = 0; a < 3; ++a) {
      d->xfrc_applied[6 * needle_body_ + a] = F_W[a];
      d->xfrc_applied[6 * needle_body_ + 3 + a] = torque[a];
    }
  }
  if (on_frame_ && frame_period_s_ > 0.0 && t >= next_frame_s_) {
    next_frame_s_ = t + frame_period_s_;
    if (coupled && contact_->track_points() > 0) {
      contact_->SyncTissue();
      scene_->SyncTissue(*tissue_);
    }
    on_frame_(*scene_, t, account_.released ? "released" : contact_->track_points() > 0 ? "in tissue" : "moving");
  }
}

void World::LoadNeedle(const Eigen::Vector3d& F_W, const Eigen::Vector3d& tip_W) {
  const Pose X_WE = scene_->HolderPose(), X_WD = X_WE * w_.X_ED;
  const NeedleLoadStep st = NeedleUnderLoad(truth_.needle, s_.needle_load.youngs_modulus_pa, s_.needle_load.grip_torque_n_m,
                                            X_WD.translation(), X_WD.linear().col(0), X_WD.linear().col(1), tip_W, F_W);
  const Eigen::Vector3d p_E = w_.X_ED.translation();
  auto about_grasp = [&](const Eigen::Vector3d& rot_E) {  // a turn about the grasped point, in E
    Pose r = Pose::Identity();
    const double a = rot_E.norm();
    if (a > 0.0) r.linear() = Eigen::AngleAxisd(a, rot_E / a).toRotationMatrix();
    r.translation() = p_E - r.linear() * p_E;
    return r;
  };
  // beyond the grip: the needle turns between the jaws for good
  if (st.slip_rad != 0.0) {
    X_EN_now_ = about_grasp(w_.X_ED.linear().col(1) * st.slip_rad) * X_EN_now_;
    account_.needle_slip_rad += st.slip_rad;
  }
  // elastic: half way to the load's bend each update (the load follows the pose)
  bend_E_ += 0.5 * (X_WE.linear().transpose() * st.bend_W - bend_E_);
  account_.max_needle_bend_rad = std::max(account_.max_needle_bend_rad, bend_E_.norm());
  scene_->SetNeedleInHolder(about_grasp(bend_E_) * X_EN_now_);
}

void World::ReleaseNeedle() {
  if (account_.released) return;
  account_.released = true;
  mjData* d = scene_->data();
  for (int a = 0; a < 6; ++a) d->xfrc_applied[6 * needle_body_ + a] = 0.0;
  account_.crossings = contact_->crossings();
  // the track lets go, the suture is pulled through, the tissue relaxes
  contact_->WithdrawAndRelax(s_.tissue.residual_deformation);
  scene_->SyncTissue(*tissue_);
  scene_->HideNeedle();
  const Pose X_WT = tissue_->X_WT();
  const std::vector<Eigen::Vector3d> suture_T = contact_->Suture_T();
  std::vector<Eigen::Vector3d> suture_W;
  for (const Eigen::Vector3d& p : suture_T) suture_W.push_back(X_WT * p);
  scene_->ShowSuture(WithSutureTails(suture_W));
  const Pose X_OT = truth_.X_WO.inverse() * X_WT;
  account_.four_crossings = account_.crossings.size() == 4;
  // the relaxed surface at a rest surface point X: its rest tangents carried
  // by the relaxed displacement, by central differences
  auto relaxed = [&](const Eigen::Vector3d& X) { return Eigen::Vector3d(X + contact_->DisplacementAt(X)); };
  const WoundShape& wound = tissue_->wound();
  auto relaxed_normal = [&](const Eigen::Vector3d& X) {
    const double eps = 20e-6;
    const Eigen::Vector3d n0 = contact_->SurfaceNormal_T(X);
    const Eigen::Vector3d t1 = n0.cross(Eigen::Vector3d::UnitZ()).normalized(), t2 = n0.cross(t1);
    Eigen::Vector3d n = (relaxed(X + eps * t1) - relaxed(X - eps * t1)).cross(relaxed(X + eps * t2) - relaxed(X - eps * t2));
    n.normalize();
    return n.dot(n0) < 0.0 ? Eigen::Vector3d(-n) : n;
  };
  if (account_.four_crossings)
    for (int i = 0; i < 4; ++i) {
      const Crossing& c = account_.crossings[i];
      account_.p_O_crossing[i] = X_OT * c.p_T;
      const Eigen::Vector3d p_T = relaxed(c.X_T), n_T = relaxed_normal(c.X_T);
      account_.p_O_relaxed[i] = X_OT * p_T;
      account_.n_O_relaxed[i] = X_OT.linear() * n_T;
      // the track's direction there: the suture over ± 2 of its points about the nearest
      size_t k = 0;
      for (size_t j = 1; j < suture_T.size(); ++j)
        if ((suture_T[j] - p_T).squaredNorm() < (suture_T[k] - p_T).squaredNorm()) k = j;
      const size_t lo = k >= 2 ? k - 2 : 0, hi = std::min(k + 2, suture_T.size() - 1);
      const Eigen::Vector3d dir = suture_T.size() >= 2 ? (suture_T[hi] - suture_T[lo]).normalized() : Eigen::Vector3d::Zero();
      account_.track_angle_rad[i] = std::asin(std::min(1.0, std::abs(dir.dot(n_T))));
      // inward from the crossing (a bite's track follows it, an exit's
      // precedes it) while the rest point lies within a suture radius of
      // the rest surface (its height below it times the normal's vertical part)
      const std::vector<Eigen::Vector3d>& rest = contact_->SutureRest_T();
      static constexpr double kSutureRadius_m = 75e-6;
      double shallow = 0.0;
      if (rest.size() == suture_T.size())
        for (long j = static_cast<long>(k), step = c.entry ? 1 : -1;
             j + step >= 0 && j + step < static_cast<long>(rest.size()); j += step) {
          const Eigen::Vector3d& X = rest[static_cast<size_t>(j + step)];
          if ((wound.TopHeight(X.x(), X.z()) - X.y()) * contact_->SurfaceNormal_T(X).y() > kSutureRadius_m) break;
          shallow += (suture_T[static_cast<size_t>(j + step)] - suture_T[static_cast<size_t>(j)]).norm();
        }
      account_.shallow_length_m[i] = shallow;
    }
  for (const Eigen::Vector3d& p : suture_T) account_.suture_O.push_back(X_OT * p);
  for (const auto& p : account_.suture_O) account_.finite = account_.finite && p.allFinite();
  account_.finite = account_.finite && tissue_->displacement().allFinite();
  if (on_frame_) on_frame_(*scene_, d->time, "released");
}

}  // namespace octsuture::sim
