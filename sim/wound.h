// The tissue's rest shape: the top surface height h(x, z) ≤ 0 in the tissue
// frame T (x across the wound, y up, z along it), the wound a valley of h,
// with roughness.  Ground truth: only the simulated world and evaluation
// code read it, never the pipeline under test.
#pragma once

#include <cstdint>
#include <vector>

#include "octsuture/scenario.h"

namespace octsuture::sim {

class WoundShape {
 public:
  // random shapes, roughness and the variation along the wound are drawn
  // from `seed`; `vary`: every shape's centre line and width vary along the
  // wound by wound.variation (errors.wound_variation)
  WoundShape(const Scenario::Wound& wound, const Scenario::Tissue& tissue, std::uint64_t seed, bool vary = false);

  // depth of the wound below the unwounded surface at (x, z), ≥ 0
  double WoundDepth(double x_m, double z_m) const;
  // the top surface: −WoundDepth + roughness
  double TopHeight(double x_m, double z_m) const;
  // the wound's centre line and half width at z (random shapes wander)
  double CentreX(double z_m) const;
  double HalfWidth(double z_m) const;
  const Scenario::Wound& params() const { return w_; }
  // errors.wound_variation's sum of sinusoids first..first+2 at z, in [−1, 1] (0: off)
  double Variation(int first, double z_m) const;

 private:
  Scenario::Wound w_;
  double roughness_rms_;
  struct Mode { double kx, kz, phase, amplitude; };
  std::vector<Mode> roughness_;  // sum of sinusoids, scaled to the RMS
  std::vector<Mode> shape_;      // random shape: slow variations along z
  std::vector<Mode> variation_;  // errors.wound_variation: three for the centre, three for the width (empty: off)
};

}  // namespace octsuture::sim
