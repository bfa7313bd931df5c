// The grading region's B-scan through the thread, marked: the surface the
// crossings were taken on (yellow), the thread's points found (cyan), the
// fitted circles (orange), the planned points (white crosses), the points
// found (magenta dots) and, where known, the true ones (green crosses).
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

#include "octsuture/oct/oct.h"
#include "octsuture/perception/suture_grading.h"

namespace octsuture::cli {

void GradingPicture(const Volume8& v, const SutureGrade& grade, const std::array<Eigen::Vector3d, 4>& planned_O,
                    const std::array<Eigen::Vector3d, 4>* truth_O, const std::string& path);

}  // namespace octsuture::cli
