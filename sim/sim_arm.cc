#include "sim/sim_arm.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <mujoco/mujoco.h>

namespace octsuture::sim {

namespace {

// The joint position nearest `qpos` (within 64 ulps either way) whose
// reading, qpos − offset, survives the trip to degrees and back unchanged:
// where a resting arm is put, so that the bench's link, which reads the
// joints in degrees, reads the bits the simulated backend reads.
double ReadableRest(double qpos, double offset) {
  double up = qpos, down = qpos;
  for (int k = 0; k <= 64; ++k) {
    for (const double c : {up, down}) {
      const double x = c - offset;
      if (JointDegToRad(JointRadToDeg(x)) == x) return c;
    }
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
  }
  return qpos;
}

}  // namespace

SimArm::SimArm(Scene* scene, const RobotModel& robot, const CollisionChecker* checker, const SimArmOptions& options)
    : scene_(scene), robot_(&robot), checker_(checker), opt_(options), rng_(options.seed ^ 0x2545f4914f6cdd1dULL) {
  // the arm as placed, at its nearest readable joints (still)
  mjData* d = scene_->data();
  for (int i = 0; i < 6; ++i) d->qpos[i] = ReadableRest(d->qpos[i], 0.0), d->qvel[i] = 0.0;
  mj_forward(scene_->model(), d);
}

JointVector SimArm::JointPositions() { return scene_->JointPositions() - offset_; }

double SimArm::time_s() const { return scene_->data()->time; }

void SimArm::Stop() { stop_ = true; }

void SimArm::NewOffset(const JointVector& q) {
  offset_.setZero();
  if (!(opt_.repeatability_m > 0.0)) return;
  // a flange displacement uniform in the ball of the repeatability's radius,
  // mapped to the joints through the Jacobian's pseudo-inverse
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Vector3d dir(g(rng_), g(rng_), g(rng_));
  const Eigen::Vector3d dp = dir.normalized() * opt_.repeatability_m * std::cbrt(u(rng_));
  const int tool = robot_->LinkIndex("tool0");
  const Jacobian6 J = robot_->PointJacobian(q, tool, Eigen::Vector3d::Zero());
  Vector6d twist = Vector6d::Zero();
  twist.head<3>() = dp;
  offset_ = J.completeOrthogonalDecomposition().solve(twist);
}

void SimArm::Step(const JointVector& q_ref, const JointVector& qd_ref) {
  const mjModel* m = scene_->model();
  mjData* d = scene_->data();
  // computed torque: τ = M (Kp e + Kd ė) + bias, the reference shifted by the hidden offset
  const double w = opt_.servo_bandwidth_rad_s, kp = w * w, kd = 2.0 * w;
  Eigen::Matrix<double, 6, 1> acc;
  for (int i = 0; i < 6; ++i)
    acc[i] = kp * (q_ref[i] + offset_[i] - d->qpos[i]) + kd * (qd_ref[i] - d->qvel[i]);
  M_.resize(static_cast<size_t>(m->nv) * m->nv);
  mj_fullM(m, M_.data(), d->qM);
  for (int i = 0; i < 6; ++i) {
    double tau = d->qfrc_bias[i] + m->dof_damping[i] * d->qvel[i];
    for (int j = 0; j < 6; ++j) tau += M_[i * m->nv + j] * acc[j];
    d->ctrl[i] = tau;
  }
  mj_step(m, d);
  if (on_step_) on_step_(d->time);
}

void SimArm::Execute(const JointTrajectory& tr) {
  const size_t n = tr.t_s.size();
  if (n == 0 || n != tr.q_rad.size()) throw std::runtime_error("SimArm: the trajectory needs one time per knot");
  for (size_t i = 0; i < n; ++i) {
    if (!robot_->WithinLimits(tr.q_rad[i], 1e-9))
      for (int j = 0; j < 6; ++j) {
        const auto& lim = robot_->limits()[j];
        if (tr.q_rad[i][j] < lim.lower_rad - 1e-9 || tr.q_rad[i][j] > lim.upper_rad + 1e-9)
          throw std::runtime_error("SimArm: knot " + std::to_string(i) + ": " + robot_->joint_names()[j] + " = " +
                                   std::to_string(tr.q_rad[i][j]) + " rad is outside its limits");
      }
    if (i > 0) {
      const double dt = tr.t_s[i] - tr.t_s[i - 1];
      if (!(dt > 0.0)) throw std::runtime_error("SimArm: knot " + std::to_string(i) + ": times must increase");
      for (int j = 0; j < 6; ++j) {
        const double v = std::abs(tr.q_rad[i][j] - tr.q_rad[i - 1][j]) / dt;
        if (v > robot_->limits()[j].max_speed_rad_s * (1.0 + 1e-9))
          throw std::runtime_error("SimArm: segment " + std::to_string(i - 1) + ": " + robot_->joint_names()[j] +
                                   " would turn at " + std::to_string(v) + " rad/s, above its limit");
      }
    }
  }
  // the move starts where the arm is: its first knot must be the current position
  const JointVector here = JointPositions();
  if ((tr.q_rad[0] - here).cwiseAbs().maxCoeff() > 1e-4)
    throw std::runtime_error("SimArm: the trajectory does not start at the arm's position");
  if (checker_) {
    const PathCollisionReport r = checker_->CheckPath(tr.q_rad);
    if (r.collision)
      throw std::runtime_error("SimArm: the path collides on segment " + std::to_string(r.first_segment) + " (" +
                               r.at_first.closest.body_a + " / " + r.at_first.closest.body_b + ")");
  }
  stop_ = false;
  ++moves_;
  // a new repeatability offset for this move, faded in along it
  const JointVector old_offset = offset_;
  NewOffset(tr.q_rad.back());
  const JointVector new_offset = offset_;
  const mjModel* m = scene_->model();
  const double dt = m->opt.timestep, T = tr.t_s.back();
  const double lag = opt_.latency_s, tau = opt_.filter_time_s;
  // the path at time u (s from its start): position and velocity
  size_t k = 0;
  auto path = [&](double u, JointVector* q, JointVector* qd) {
    *q = tr.q_rad.back(), *qd = JointVector::Zero();
    if (n < 2 || u >= T) return;
    if (u < 0.0) {  // (the latency: not started yet)
      *q = tr.q_rad.front();
      return;
    }
    while (k + 2 < n && tr.t_s[k + 1] <= u) ++k;
    const double span = tr.t_s[k + 1] - tr.t_s[k];
    const double f = std::clamp((u - tr.t_s[k]) / span, 0.0, 1.0);
    *q = tr.q_rad[k] + f * (tr.q_rad[k + 1] - tr.q_rad[k]);
    *qd = (tr.q_rad[k + 1] - tr.q_rad[k]) / span;
  };
  JointVector q_f = tr.q_rad.front();  // the filter's state
  const double end = T + lag + 5.0 * tau + opt_.settle_time_s;
  for (double t = 0.0; t < end && !stop_; t += dt) {
    JointVector q_ref, qd_ref;
    path(t - lag, &q_ref, &qd_ref);
    if (tau > 0.0) {  // exact discretisation of dy/dt = (r − y)/τ over the step
      const double a = 1.0 - std::exp(-dt / tau);
      const JointVector step = a * (q_ref - q_f);
      q_f += step;
      q_ref = q_f, qd_ref = step / dt;
    }
    const double fade = T > 0.0 ? std::clamp(t / T, 0.0, 1.0) : 1.0;
    offset_ = old_offset + fade * (new_offset - old_offset);
    Step(q_ref, qd_ref);
  }
  offset_ = new_offset;
  const double rest_end = end + opt_.rest_timeout_s;
  // (held on at the last knot until the arm rests there)
  for (double t = end; t < rest_end && !stop_ && !AtRest(tr.q_rad.back()); t += dt) Step(tr.q_rad.back(), JointVector::Zero());
  if (!stop_) SnapToRest(tr.q_rad.back());
}

void SimArm::SnapToRest(const JointVector& q_goal) {
  mjData* d = scene_->data();
  for (int i = 0; i < 6; ++i)
    if (!(std::abs(d->qpos[i] - offset_[i] - q_goal[i]) < opt_.snap_tolerance_rad && std::abs(d->qvel[i]) < opt_.snap_speed_rad_s))
      return;
  for (int i = 0; i < 6; ++i) d->qpos[i] = ReadableRest(q_goal[i] + offset_[i], offset_[i]), d->qvel[i] = 0.0;
  mj_forward(scene_->model(), d);
}

bool SimArm::AtRest(const JointVector& q_ref) const {
  const mjData* d = scene_->data();
  const double tol = opt_.rest_tolerance_rad, v_tol = tol * opt_.servo_bandwidth_rad_s;
  for (int i = 0; i < 6; ++i)
    if (!(std::abs(d->qpos[i] - offset_[i] - q_ref[i]) < tol && std::abs(d->qvel[i]) < v_tol)) return false;
  return true;
}

void SimArm::BeginStream(const JointVector& q_end, double duration_s) {
  if (streaming_) EndStream();
  stop_ = false;
  ++moves_;
  stream_from_ = offset_;
  NewOffset(q_end);
  stream_to_ = offset_;
  stream_goal_ = q_end;
  offset_ = stream_from_;
  stream_t_ = 0.0;
  stream_T_ = std::max(0.0, duration_s);
  streaming_ = true;
}

void SimArm::Follow(const JointVector& q_ref, const JointVector& qd_ref, double dt) {
  const double h = scene_->model()->opt.timestep;
  for (double t = 0.0; t < dt - 0.5 * h; t += h) {
    if (streaming_) {
      stream_t_ += h;
      const double fade = stream_T_ > 0.0 ? std::clamp(stream_t_ / stream_T_, 0.0, 1.0) : 1.0;
      offset_ = stream_from_ + fade * (stream_to_ - stream_from_);
    }
    Step(q_ref, qd_ref);
  }
}

void SimArm::EndStream() {
  if (streaming_) {
    offset_ = stream_to_;
    SnapToRest(stream_goal_);
  }
  streaming_ = false;
}

}  // namespace octsuture::sim
