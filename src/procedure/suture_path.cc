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

SuturePath PlanSuturePath(const SuturePlan& plan, const WoundAnalysis& wound, const Workcell& w, const Pose& X_WO,
                          const Pose& X_EN, const JointVector& q_seed, const CollisionChecker& stitch_checker,
                          const IkOptions& ik, const SuturePathOptions& o) {
  SuturePath res;
  if (!plan.ok) {
    res.message = "no plan: " + plan.message;
    return res;
  }
  res.milestones = NeedleMilestones(plan, wound, w.needle, o);
  JointVector seed = q_seed;
  for (size_t k = 0; k < res.milestones.size(); ++k) {
    JointVector q = seed;
    const IkSummary s = SolveIk(w.robot, w.tool_link, X_EN, X_WO * res.milestones[k].X_ON, seed, &q, ik);
    if (!s.converged) {
      std::ostringstream m;
      m << "out of reach: no inverse kinematics for milestone " << k << " of " << res.milestones.size() << " ("
        << s.message << ")";
      res.message = m.str();
      return res;
    }
    res.q.push_back(q);
    seed = q;
  }
  // collisions of the stitch: the needle may be in the tissue, nothing else may
  PathCollisionReport rs = stitch_checker.CheckPath(res.q);
  // past the left exit the turn goes on only while the driver stays clear
  if (rs.collision && rs.first_segment >= 0) {
    // the milestone before the colliding segment, less a margin (the arm
    // leaves back along the path and must start clear)
    const int margin = static_cast<int>(std::ceil(o.past_exit_backoff_rad / o.step_rad));
    const int last_ok = std::max(0, rs.first_segment - margin);
    if (res.milestones[last_ok].tip_angle_rad <= plan.exit_angle_rad - o.min_past_exit_rad) {
      res.truncated = static_cast<int>(res.q.size()) - (last_ok + 1);
      res.q.resize(last_ok + 1);
      res.milestones.resize(last_ok + 1);
      rs = stitch_checker.CheckPath(res.q);
    }
  }
  // the last pose clear by end_clearance_m: the milestones past the exit
  // dropped until it is (the path up to it was clear already)
  if (!rs.collision) {
    const size_t full = res.q.size();
    CollisionReport end = stitch_checker.Check(res.q.back());
    while (end.min_clearance_m < o.end_clearance_m && res.q.size() > 1 &&
           res.milestones[res.q.size() - 2].tip_angle_rad <= plan.exit_angle_rad - o.min_past_exit_rad) {
      res.q.pop_back(), res.milestones.pop_back();
      end = stitch_checker.Check(res.q.back());
    }
    res.truncated += static_cast<int>(full - res.q.size());
    if (end.min_clearance_m < o.end_clearance_m) {
      std::ostringstream m;
      m << "the stitch would end with " << end.closest.body_a << " " << std::fixed << std::setprecision(2)
        << end.min_clearance_m * 1e3 << " mm from " << end.closest.body_b << " (" << o.end_clearance_m * 1e3
        << " mm needed to leave from there), even cut short " << o.min_past_exit_rad << " rad past the exit";
      res.collides_before_exit = true;
      res.message = m.str();
      return res;
    }
  }
  if (rs.collision) {
    std::ostringstream m;
    m << "the stitch collides between milestones " << rs.first_segment << " and " << rs.first_segment + 1 << " of "
      << res.milestones.size() << ", before the tip is out: " << rs.at_first.closest.body_a << " with "
      << rs.at_first.closest.body_b;
    res.collides_before_exit = true;
    res.message = m.str();
    return res;
  }
  res.min_clearance_m = rs.min_clearance_m;
  // timing: the planned angular speed, each segment slowed to keep every joint within its limit
  const auto& lim = w.robot.limits();
  auto segment_time = [&](const JointVector& a, const JointVector& b, double t_min) {
    double t = t_min;
    for (int j = 0; j < w.robot.num_joints(); ++j) t = std::max(t, std::abs(b[j] - a[j]) / (0.9 * lim[j].max_speed_rad_s));
    return t;
  };
  const double dt = o.step_rad / o.angular_speed_rad_s;
  res.stitch.t_s.push_back(0.0);
  res.stitch.q_rad.push_back(res.q.front());
  for (size_t k = 1; k < res.q.size(); ++k) {
    const double t = segment_time(res.q[k - 1], res.q[k], dt);
    res.stitch.t_s.push_back(res.stitch.t_s.back() + t);
    res.stitch.q_rad.push_back(res.q[k]);
    for (int j = 0; j < w.robot.num_joints(); ++j)
      res.max_joint_speed_fraction = std::max(res.max_joint_speed_fraction,
                                              std::abs(res.q[k][j] - res.q[k - 1][j]) / t / lim[j].max_speed_rad_s);
  }
  res.ok = true;
  return res;
}

}  // namespace octsuture
