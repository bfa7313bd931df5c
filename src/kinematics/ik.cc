#include "octsuture/kinematics/ik.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Cholesky>

namespace octsuture {

bool IkOptions::IsValid(std::string* error) const {
  auto bad = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (max_iterations < 1) return bad("ik.max_iterations must be at least 1");
  if (max_restarts < 0) return bad("ik.max_restarts must not be negative");
  if (!(position_tolerance_m > 0.0)) return bad("ik.position_tolerance_m must be positive");
  if (!(rotation_tolerance_rad > 0.0)) return bad("ik.rotation_tolerance_rad must be positive");
  if (!(rotation_weight_m > 0.0)) return bad("ik.rotation_weight_m must be positive");
  if (!(restart_spread_rad >= 0.0)) return bad("ik.restart_spread_rad must not be negative");
  if (!(joint_margin_rad >= 0.0 && joint_margin_rad < 0.5)) return bad("ik.joint_margin_rad must be in [0, 0.5) rad");
  return true;
}

namespace {

struct Error {
  Vector6d e;  // [p* − p; Log(R* Rᵀ)] in W
  double position_m, rotation_rad, cost;
};

Error Evaluate(const Pose& X_WT, const Pose& X_WT_target, double w2) {
  Error r;
  r.e.head<3>() = X_WT_target.translation() - X_WT.translation();
  r.e.tail<3>() = LogSO3(X_WT_target.linear() * X_WT.linear().transpose());
  r.position_m = r.e.head<3>().norm();
  r.rotation_rad = r.e.tail<3>().norm();
  r.cost = r.position_m * r.position_m + w2 * r.rotation_rad * r.rotation_rad;
  return r;
}

// (q4 ± π, −q5, q6 ± π), each ± chosen to stay inside the limits if it can
JointVector FlipWrist(const RobotModel& model, const JointVector& q) {
  JointVector f = q;
  f[4] = -q[4];
  for (int j : {3, 5}) {
    const JointLimits& lim = model.limits()[j];
    const double up = q[j] + M_PI, down = q[j] - M_PI;
    f[j] = (up <= lim.upper_rad && (std::abs(up) < std::abs(down) || down < lim.lower_rad)) ? up : down;
  }
  return f;
}

}  // namespace

IkSummary SolveIk(const RobotModel& model, int link_F, const Pose& X_FT, const Pose& X_WT_target,
                  const JointVector& q_seed, JointVector* q_out, const IkOptions& opt) {
  const double w2 = opt.rotation_weight_m * opt.rotation_weight_m;
  const Eigen::Vector3d p_FT = X_FT.translation();
  IkSummary summary;
  std::mt19937 rng(opt.restart_seed);
  std::uniform_real_distribution<double> spread(-opt.restart_spread_rad, opt.restart_spread_rad);

  // the limits less the margin (a joint's whole range where it is narrower than twice the margin)
  const auto clamp = [&](const JointVector& q) {
    JointVector c = model.Clamp(q);
    for (int j = 0; j < c.size(); ++j) {
      const JointLimits& lim = model.limits()[j];
      const double m = std::min(opt.joint_margin_rad, 0.5 * (lim.upper_rad - lim.lower_rad));
      c[j] = std::clamp(c[j], lim.lower_rad + m, lim.upper_rad - m);
    }
    return c;
  };
  JointVector best_q = clamp(q_seed);
  double best_cost = INFINITY;
  Error best_err{};

  for (int attempt = 0; attempt <= opt.max_restarts; ++attempt) {
    JointVector q = q_seed;
    if (attempt > 0) ++summary.restarts;
    if (opt.wrist_flip && attempt % 2 == 1) q = FlipWrist(model, q);
    if (attempt > 1)
      for (int i = 0; i < q.size(); ++i) q[i] += spread(rng);
    q = clamp(q);
    Pose X_WF;
    Jacobian6 J = model.PointJacobian(q, link_F, p_FT, &X_WF);
    Error err = Evaluate(X_WF * X_FT, X_WT_target, w2);
    double lambda = 1e-6;
    for (int it = 0; it < opt.max_iterations; ++it) {
      if (err.position_m < opt.position_tolerance_m && err.rotation_rad < opt.rotation_tolerance_rad) break;
      ++summary.iterations;
      // weighted normal equations: (Jᵀ W J + λ diag(Jᵀ W J) + λ I) Δq = Jᵀ W e
      Jacobian6 WJ = J;
      WJ.bottomRows<3>() *= w2;
      const Jacobian6 H = J.transpose() * WJ;
      const JointVector g = WJ.transpose() * err.e;
      bool improved = false;
      for (int tries = 0; tries < 12 && !improved; ++tries) {
        Jacobian6 A = H;
        A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
        const JointVector dq = A.ldlt().solve(g);
        const JointVector q_try = clamp(q + dq);
        Pose X_WF_try;
        const Jacobian6 J_try = model.PointJacobian(q_try, link_F, p_FT, &X_WF_try);
        const Error err_try = Evaluate(X_WF_try * X_FT, X_WT_target, w2);
        if (err_try.cost < err.cost) {
          q = q_try;
          J = J_try;
          err = err_try;
          lambda = std::max(lambda * 0.1, 1e-12);
          improved = true;
        } else {
          lambda *= 10.0;
        }
      }
      if (!improved) break;  // stuck: at a joint limit or a local minimum
    }
    if (err.cost < best_cost) {
      best_cost = err.cost;
      best_q = q;
      best_err = err;
    }
    if (err.position_m < opt.position_tolerance_m && err.rotation_rad < opt.rotation_tolerance_rad) {
      summary.converged = true;
      break;
    }
  }
  *q_out = best_q;
  summary.position_residual_m = best_err.position_m;
  summary.rotation_residual_rad = best_err.rotation_rad;
  summary.message = summary.converged
                        ? "converged"
                        : "no solution within the joint limits (less " + std::to_string(opt.joint_margin_rad) + " rad) after " + std::to_string(summary.restarts + 1) +
                              " attempts (best residual " + std::to_string(best_err.position_m * 1e3) + " mm, " +
                              std::to_string(best_err.rotation_rad) + " rad)";
  return summary;
}

}  // namespace octsuture
