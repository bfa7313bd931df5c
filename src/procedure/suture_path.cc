#include "octsuture/procedure/suture_path.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace octsuture {

std::vector<NeedleMilestone> NeedleMilestones(const SuturePlan& plan, const WoundAnalysis& wound,
                                              const NeedleGeometry& g, const SuturePathOptions& o) {
  std::vector<NeedleMilestone> out;
  if (!plan.ok) return out;
  // N's reference points: polar places on the body's circle about p_NC
  // (the tip off it), measured clockwise from N's origin as seen in L
  const Eigen::Vector3d c_N = g.p_NC();
  auto polar = [&](const Eigen::Vector3d& p_N) {
    const Eigen::Vector3d d = p_N - c_N;  // the origin is at (0, −r) from the centre in N
    // angle from the origin's direction, positive toward travel (+x_N)
    return std::make_pair(std::atan2(d.x(), -d.y()), std::hypot(d.x(), d.y()));
  };
  const auto tip = polar(g.p_NTip()), body = polar(g.p_NBody()), tail = polar(g.p_NTail());
  Eigen::Matrix3d src;
  src.col(0) = g.p_NTip();
  src.col(1) = g.p_NBody();
  src.col(2) = g.p_NTail();
  const double a0 = plan.bite_angle_rad + o.lead_in_rad, a1 = plan.exit_angle_rad - o.overturn_rad;
  const int steps = static_cast<int>(std::ceil((a0 - a1) / o.step_rad));
  for (int k = 0; k <= steps; ++k) {
    NeedleMilestone m;
    m.tip_angle_rad = a0 - (a0 - a1) * k / steps;
    // the needle turns clockwise in L: a point ahead by polar angle φ sits at tip_angle − (φ − φ_tip)
    auto place = [&](const std::pair<double, double>& pol) {
      const double a = m.tip_angle_rad + (tip.first - pol.first);
      return plan.LtoO(wound, plan.centre_L + pol.second * Eigen::Vector2d(std::cos(a), std::sin(a)));
    };
    m.tip_O = place(tip);
    m.body_O = place(body);
    m.tail_O = place(tail);
    Eigen::Matrix3d dst;
    dst.col(0) = m.tip_O;
    dst.col(1) = m.body_O;
    dst.col(2) = m.tail_O;
    m.X_ON.matrix() = Eigen::umeyama(src, dst, false);
    out.push_back(m);
  }
  return out;
}

namespace {

// One leg of the stitch: its milestones and their joints, checked on
// `checker`; where it collides past the exit (not before min_past_exit) it
// is cut short, then cut until its last pose is clear by end_clearance_m.
// False with the reason where it cannot end clear with the tip out, and
// *stop_at: the last milestone of the uncut leg the driver reaches clear and
// stops at clear by end_clearance_m (−1: none).
bool FinishLeg(const SuturePlan& plan, const CollisionChecker& checker, const SuturePathOptions& o,
               std::vector<NeedleMilestone>* ms, std::vector<JointVector>* q, int* truncated, double* min_clearance,
               int* stop_at, std::string* why) {
  *stop_at = -1;
  PathCollisionReport rs = checker.CheckPath(*q);
  const int margin = static_cast<int>(std::ceil(o.past_exit_backoff_rad / o.step_rad));
  const std::vector<JointVector> uncut = *q;
  auto find_stop = [&](int k) {
    while (k >= 0 && checker.Check(uncut[k]).min_clearance_m < o.end_clearance_m) --k;
    *stop_at = k;
  };
  // past the left exit the turn goes on only while the driver stays clear
  if (rs.collision && rs.first_segment >= 0) {
    // the milestone before the colliding segment, less a margin (the arm
    // leaves back along the path and must start clear)
    const int last_ok = std::max(0, rs.first_segment - margin);
    if ((*ms)[last_ok].tip_angle_rad <= plan.exit_angle_rad - o.min_past_exit_rad) {
      *truncated += static_cast<int>(q->size()) - (last_ok + 1);
      q->resize(last_ok + 1);
      ms->resize(last_ok + 1);
      rs = checker.CheckPath(*q);
    }
  }
  if (rs.collision) {
    find_stop(std::max(-1, rs.first_segment - margin));
    std::ostringstream m;
    m << "the stitch collides between milestones " << rs.first_segment << " and " << rs.first_segment + 1 << " of "
      << ms->size() << ", before the tip is out: " << rs.at_first.closest.body_a << " with "
      << rs.at_first.closest.body_b;
    *why = m.str();
    return false;
  }
  // the last pose clear by end_clearance_m: the milestones past the exit
  // dropped until it is (the path up to it was clear already)
  const size_t full = q->size();
  CollisionReport end = checker.Check(q->back());
  while (end.min_clearance_m < o.end_clearance_m && q->size() > 1 &&
         (*ms)[q->size() - 2].tip_angle_rad <= plan.exit_angle_rad - o.min_past_exit_rad) {
    q->pop_back(), ms->pop_back();
    end = checker.Check(q->back());
  }
  *truncated += static_cast<int>(full - q->size());
  if (end.min_clearance_m < o.end_clearance_m) {
    find_stop(static_cast<int>(q->size()) - 1);
    std::ostringstream m;
    m << "the stitch would end with " << end.closest.body_a << " " << std::fixed << std::setprecision(2)
      << end.min_clearance_m * 1e3 << " mm from " << end.closest.body_b << " (" << o.end_clearance_m * 1e3
      << " mm needed to leave from there), even cut short " << o.min_past_exit_rad << " rad past the exit";
    *why = m.str();
    return false;
  }
  *min_clearance = std::min(*min_clearance, rs.min_clearance_m);
  return true;
}

// IK of each milestone on grasp X_EN, seeded from `seed` then the previous;
// false with the reason where one is out of reach
bool SolveMilestones(const std::vector<NeedleMilestone>& ms, const Workcell& w, const Pose& X_WO, const Pose& X_EN,
                     JointVector seed, const IkOptions& ik, std::vector<JointVector>* q, std::string* why) {
  q->clear();
  for (size_t k = 0; k < ms.size(); ++k) {
    JointVector qk = seed;
    const IkSummary s = SolveIk(w.robot, w.tool_link, X_EN, X_WO * ms[k].X_ON, seed, &qk, ik);
    if (!s.converged) {
      std::ostringstream m;
      m << "out of reach: no inverse kinematics for milestone " << k << " of " << ms.size() << " (" << s.message << ")";
      *why = m.str();
      return false;
    }
    q->push_back(qk);
    seed = qk;
  }
  return true;
}

}  // namespace

SuturePath PlanSuturePath(const SuturePlan& plan, const WoundAnalysis& wound, const Workcell& w, const Pose& X_WO,
                          const Pose& X_EN, const JointVector& q_seed, const CollisionChecker& stitch_checker,
                          const IkOptions& ik, const SuturePathOptions& o) {
  SuturePath res;
  if (!plan.ok) {
    res.message = "no plan: " + plan.message;
    return res;
  }
  const std::vector<NeedleMilestone> all = NeedleMilestones(plan, wound, w.needle, o);
  std::vector<JointVector> q_all;
  if (!SolveMilestones(all, w, X_WO, X_EN, q_seed, ik, &q_all, &res.message)) return res;
  res.milestones = all;
  res.q = q_all;
  res.min_clearance_m = INFINITY;
  int stop_at = -1;
  std::string why;
  if (!FinishLeg(plan, stitch_checker, o, &res.milestones, &res.q, &res.truncated, &res.min_clearance_m, &stop_at,
                 &why)) {
    // a regrasp: the jaws open at the last clear milestone less the backoff
    // and slide back along the needle by the arc the rest of the turn needs
    const int k_r = stop_at;
    const double step = all.size() > 1 ? all[0].tip_angle_rad - all[1].tip_angle_rad : o.step_rad;
    const Eigen::Vector2d lb = plan.points_L[kLeftBite] - plan.centre_L;
    double left_bite_angle = std::atan2(lb.y(), lb.x());
    while (left_bite_angle > plan.bite_angle_rad) left_bite_angle -= 2.0 * M_PI;
    const double grasp = GraspArcPosition(w.needle, w.X_ED, X_EN);
    const double reach = std::min(o.regrasp_max_m, w.needle.body_length_m() - o.regrasp_tail_margin_m - grasp);
    const double r_needle = w.needle.radius_m();
    const int n_max = static_cast<int>(std::floor(reach / (step * r_needle) + 1e-9));
    res.collides_before_exit = true;  // (where no regrasp saves it: shallower may)
    res.message = why;
    if (o.regrasp_max_m <= 0.0) return res;
    if (k_r < 1 || all[k_r].tip_angle_rad > left_bite_angle - w.needle.tip_length_m / r_needle) {
      res.message += "; no regrasp: the tip is not through the left bite where the driver would stop";
      return res;
    }
    if (n_max < 1) {
      std::ostringstream m;
      m << "; no regrasp: the grasp (" << std::fixed << std::setprecision(3) << grasp * 1e3
        << " mm behind the tip's base) has no room to move back along the needle";
      res.message += m.str();
      return res;
    }
    const int n = std::min({n_max, static_cast<int>(all.size()) - 1 - k_r, k_r});
    SuturePath::Regrasp g;  // the record's only once it is planned
    g.at_milestone = k_r;
    g.arc_m = n * step * r_needle;
    g.X_EN = RegraspedX_EN(w.needle, X_EN, g.arc_m);
    g.milestones.assign(all.begin() + k_r, all.end());
    std::string why2;
    if (!SolveMilestones(g.milestones, w, X_WO, g.X_EN, q_all[k_r - n], ik, &g.q, &why2)) {
      res.collides_before_exit = false;
      res.message = why + "; after a regrasp: " + why2;
      return res;
    }
    CollisionOptions in_tissue = w.collision;
    in_tissue.allow_needle_in_tissue = true;
    const CollisionChecker after = w.MakeChecker(g.X_EN, in_tissue);
    res.truncated = 0;
    if (!FinishLeg(plan, after, o, &g.milestones, &g.q, &res.truncated, &res.min_clearance_m, &stop_at, &why2)) {
      std::ostringstream m;
      m << why << "; after a regrasp of " << std::fixed << std::setprecision(3) << g.arc_m * 1e3 << " mm: " << why2;
      res.message = m.str();
      return res;
    }
    // the first leg up to the regrasp; the slide is its own path back over
    // n milestones (the driver where it was; the needle stays in the tissue)
    res.milestones.assign(all.begin(), all.begin() + k_r + 1);
    res.q.assign(q_all.begin(), q_all.begin() + k_r + 1);
    res.min_clearance_m = std::min(res.min_clearance_m, stitch_checker.CheckPath(res.q).min_clearance_m);
    std::vector<JointVector> slide;
    for (int k = k_r; k > k_r - n; --k) slide.push_back(q_all[k]);
    slide.push_back(g.q.front());
    if (const PathCollisionReport s = stitch_checker.CheckPath(slide); s.collision) {
      res.message = why + "; the regrasp's slide collides: " + s.at_first.closest.body_a + " with " +
                    s.at_first.closest.body_b;
      return res;
    }
    g.slide_q = std::move(slide);
    g.planned = true;
    res.regrasp = std::move(g);
    res.collides_before_exit = false;
    res.message.clear();
  }
  // timing: the planned angular speed, each segment slowed to keep every joint within its limit
  const auto& lim = w.robot.limits();
  const double dt = o.step_rad / o.angular_speed_rad_s;
  auto timed = [&](const std::vector<JointVector>& q) {
    JointTrajectory tr;
    tr.t_s.push_back(0.0);
    tr.q_rad.push_back(q.front());
    for (size_t k = 1; k < q.size(); ++k) {
      double t = dt;
      for (int j = 0; j < w.robot.num_joints(); ++j) t = std::max(t, std::abs(q[k][j] - q[k - 1][j]) / (0.9 * lim[j].max_speed_rad_s));
      tr.t_s.push_back(tr.t_s.back() + t);
      tr.q_rad.push_back(q[k]);
      for (int j = 0; j < w.robot.num_joints(); ++j)
        res.max_joint_speed_fraction = std::max(res.max_joint_speed_fraction,
                                                std::abs(q[k][j] - q[k - 1][j]) / t / lim[j].max_speed_rad_s);
    }
    return tr;
  };
  res.stitch = timed(res.q);
  if (res.regrasp.planned) {
    res.regrasp.slide = timed(res.regrasp.slide_q);
    res.regrasp.stitch = timed(res.regrasp.q);
  }
  res.ok = true;
  return res;
}

}  // namespace octsuture
