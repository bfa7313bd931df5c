// Swept-source OCT in the core: the sweep's model, scan patterns, the
// scanner interface (docs/design.md §2), the A-scan processor that simulated and
// real spectra both go through, and the file formats (raw spectra, NRRD).
//
// Depth convention: the processed A-scan's bin m is the optical delay
// m · depth_pixel_m from the zero-delay plane y_O = 0 (single pass, in air
// units); a point at optical delay −z (on the far side of zero delay) folds
// onto bin z/depth_pixel_m — the complex-conjugate mirror.
#pragma once

#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "octsuture/scenario.h"
#include "octsuture/kinematics/se3.h"

namespace octsuture {

// The swept source as sampled by the digitizer.
// A sweep length whose FFT plans and runs fast: no prime factor above 7 (a
// large prime factor is planned for minutes)
bool FftFriendlyLength(int n);

struct SweepModel {
  int k_samples = 0;
  double depth_pixel_m = 0.0;     // π / (k_step · k_samples)
  double k_centre_rad_m = 0.0;    // 2π / λ_c
  double k_step_rad_m = 0.0;      // linear part of the sweep, per sample
  double nonlinearity = 0.0;      // see Scenario::Oct::Sweep
  double source_fwhm_k_rad_m = 0.0;  // Gaussian source, FWHM in k
  int adc_bits = 12;

  static SweepModel FromScenario(const Scenario::Oct& oct);
  int depth_bins() const { return k_samples / 2; }
  // the wavenumber of sample n (rad/m) and its linear-sweep counterpart
  double k(int n) const;
  double k_linear(int n) const { return k_centre_rad_m + (n - k_samples / 2) * k_step_rad_m; }
  // the source spectrum at sample n, 1 at its peak
  double Envelope(int n) const;
  bool linear() const { return nonlinearity == 0.0; }
  // theoretical axial resolution (FWHM of the A-scan's amplitude, in air) of
  // the Gaussian source alone: (2 ln 2 / π) λ² / Δλ
  double AxialResolution_m() const;
};

// Where the A-scans go, as lateral positions (x_O, z_O) of the beams, one
// B-scan (a line of A-scans) at a time.
struct ScanPattern {
  enum class Kind { kVolume, kBscan, kRegion };
  Kind kind = Kind::kVolume;
  int ascans = 0, bscans = 0;           // per B-scan; B-scans
  // volume/region: the rectangle [x0, x1] × [z0, z1] in O; bscan: a line
  // through (x0, z0) at angle_rad from x_O, length_m long (bscans = 1)
  double x0_m = 0.0, x1_m = 0.0, z0_m = 0.0, z1_m = 0.0;
  double angle_rad = 0.0, length_m = 0.0;

  static ScanPattern Volume(const Scenario::Oct& oct);
  static ScanPattern Bscan(double x_m, double z_m, double angle_rad, double length_m, int ascans);
  static ScanPattern Region(double x0_m, double x1_m, double z0_m, double z1_m, int ascans, int bscans);
  Eigen::Vector2d Lateral(int ascan, int bscan) const;  // (x_O, z_O) of one beam
  double LateralStep_m() const;                          // between A-scans
  double BscanStep_m() const;                            // between B-scans
  std::string Describe() const;
};

// One B-scan's raw spectra, A-scan-major: ascans × k_samples ADC counts.
// noise_only is null, or one flag per A-scan, non-zero where the scanner
// knows that A-scan's spectrum to hold no signal, the detector's and
// digitizer's noise alone (a simulated beam that met nothing); a digitizer
// cannot know it and passes null.  The flags only let the processor make
// those A-scans' noise floor at less cost (AscanProcessor).
using RawSink =
    std::function<void(int bscan, const std::uint16_t* spectra, int ascans, const std::uint8_t* noise_only)>;

// Exact sums, per sample, over the spectra of a B-scan: a scanner that makes
// its spectra (the simulated one, each as it is made, from the cache) can
// hand them over with the B-scan, sparing the processor a pass over every
// spectrum to sum them; the processor's numbers are the same either way.
struct RawSums {
  const std::uint32_t* all = nullptr;      // over every A-scan
  const std::uint32_t* flagged = nullptr;  // over the A-scans flagged noise-only (see RawSink)
};
// acc_i += x_i, i < n: one spectrum into per-sample sums
void AddSpectrum(const std::uint16_t* x, int n, std::uint32_t* acc);

// The one interface through which the core acquires OCT data; the
// simulated scanner (sim/) and the digitizer (hil/) implement it.
class OctScanner {
 public:
  virtual ~OctScanner() = default;
  virtual const SweepModel& sweep() const = 0;
  // acquires the pattern, delivering each B-scan's spectra as it is ready
  virtual void Acquire(const ScanPattern& pattern, const RawSink& sink) = 0;
  // while the sink has a B-scan: that B-scan's sums, or null (a digitizer has none)
  virtual const RawSums* DeliveredSums() const { return nullptr; }
};

// Passes a scanner's B-scans through while writing them to a raw spectra file.
class RawWriter;
class RecordingScanner : public OctScanner {
 public:
  RecordingScanner(OctScanner* inner, RawWriter* raw) : inner_(inner), raw_(raw) {}  // raw may be null
  const SweepModel& sweep() const override { return inner_->sweep(); }
  void Acquire(const ScanPattern& pattern, const RawSink& sink) override;
  const RawSums* DeliveredSums() const override { return inner_->DeliveredSums(); }

 private:
  OctScanner* inner_;
  RawWriter* raw_;
};

// The threads the OCT's spectral synthesis and A-scan processing use where
// they are not given one, and the needle segmentation's per-B-scan pass and
// outlier filters and the registration's starts (process-wide; `--threads`
// on the command line).
// Default: every core.  The results do not depend on it: each A-scan is
// computed alone, from its own index, and the segmentation and registration
// gather their threads' parts in order.
int OctThreads();
void SetOctThreads(int n);  // n < 1: every core

// Runs job(0) … job(threads − 1), job(0) on the calling thread, the rest on
// threads kept for it (or started for the call, where they are busy); an
// exception from any part is rethrown once every part has ended.
void RunOnThreads(int threads, const std::function<void(int)>& job);
// Items [0, count) in chunks handed out as threads come free (a thread
// slowed by the machine takes fewer): job(t, begin, end) on thread t.
void ParallelChunks(int threads, int count, int chunk, const std::function<void(int, int, int)>& job);

struct ProcessorConfig {
  bool subtract_bscan_mean = true;
  bool hann_window = true;
  double dispersion_a2 = 0.0;
  int crop_start = 0;
  int depth_samples = 0;
  double db_min = 55.0, db_max = 115.0;
  int threads = 0;  // 0: OctThreads()
  // A-scans flagged noise-only: their noise floor drawn from its statistics
  // rather than transformed (see AscanProcessor); false: every A-scan transformed
  bool noise_floor_shortcut = true;
  // and in 8-bit output, the depth bins whose drawn floor the scale cannot
  // show (bounded below its zero for every draw) set to 0 without drawing:
  // the same bytes (see AscanProcessor)
  bool noise_floor_zero_bins = true;
  static ProcessorConfig FromScenario(const Scenario::Oct& oct);
};

// Raw spectra → A-scans, one B-scan at a time (the way a digitizer delivers
// them): background subtraction, resampling to linear k (when the sweep is
// not linear), window, dispersion phase, FFT (FFTW, single precision),
// magnitude, dB, crop, 8-bit log scale.  Holds buffers for one B-scan only.
class AscanProcessor {
 public:
  AscanProcessor(const SweepModel& sweep, const ProcessorConfig& config);
  ~AscanProcessor();
  AscanProcessor(const AscanProcessor&) = delete;
  AscanProcessor& operator=(const AscanProcessor&) = delete;

  const ProcessorConfig& config() const { return config_; }
  // out: ascans × depth_samples, depth fastest.  noise_only (see RawSink):
  // with config().noise_floor_shortcut, on a linear sweep, with the B-scan
  // mean as background, and where a B-scan has at least kMinNoiseOnly of them, the flagged A-scans are not
  // transformed: each is the B-scan's common part (the transform, once, of
  // the flagged spectra's mean less the background) plus complex Gaussian
  // noise with the covariance across depth bins that the window and the
  // flagged spectra's own per-sample variance (over the first
  // kVarianceAscans of them, smoothed along the sweep) give (drawn in the depth
  // domain as white noise filtered by the transform of window × σ, which
  // is what transforming white noise of that σ makes).  Every A-scan not
  // flagged is computed as without the flags.  In 8-bit output, a bin whose
  // common part plus the largest noise the draws can give (the filter's norm
  // times the largest norm of any stretch of the draws' table) lies below the
  // power that maps to 1 is 0 for every draw: with noise_floor_zero_bins it
  // is set so without drawing, and an A-scan all of whose bins are is not
  // drawn at all.
  static constexpr int kMinNoiseOnly = 64;
  static constexpr int kVarianceAscans = 128;  // the flagged A-scans (the first) whose spectra give the noise's variance
  // sums (null, or the scanner's for these spectra, with the flagged sum
  // where noise_only is given) spare the background's pass over the spectra.
  void Process(const std::uint16_t* spectra, int ascans, std::uint8_t* out, const std::uint8_t* noise_only = nullptr,
               const RawSums* sums = nullptr);
  // the same in dB (10 log10 of the FFT's power), before the 8-bit scaling
  void ProcessDb(const std::uint16_t* spectra, int ascans, float* out_db, const std::uint8_t* noise_only = nullptr,
                 const RawSums* sums = nullptr);
  // A-scans whose noise floor was drawn rather than transformed, since construction
  long noise_floor_ascans() const { return noise_floor_ascans_; }
  // of their bins, those set to 0 by the bound without being drawn
  long noise_floor_zero_bins() const { return noise_floor_zero_bins_; }

 private:
  struct Impl;
  template <class Out>
  void Run(const std::uint16_t* spectra, int ascans, Out* out, const std::uint8_t* noise_only, const RawSums* sums);
  // the noise floor's model for this B-scan's flagged A-scans; false where it cannot be made
  bool PrepareNoiseFloor();
  SweepModel sweep_;
  ProcessorConfig config_;
  std::unique_ptr<Impl> impl_;
  long noise_floor_ascans_ = 0, noise_floor_zero_bins_ = 0;
};

// Leaves new elements uninitialised (every voxel is written by the
// processor; zero-filling a full volume first would cost a tenth of the scan).
template <class T>
struct DefaultInitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  DefaultInitAllocator() = default;
  template <class U>
  DefaultInitAllocator(const DefaultInitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using VoxelBuffer = std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>>;

// A processed volume in memory, 8-bit: depth fastest, then the A-scans of
// a B-scan, then the B-scans (index = (b · ascans + a) · depth + d).
struct Volume8 {
  int depth = 0, ascans = 0, bscans = 0;
  double depth_pixel_m = 0.0;
  ScanPattern pattern;
  Pose X_WO = Pose::Identity();  // the scanner pose written into the header
  VoxelBuffer voxels;
  std::uint8_t at(int d, int a, int b) const {
    return voxels[(static_cast<size_t>(b) * ascans + a) * depth + d];
  }
  // position in O of voxel (d, a, b) for the telecentric geometry (with
  // oct.optics.geometry: fan or errors.scanner_geometry the simulated beams
  // diverge from the pivot, from where the galvanometers put them, and a
  // voxel's true place is along its beam; the NRRD header uses this grid
  // either way)
  Eigen::Vector3d PointO(double d, double a, double b) const;
};

// Acquires and processes a pattern into memory.
Volume8 ScanVolume(OctScanner& scanner, const ScanPattern& pattern, const ProcessorConfig& config,
                   const Pose& X_WO, const std::function<void(int done, int total)>& progress = {});
// The same into *v, whose voxel storage is kept and reused where it is
// large enough (a procedure that scans one volume after another then takes
// its memory from the system once, not at every scan; the volume is the same).
void ScanVolumeInto(OctScanner& scanner, const ScanPattern& pattern, const ProcessorConfig& config, const Pose& X_WO,
                    Volume8* v, const std::function<void(int done, int total)>& progress = {});

// NRRD (uint8, raw, little endian): axes depth, A-scan, B-scan; space
// directions and origin in W in mm, from the volume's X_WO; opens in 3D
// Slicer, Fiji and napari.  The reader accepts what the writer writes.
void WriteNrrd(const std::string& path, const Volume8& v);
Volume8 ReadNrrd(const std::string& path);

// the planner's rigour for the A-scan transforms: FFTW_ESTIMATE, a plan
// that depends on the transform's size alone, so that results are the same
// on every machine (timed plans made pixels differ by one count)
unsigned FftwPlannerFlags();

// Raw spectra file: "OCTRAW01" (8 bytes), a little-endian uint32 header
// length, a JSON header (the SweepModel's fields, the pattern, ascans,
// bscans), then per B-scan a uint32 B-scan index and ascans × k_samples
// little-endian uint16 samples.  Documented in docs/raw_format.md.
class RawWriter {
 public:
  RawWriter(const std::string& path, const SweepModel& sweep, const ScanPattern& pattern);
  ~RawWriter();
  void Write(int bscan, const std::uint16_t* spectra, int ascans);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a raw file back as an OctScanner (the replay backend).
class RawReplayScanner : public OctScanner {
 public:
  explicit RawReplayScanner(const std::string& path);
  ~RawReplayScanner() override;
  const SweepModel& sweep() const override { return sweep_; }
  const ScanPattern& pattern() const { return pattern_; }
  // the pattern must be the recorded one
  void Acquire(const ScanPattern& pattern, const RawSink& sink) override;

 private:
  std::string path_;
  SweepModel sweep_;
  ScanPattern pattern_;
  std::uint64_t data_offset_ = 0;
};

// PNG of an 8-bit image (rows × cols, row-major), grey.
void WritePngGray(const std::string& path, const std::uint8_t* pixels, int rows, int cols);
// PNG of an RGB image (rows × cols × 3, row-major).
void WritePngRgb(const std::string& path, const std::uint8_t* rgb, int rows, int cols);
// One B-scan of a volume as an image (depth down, A-scans across).
std::vector<std::uint8_t> BscanImage(const Volume8& v, int bscan);
// Maximum-intensity projection along depth: bscans rows × ascans columns.
std::vector<std::uint8_t> DepthMip(const Volume8& v, int d0 = 0, int d1 = -1);

}  // namespace octsuture
