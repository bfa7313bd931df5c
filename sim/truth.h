// The ground truth of one trial: where the needle really sits in the jaws and
// where the scanner really stands, drawn from the scenario's error
// distributions with its seed.  Evaluation code reads it; the pipeline under
// test never does.
#pragma once

#include "octsuture/scenario.h"
#include "octsuture/kinematics/workcell.h"

namespace octsuture::sim {

struct TrialTruth {
  Grasp grasp;      // the true grasp parameters
  Pose X_EN;        // true needle frame in the flange frame
  Pose X_WO;        // true OCT frame in W
};

// Grasp: uniform within grasp.error around the nominal (when errors.grasp);
// scanner: uniform within oct.placement_error (position per axis, and a
// rotation of uniform angle about a uniform axis).
TrialTruth SampleTruth(const Scenario& s, const Workcell& w);

}  // namespace octsuture::sim
