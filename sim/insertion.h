// A scripted stitch in the simulated world: the needle turned about a fixed
// centre above the wound, in the wound's cross-section, deep enough to reach
// 80 % of the wound's depth (shallower in 10 % steps, down to the planner's
// minimum depth, where the driver would reach the tissue before the tip has
// turned min_past_exit_rad past the exit or the circle would go into the
// surface within the planner's rim margin of a rim, as the planned stitch;
// none: no stitch); then withdrawal, pull-through and relaxation.
// It exercises the world (arm, tissue, needle–tissue interaction, ground
// truth) without the planner under test: its path is made from the truth.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "octsuture/scenario.h"
#include "sim/world.h"

namespace octsuture::sim {

// The needle's pose in T as it turns: φ = 0 puts the needle's origin level
// with the centre on the +x side (the tip heading down); φ grows as the tip
// goes down, across to −x and up.
Pose StitchPose_TN(const Eigen::Vector3d& p_TC, double r_m, double phi_rad);

struct InsertionOptions {
  // (at the scenario's planning.path.angular_speed_rad_s)
  double start_angle_rad = -0.45;
  double depth_fraction = 0.8;        // of the wound's depth, as the paper's planner
  // false: neither the planner's minimum depth nor its rim margin bounds the
  // stitch (a sweep across the margin: scripts/rim_sweep.sh)
  bool planner_limits = true;
  // past the angle where the tip leaves the rest surface (0.3 mm above it)
  // the needle turns on as far as the driver stays clear, up to the
  // scenario's planning.path.overturn_rad, and at least its
  // min_past_exit_rad (else shallower), as the planned stitch
};

struct InsertionResult {
  bool ok = false;                          // the stitch ran and made one track (StitchAccount::OneTrack)
  std::string message;
  Eigen::Vector3d p_TC = Eigen::Vector3d::Zero();  // the stitch circle's centre, T
  double end_angle_rad = 0.0;
  double depth_fraction = 0.0;              // of the wound's depth, as made
  // where the stitch circle goes into the rest surface, its distance outside
  // the wound's rim (the nearer of the two sides; < 0: inside)
  double rim_clearance_m = NAN;
  StitchAccount account;                    // the world's account of the stitch
  double wall_time_s = 0.0;
};

// Trial i of a study: the base scenario with its own seed; the random one
// also draws the wound's shape, width (2.5–5.1 mm), depth (1.2–3.1 mm) and the
// surface tilt (±9° about both horizontal axes), the paper's ranges.
Scenario StitchScenario(const Scenario& base, int i);
Scenario RandomStitchScenario(const Scenario& base, int i);

// The scripted stitch in `world` (its tissue placed, the arm at home):
// approach, stitch, then the world's release of the needle (withdrawal,
// pull-through, relaxation).
InsertionResult RunInsertion(World& world, const InsertionOptions& options = {});

}  // namespace octsuture::sim
