// The simulated bench for a calibration: the bare stage (the tissue block is
// not imaged), the arm behind the Arm interface, the scanner behind the
// OctScanner interface, and the trial's ground truth for grading.
#pragma once

#include <string>

#include "oct_sim.h"
#include "octsuture/scenario.h"
#include "octsuture/workcell.h"
#include "scene.h"
#include "sim_arm.h"
#include "tissue.h"
#include "truth.h"

namespace octsuture::sim {

struct CalibrationBench {
  Scenario s;
  Workcell w;
  TrialTruth truth;  // evaluation only
  Tissue tissue;
  Scene scene;
  SimArm arm;
  SimOctScanner scanner;
  // scenario_source names the scenario in error messages; the tissue mesh is
  // coarsened (it is not imaged), the arm starts at home
  CalibrationBench(const Scenario& scenario, const std::string& scenario_source);
  // the true needle pose in the true O, as the arm stands now
  Pose TrueX_ON() const;
  static Scenario ForCalibration(Scenario s);
};

}  // namespace octsuture::sim
