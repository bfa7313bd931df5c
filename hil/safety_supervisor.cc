#include "hil/safety_supervisor.h"

#include <cmath>
#include <numbers>
#include <cstdio>
#include <limits>
#include <sstream>

namespace octsuture::hil {

bool SafetyLimits::IsValid(std::string* why) const {
  auto bad = [&](const std::string& what) {
    *why = what;
    return false;
  };
  if (!(joint_margin_rad >= 0.0 && joint_margin_rad < 0.5)) return bad("hil.safety.joint_margin_rad must be in [0, 0.5) rad");
  if (!(speed_fraction > 0.0 && speed_fraction <= 1.0)) return bad("hil.safety.speed_fraction must be in (0, 1]");
  if (!(max_accel_rad_s2 > 0.0 && max_accel_rad_s2 < 1e4)) return bad("hil.safety.max_accel_rad_s2 must be in (0, 1e4)");
  if (!(max_tracking_error_rad > 0.0 && max_tracking_error_rad < 1.0))
    return bad("hil.safety.max_tracking_error_rad must be in (0, 1) rad");
  if (tracking_lag_cycles < 0 || tracking_lag_cycles > 250) return bad("hil.safety.tracking_lag_cycles must be in 0 … 250");
  if (!(watchdog_s > 0.0 && watchdog_s <= 60.0)) return bad("hil.safety.watchdog_s must be in (0, 60] s");
  if (!(cycle_s > 0.0 && cycle_s <= 0.1)) return bad("the EGM cycle must be in (0, 0.1] s");
  if (!tip_box_lo_W.allFinite() || !tip_box_hi_W.allFinite()) return bad("hil.safety.tip_box corners must be finite");
  return true;
}

SafetySupervisor::SafetySupervisor(const RobotModel& model, const SafetyLimits& limits, TipFunction tip)
    : limits_(limits), tip_(std::move(tip)), history_(static_cast<size_t>(limits.tracking_lag_cycles) + 1) {
  for (int j = 0; j < 6; ++j) {
    const JointLimits& l = model.limits().at(j);
    lower_[j] = l.lower_rad + limits.joint_margin_rad;
    upper_[j] = l.upper_rad - limits.joint_margin_rad;
    speed_[j] = l.max_speed_rad_s * limits.speed_fraction;
  }
}

namespace {
std::string Deg(double rad) {
  std::ostringstream o;
  o.precision(4);
  o << rad * 180.0 / std::numbers::pi << "°";
  return o.str();
}
}  // namespace

bool SafetySupervisor::Limits(const JointVector& q, std::string* why) const {
  for (int j = 0; j < 6; ++j) {
    if (!std::isfinite(q[j])) {
      *why = "joint " + std::to_string(j + 1) + " is not finite";
      return false;
    }
    if (q[j] < lower_[j] || q[j] > upper_[j]) {
      *why = "joint " + std::to_string(j + 1) + " at " + Deg(q[j]) + " outside its limits less the margin [" +
             Deg(lower_[j]) + ", " + Deg(upper_[j]) + "]";
      return false;
    }
  }
  return true;
}

bool SafetySupervisor::CheckStream(const JointVector& from, const std::vector<JointVector>& sp,
                                   std::string* why) const {
  const double c = limits_.cycle_s, amax = limits_.max_accel_rad_s2 * c * c;
  JointVector prev = from, step = JointVector::Zero();
  const bool box = (limits_.tip_box_lo_W.array() <= limits_.tip_box_hi_W.array()).all() && tip_;
  for (size_t i = 0; i <= sp.size(); ++i) {
    // past the end the stream holds its last setpoint: the arm comes to rest
    const JointVector& q = i < sp.size() ? sp[i] : (sp.empty() ? from : sp.back());
    std::string w;
    const std::string at = "setpoint " + std::to_string(i) + " of " + std::to_string(sp.size()) + ": ";
    if (!Limits(q, &w)) {
      *why = at + w;
      return false;
    }
    const JointVector d = q - prev;
    for (int j = 0; j < 6; ++j) {
      if (std::abs(d[j]) > speed_[j] * c * (1.0 + 1e-9)) {
        *why = at + "joint " + std::to_string(j + 1) + " moves " + Deg(std::abs(d[j])) + " in a cycle, more than its speed limit allows (" +
               Deg(speed_[j] * c) + ")";
        return false;
      }
      if (std::abs(d[j] - step[j]) > amax * (1.0 + 1e-6)) {
        std::ostringstream o;
        o << at << "joint " << j + 1 << " changes speed by " << std::abs(d[j] - step[j]) / (c * c)
          << " rad/s² over a cycle, more than the acceleration limit " << limits_.max_accel_rad_s2 << " rad/s²";
        *why = o.str();
        return false;
      }
    }
    if (box && i < sp.size()) {
      const Eigen::Vector3d p = tip_(q);
      if (!p.allFinite() || (p.array() < limits_.tip_box_lo_W.array()).any() ||
          (p.array() > limits_.tip_box_hi_W.array()).any()) {
        std::ostringstream o;
        o.precision(4);
        o << at << "the needle's tip at (" << p.x() << ", " << p.y() << ", " << p.z()
          << ") m in W is outside the workspace box";
        *why = o.str();
        return false;
      }
    }
    step = d;
    prev = q;
  }
  return true;
}

void SafetySupervisor::StartAt(const JointVector& q) {
  for (JointVector& h : history_) h = q;
  filled_ = 1;
  last_step_.setZero();
  last_cycles_ = 1;
}

bool SafetySupervisor::CheckCommand(const JointVector& q, int cycles, const char** why) {
  const double c = limits_.cycle_s * std::max(1, cycles);
  const double n = std::max(1, cycles);
  // the mean step over these n cycles against the mean step over the last
  // command's: their middles are (n + that command's cycles)/2 cycles apart
  const double apart = (n + last_cycles_) / 2.0;
  const double accel_step = limits_.max_accel_rad_s2 * limits_.cycle_s * limits_.cycle_s * apart;
  const JointVector& last = history_.front();
  for (int j = 0; j < 6; ++j) {
    const char* what = nullptr;
    double value = 0.0, limit = 0.0;
    if (!std::isfinite(q[j])) {
      what = "is not finite";
    } else if (q[j] < lower_[j] || q[j] > upper_[j]) {
      what = "is outside its limits less the margin (rad)", value = q[j], limit = q[j] < lower_[j] ? lower_[j] : upper_[j];
    } else if (std::abs(q[j] - last[j]) > speed_[j] * c * (1.0 + 1e-9)) {
      what = "moves faster than its speed limit (rad/s)", value = std::abs(q[j] - last[j]) / c, limit = speed_[j];
    } else if (std::abs((q[j] - last[j]) / n - last_step_[j]) > accel_step * (1.0 + 1e-6)) {
      what = "changes speed faster than the acceleration limit (rad/s²)";
      value = std::abs((q[j] - last[j]) / n - last_step_[j]) / (limits_.cycle_s * limits_.cycle_s * apart);
      limit = limits_.max_accel_rad_s2;
    }
    if (what) {
      std::snprintf(why_, sizeof why_, "command refused: joint %d %s: %.6g, limit %.6g", j + 1, what, value, limit);
      *why = why_;
      return false;
    }
  }
  last_step_ = (q - last) / n;
  last_cycles_ = static_cast<int>(n);
  for (size_t i = history_.size() - 1; i > 0; --i) history_[i] = history_[i - 1];
  history_.front() = q;
  filled_ = std::min<int>(filled_ + 1, static_cast<int>(history_.size()));
  return true;
}

bool SafetySupervisor::CheckTracking(const JointVector& measured, const char** why) {
  // the measured position against every command of the lag window: the
  // nearest counts (the controller's latency is not known to the cycle)
  for (int j = 0; j < 6; ++j) {
    double nearest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < std::max(1, filled_); ++i) nearest = std::min(nearest, std::abs(measured[j] - history_[i][j]));
    if (!std::isfinite(measured[j]) || nearest > limits_.max_tracking_error_rad) {
      std::snprintf(why_, sizeof why_, "tracking: joint %d measured %.6g rad, %.6g rad from the commands of the last %d cycles (bound %.6g)",
                    j + 1, measured[j], nearest, filled_, limits_.max_tracking_error_rad);
      *why = why_;
      return false;
    }
  }
  return true;
}

}  // namespace octsuture::hil
