// A Monte Carlo campaign: a base scenario with overrides, axes (scenario keys
// with lists of values) crossed into cells, and trials per cell, each trial's
// scenario and seed a function of the campaign alone (its seed, the cell and
// the trial's index), so that a trial's result never depends on which
// process or node ran it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "octsuture/scenario.h"

namespace octsuture {

// An axis: a scenario key and its values, or a named axis whose values are
// named sets of scenario keys (a variant each: `sources: {all: {},
// none: {errors.grasp: false, ...}}`), applied after `set` (a variant's
// value of a key wins over set's).
struct CampaignAxis {
  std::string key;                   // a scenario key, or the named axis's name
  std::vector<std::string> values;   // each value as YAML text ("0.5e-3", "phantom", "[1, 2, 3]"), or each variant's name
  std::vector<std::string> origins;  // where each value stands ("file:line: axes.key[i]")
  // a named axis: per variant, the keys it sets and where each stands (empty: a key's axis)
  std::vector<std::vector<Override>> variants;
  std::vector<std::vector<std::string>> variant_origins;
  bool named() const { return !variants.empty(); }
};

// Each trial's wound drawn at random (shape, width, depth, the block's tilt
// about both horizontal axes), else the scenario's wound.
struct CampaignWounds {
  bool random = false;
  std::vector<std::string> shapes{"v", "u", "notch", "random"};
  double width_lo_m = 2.5e-3, width_hi_m = 5.1e-3;
  double depth_lo_m = 1.2e-3, depth_hi_m = 3.1e-3;
  double tilt_rad = 0.15707963267948966;  // ±9°
};

// What one trial asks of a machine (the SLURM engine's request per task).
struct CampaignResources {
  int cpus = 2;
  double memory_gb = 2.0;
  int time_min = 30;
};

struct Campaign {
  std::string file;      // the campaign file, as given
  std::string name;      // 1-64 of [A-Za-z0-9._-]
  std::string base;      // the base scenario file (relative paths taken from the campaign file's folder)
  std::uint64_t seed = 0;
  // trials per cell: one number for every cell, or one per cell
  // (`trials_per_cell: [12, 13]`)
  std::vector<int> cell_trials{1};
  std::vector<Override> set;            // applied to the base before the axes
  std::vector<std::string> set_origins;
  std::vector<CampaignAxis> axes;       // crossed in this order, the first slowest
  // axes whose values do not enter the trials' seeds (`common_seeds: [sources]`):
  // trial i of two cells that differ only along them draws the same wound,
  // grasp, placement and every other random error — common random numbers,
  // so that their difference is the axis's alone (an error budget's)
  std::vector<std::string> common_seeds;
  CampaignWounds wounds;
  CampaignResources resources;

  int cells() const;
  int trials() const;                 // in all cells
  int TrialsIn(int cell) const;       // in one
  int MaxTrialsPerCell() const;
  // trial `index` of cell `cell` numbered over the campaign (cell by cell)
  int TrialNumber(int cell, int index) const;
  // per axis, the index of cell c's value
  std::vector<int> CellValues(int cell) const;
  // "tissue.material=phantom, grasp.error.arc_position_m=0.5e-3" ("(the base)" without axes)
  std::string CellLabel(int cell) const;
  // the seed of trial `index` of cell `cell`, in [0, 2^63 − 1] (the cell
  // with the common_seeds axes at their first value)
  std::uint64_t TrialSeed(int cell, int index) const;
  // the scenario of that trial: the base, the overrides, the cell's values,
  // the trial's seed and, with random wounds, its wound
  Scenario TrialScenario(int cell, int index) const;
};

// Reads a campaign file and checks it whole before any trial starts: unknown
// keys, wrong types, out-of-range values, an empty axis, an axis or override
// of a key no scenario has, and every cell's scenario loaded and validated.
// Errors name the file, the line and the key.
// base_override: read the base scenario from there instead (a campaign's
// copy in its output folder).
Campaign LoadCampaign(const std::string& path, const std::string& base_override = "");

// SplitMix64's finaliser (the campaign's seed derivation)
std::uint64_t CampaignMix(std::uint64_t x);

}  // namespace octsuture
