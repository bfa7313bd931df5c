// The simulated swept-source OCT scanner.  Each A-scan's beam is traced
// through the simulated world — the driver and needle (metal: a specular
// return that depends on the angle to the surface normal, then shadow), the
// deformed tissue surface (reflection, Fresnel transmission, Snell
// refraction), subsurface scattering with Beer–Lambert attenuation and skin
// layers, exits and re-entries at the wound walls, the suture after
// pull-through — into a list of reflectors and scattering segments at
// optical delays.  The synthesizer turns that list into the real
// interferogram a balanced detector and a clipping 12-bit digitizer would
// deliver: source spectrum, residual reference DC, sample autocorrelation,
// roll-off with delay, shot and thermal noise.  Delays on the far side of
// zero delay fold back as complex-conjugate mirrors by themselves, because
// the interferogram is real.  The spectra then go through the core's
// A-scan processor like a digitizer's.
#pragma once

#include <complex>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "octsuture/oct/oct.h"
#include "octsuture/scenario.h"
#include "sim/scene.h"
#include "sim/tissue.h"

namespace octsuture::sim {

// What one beam meets, at optical delays (single pass, air units) from the
// zero-delay surface.  Amplitudes are fringe amplitudes in ADC counts
// before the source envelope and the roll-off.
struct BeamEvents {
  struct Reflector {
    double delay_m = 0.0;
    double amplitude = 0.0;
  };
  // scattering along a straight stretch inside tissue: bin by bin, amplitude
  // amp0 · exp(−mu_t · s) · speckle, s the geometric distance from its start
  struct Scatter {
    double delay0_m = 0.0, delay1_m = 0.0;
    double group_index = 1.0;
    double amp0 = 0.0;
    double mu_t_per_m = 0.0;
    Eigen::Vector3d p0_T, dir_T;  // geometric start and direction, T (speckle follows the material)
  };
  std::vector<Reflector> reflectors;
  std::vector<Scatter> scatters;
  bool shadowed_by_metal = false;
  double metal_delay_m = -1.0;  // first metal return (−1: none)
  double surface_delay_m = -1.0;  // first tissue surface (−1: none)
  void clear() {
    reflectors.clear();
    scatters.clear();
    shadowed_by_metal = false;
    metal_delay_m = surface_delay_m = -1.0;
  }
};

// Beam events → ADC counts.  Thread-safe: each call brings its own scratch.
class SpectrumSynthesizer {
 public:
  SpectrumSynthesizer(const SweepModel& sweep, const Scenario::Oct::Sweep& params);
  ~SpectrumSynthesizer();
  struct Scratch {  // per thread: the depth half-spectrum and the fringe
    int n = 0;
    float* B = nullptr;  // interleaved complex, n + 1 entries (FFTW-aligned)
    float* x = nullptr;  // 2n reals
    std::vector<float> fringe;  // a non-linear sweep's fringe, resampled from x
    std::vector<std::complex<float>> block, fine;
    std::vector<std::uint32_t> cell;   // speckle table index per bin of a scattering stretch
    std::vector<float> amp;            // its amplitude per bin, before the roll-off
    Scratch() = default;
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;
    ~Scratch();
  };
  std::unique_ptr<Scratch> NewScratch() const;
  // noise_seed: the same seed gives the same noise
  // true where anything but noise went into the spectrum (false: the beam met nothing within the depth range)
  bool Synthesize(const BeamEvents& events, std::uint64_t noise_seed, Scratch& scratch, std::uint16_t* out) const;
  double Rolloff(double delay_m) const;  // fringe amplitude factor at a delay

 private:
  SweepModel sweep_;
  Scenario::Oct::Sweep p_;
  std::vector<float> envelope_, shot_sigma_;  // source spectrum (peak 1), noise rms, per sample
  std::vector<float> bare_counts_;  // offset + envelope · DC per sample: a beam's counts before the noise, where it met nothing
  std::vector<float> rolloff_bin_;  // Rolloff at each depth bin
  struct Plans;
  std::unique_ptr<Plans> plans_;
};

class SimOctScanner : public OctScanner {
 public:
  // X_WO_true: where the scanner really is (ground truth, sim only)
  SimOctScanner(const Scenario& s, const Scene& scene, const Tissue& tissue, const Pose& X_WO_true);
  ~SimOctScanner() override;
  const SweepModel& sweep() const override { return sweep_; }
  void Acquire(const ScanPattern& pattern, const RawSink& sink) override;
  // each B-scan's sums, made as its spectra are (see RawSums)
  const RawSums* DeliveredSums() const override { return delivered_; }
  // traces one beam at lateral position (x_O, z_O) in the world as last
  // taken in (Acquire takes in the world — deformed tissue, arm, suture —
  // when it starts; Refresh does it on demand)
  BeamEvents Trace(const Eigen::Vector2d& lateral_O);
  // where the beam commanded to lateral (x_O, z_O) meets the zero-delay
  // plane: the commanded place itself, or with errors.scanner_geometry the
  // place the galvanometers' errors (oct.galvo) move it to
  Eigen::Vector2d TrueLateral(const Eigen::Vector2d& lateral_O) const;
  void Refresh();
  void set_threads(int n) { threads_ = n < 1 ? 0 : n; }  // 0: OctThreads()
  // without the tissue block (a calibration on the bare stage)
  void set_image_tissue(bool on) { image_tissue_ = on; }

 private:
  struct World;
  void TraceInto(const Eigen::Vector2d& lateral_O, BeamEvents* ev) const;
  Scenario s_;
  const Scene& scene_;
  const Tissue& tissue_;
  Pose X_WO_;
  SweepModel sweep_;
  SpectrumSynthesizer synth_;
  std::unique_ptr<World> world_;
  int threads_ = 0;
  std::uint64_t seed_ = 1;
  std::uint64_t scans_ = 0;
  bool fresh_ = false;
  bool image_tissue_ = true;
  const RawSums* delivered_ = nullptr;  // (during a sink call)
};

}  // namespace octsuture::sim
