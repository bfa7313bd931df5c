// JSON forms shared by the commands' records (the heavy JSON header stays in
// the commands that write records).
#pragma once

#include <nlohmann/json.hpp>

#include <fstream>
#include <stdexcept>
#include <string>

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

// the trial records a `run` wrote in folder `from` (its trials.json): a
// list, or an error naming the file
inline nlohmann::json ReadTrialRecords(const std::string& from) {
  const std::string record = from + "/trials.json";
  std::ifstream in(record);
  if (!in) throw std::runtime_error(record + ": cannot open (--from names a folder `octsuture run` wrote)");
  nlohmann::json trials;
  try {
    trials = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(record + ": not JSON (" + e.what() + ")");
  }
  if (!trials.is_array()) throw std::runtime_error(record + ": not a list of trial records");
  return trials;
}

}  // namespace octsuture::cli
