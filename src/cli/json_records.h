// JSON forms shared by the commands' records (the heavy JSON header stays in
// the commands that write records).
#pragma once

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "octsuture/kinematics/se3.h"

namespace octsuture::cli {

inline nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
inline nlohmann::json Vec2(const Eigen::Vector2d& v) { return nlohmann::json::array({v.x(), v.y()}); }

// a pose as its translation (m) and unit quaternion (w, x, y, z)
inline nlohmann::json PoseJson(const Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  return {{"xyz_m", Vec(X.translation())}, {"quat_wxyz", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace octsuture::cli
