#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>
#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fftw3.h>
#ifdef __linux__
#include <sys/mman.h>
#endif

#include "octsuture/oct/oct.h"

namespace octsuture {

bool FftFriendlyLength(int n) {
  if (n < 1) return false;
  for (int f : {2, 3, 5, 7})
    while (n % f == 0) n /= f;
  return n == 1;
}

SweepModel SweepModel::FromScenario(const Scenario::Oct& oct) {
  SweepModel m;
  m.k_samples = oct.sweep.k_samples;
  m.depth_pixel_m = oct.field_of_view_m.y() / oct.samples.y();
  m.k_centre_rad_m = 2.0 * std::numbers::pi / oct.sweep.centre_wavelength_m;
  m.k_step_rad_m = std::numbers::pi / (m.depth_pixel_m * m.k_samples);
  m.nonlinearity = oct.sweep.nonlinearity;
  const double lc = oct.sweep.centre_wavelength_m;
  m.source_fwhm_k_rad_m = 2.0 * std::numbers::pi * oct.sweep.source_fwhm_m / (lc * lc);
  m.adc_bits = oct.sweep.adc_bits;
  return m;
}

double SweepModel::k(int n) const {
  const double half = 0.5 * k_samples;
  const double u = (n - half) / half;
  return k_linear(n) + nonlinearity * (k_step_rad_m * k_samples) * (u * u - 1.0 / 3.0);
}

double SweepModel::Envelope(int n) const {
  const double dk = k(n) - k_centre_rad_m;
  return std::exp(-4.0 * std::numbers::ln2 * dk * dk / (source_fwhm_k_rad_m * source_fwhm_k_rad_m));
}

double SweepModel::AxialResolution_m() const { return 4.0 * std::numbers::ln2 / source_fwhm_k_rad_m; }

// FFTW_ESTIMATE: the plan is a pure function of the transform's size, so
// the same spectra give the same pixels on every machine and under any load
// (timed plans, and wisdom saved from them, pick among algorithms whose
// roundings differ in the last bit, which can move a pixel by one count)
unsigned FftwPlannerFlags() { return FFTW_ESTIMATE; }

namespace {
std::atomic<int> g_oct_threads{0};
}  // namespace

int OctThreads() {
  const int n = g_oct_threads.load();
  return n >= 1 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void SetOctThreads(int n) { g_oct_threads.store(n < 1 ? 0 : n); }

void RunOnThreads(int threads, const std::function<void(int)>& job) {
  if (threads <= 1) {
    job(0);
    return;
  }
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(job, t);
  job(0);
  for (auto& th : pool) th.join();
}

void ParallelChunks(int threads, int count, int chunk, const std::function<void(int, int, int)>& job) {
  chunk = std::max(chunk, 1);
  if (threads <= 1 || count <= chunk) {
    if (count > 0) job(0, 0, count);
    return;
  }
  std::atomic<int> next{0};
  RunOnThreads(threads, [&](int t) {
    for (int b; (b = next.fetch_add(chunk)) < count;) job(t, b, std::min(b + chunk, count));
  });
}

ProcessorConfig ProcessorConfig::FromScenario(const Scenario::Oct& oct) {
  ProcessorConfig c;
  c.subtract_bscan_mean = oct.processing.background == "bscan_mean";
  c.hann_window = oct.processing.window == "hann";
  c.dispersion_a2 = oct.processing.dispersion_a2;
  c.crop_start = oct.processing.crop_start;
  c.depth_samples = oct.samples.y();
  c.db_min = oct.processing.db_min;
  c.db_max = oct.processing.db_max;
  return c;
}

namespace {

// 10 log10(x) for x > 0, to 3e-4 dB, branch-free so that loops of it
// vectorise: x = 2^e · m, m in [1, 2), log2 m by a least-squares quartic
inline float FastDb(float x) {
  x = x > 1e-30f ? x : 1e-30f;
  std::uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const int e = static_cast<int>((bits >> 23) & 0xff) - 127;
  bits = (bits & 0x007fffffu) | 0x3f800000u;
  float m;
  std::memcpy(&m, &bits, 4);
  const float l2 = -2.50561465f + m * (4.04961687f + m * (-2.09940225f + m * (0.63551110f + m * -0.08001087f)));
  return 3.01029996f * (static_cast<float>(e) + l2);
}

// The per-sample kernels, compiled for AVX2 and for the baseline and picked
// at load time by the CPU (GCC's function multi-versioning).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define OCTSUTURE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define OCTSUTURE_CLONES
#endif

OCTSUTURE_CLONES void AccumulateU16(const std::uint16_t* x, int n, std::uint32_t* acc) {
  for (int i = 0; i < n; ++i) acc[i] += x[i];
}

OCTSUTURE_CLONES void SubtractAndWindow(const std::uint16_t* raw, const float* bg, const float* window, float* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = (static_cast<float>(raw[i]) - bg[i]) * window[i];
}

OCTSUTURE_CLONES void Subtract(const std::uint16_t* raw, const float* bg, float* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = static_cast<float>(raw[i]) - bg[i];
}

OCTSUTURE_CLONES void PowerToDb(const float* spectrum, int nd, float* out) {
  for (int d = 0; d < nd; ++d) {
    const float re = spectrum[2 * d], im = spectrum[2 * d + 1];
    out[d] = FastDb(re * re + im * im);
  }
}

OCTSUTURE_CLONES void PowerToU8(const float* spectrum, int nd, float lo, float scale, std::uint8_t* out) {
  for (int d = 0; d < nd; ++d) {
    const float re = spectrum[2 * d], im = spectrum[2 * d + 1];
    int v = static_cast<int>((FastDb(re * re + im * im) - lo) * scale + 256.5f) - 256;  // floor(x + 0.5) for x ≥ −256
    v = v < 0 ? 0 : v;
    v = v > 255 ? 255 : v;
    out[d] = static_cast<std::uint8_t>(v);
  }
}

}  // namespace

struct AscanProcessor::Impl {
  int n = 0, bins = 0;
  std::vector<float> window;        // per sample, after resampling
  std::vector<float> background;    // per sample
  // resampling to linear k: for each output sample, the source index and weight
  std::vector<int> src;
  std::vector<float> w1;
  std::vector<std::complex<float>> dispersion;  // per sample (when a2 ≠ 0)
  fftwf_plan plan_r2c = nullptr, plan_c2c = nullptr;
  struct Scratch {
    float* in = nullptr;
    fftwf_complex* cin = nullptr;
    fftwf_complex* out = nullptr;
    std::vector<float> lin;
  };
  std::vector<Scratch> scratch;
  ~Impl() {
    for (auto& s : scratch) {
      fftwf_free(s.in);
      fftwf_free(s.cin);
      fftwf_free(s.out);
    }
    if (plan_r2c) fftwf_destroy_plan(plan_r2c);
    if (plan_c2c) fftwf_destroy_plan(plan_c2c);
  }
};

AscanProcessor::AscanProcessor(const SweepModel& sweep, const ProcessorConfig& config)
    : sweep_(sweep), config_(config), impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.n = sweep.k_samples;
  I.bins = I.n / 2;
  if (I.n < 16) throw std::invalid_argument("A-scan processor: k_samples must be at least 16");
  if (config_.depth_samples <= 0 || config_.crop_start < 0 || config_.crop_start + config_.depth_samples > I.bins + 1)
    throw std::invalid_argument("A-scan processor: crop_start + depth_samples must lie within the " +
                                std::to_string(I.bins) + " positive depth bins");
  if (config_.threads < 1) config_.threads = OctThreads();
  I.window.assign(I.n, 1.0f);
  if (config_.hann_window)
    for (int i = 0; i < I.n; ++i)
      I.window[i] = static_cast<float>(0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * (i + 0.5) / I.n));
  if (!sweep.linear()) {
    // sample i of the linear grid lies between measured samples src, src+1
    I.src.resize(I.n);
    I.w1.resize(I.n);
    int j = 0;
    for (int i = 0; i < I.n; ++i) {
      const double k = sweep.k_linear(i);
      while (j + 2 < I.n && sweep.k(j + 1) < k) ++j;
      const double k0 = sweep.k(j), k1 = sweep.k(j + 1);
      I.src[i] = j;
      I.w1[i] = static_cast<float>(std::clamp((k - k0) / (k1 - k0), -1.0, 2.0));
    }
  }
  if (config_.dispersion_a2 != 0.0) {
    I.dispersion.resize(I.n);
    for (int i = 0; i < I.n; ++i) {
      const double u = (i - 0.5 * I.n) / (0.5 * I.n);
      I.dispersion[i] = std::polar(1.0f, static_cast<float>(-config_.dispersion_a2 * u * u));
    }
  }
  I.scratch.resize(config_.threads);
  for (auto& s : I.scratch) {
    s.in = fftwf_alloc_real(I.n);
    s.cin = fftwf_alloc_complex(I.n);
    s.out = fftwf_alloc_complex(I.n);
    s.lin.resize(I.n);
  }
  // FFTW's planner is not thread-safe: plan once here, execute with new arrays
  I.plan_r2c = fftwf_plan_dft_r2c_1d(I.n, I.scratch[0].in, I.scratch[0].out, FftwPlannerFlags());
  if (!I.dispersion.empty())
    I.plan_c2c = fftwf_plan_dft_1d(I.n, I.scratch[0].cin, I.scratch[0].out, FFTW_FORWARD, FftwPlannerFlags());
  I.background.assign(I.n, 0.0f);
}

AscanProcessor::~AscanProcessor() = default;

template <class Out>
void AscanProcessor::Run(const std::uint16_t* spectra, int ascans, Out* out) {
  Impl& I = *impl_;
  const int n = I.n;
  // background: the B-scan's mean spectrum (the reference arm's DC and
  // anything common to every A-scan), or the ADC's mid-scale
  const int threads = std::min(config_.threads, std::max(ascans, 1));
  if (config_.subtract_bscan_mean) {
    // exact integer sums (up to 65,537 A-scans of 16-bit samples), each thread a stretch of the sweep
    if (ascans > 65537) throw std::invalid_argument("A-scan processor: more than 65,537 A-scans in one B-scan");
    RunOnThreads(threads, [&](int t) {
      const int i0 = n * t / threads, i1 = n * (t + 1) / threads;
      std::vector<std::uint32_t> acc(i1 - i0, 0);
      for (int a = 0; a < ascans; ++a) AccumulateU16(spectra + static_cast<size_t>(a) * n + i0, i1 - i0, acc.data());
      for (int i = i0; i < i1; ++i) I.background[i] = static_cast<float>(static_cast<double>(acc[i - i0]) / ascans);
    });
  } else {
    std::fill(I.background.begin(), I.background.end(), static_cast<float>(1 << (sweep_.adc_bits - 1)));
  }
  const int depth = config_.depth_samples, c0 = config_.crop_start;
  const float db0 = static_cast<float>(config_.db_min), per_db = static_cast<float>(255.0 / (config_.db_max - config_.db_min));
  auto work = [&](int t, int a0, int a1) {
    Impl::Scratch& s = I.scratch[t];
    for (int a = a0; a < a1; ++a) {
      const std::uint16_t* raw = spectra + static_cast<size_t>(a) * n;
      if (I.src.empty()) {
        SubtractAndWindow(raw, I.background.data(), I.window.data(), s.in, n);
      } else {
        float* x = s.lin.data();
        Subtract(raw, I.background.data(), x, n);
        for (int i = 0; i < n; ++i) {
          const int j = I.src[i];
          s.in[i] = (x[j] + I.w1[i] * (x[j + 1] - x[j])) * I.window[i];
        }
      }
      if (I.dispersion.empty()) {
        fftwf_execute_dft_r2c(I.plan_r2c, s.in, s.out);
      } else {
        for (int i = 0; i < n; ++i) {
          const std::complex<float> c = I.dispersion[i] * s.in[i];
          s.cin[i][0] = c.real();
          s.cin[i][1] = c.imag();
        }
        fftwf_execute_dft(I.plan_c2c, s.cin, s.out);
      }
      Out* o = out + static_cast<size_t>(a) * depth;
      const float* spectrum = &s.out[c0][0];
      if constexpr (std::is_same_v<Out, float>) {
        PowerToDb(spectrum, depth, o);
      } else {
        PowerToU8(spectrum, depth, db0, per_db, o);
      }
    }
  };
  ParallelChunks(threads, ascans, 16, work);
}

void AscanProcessor::Process(const std::uint16_t* spectra, int ascans, std::uint8_t* out) { Run(spectra, ascans, out); }
void AscanProcessor::ProcessDb(const std::uint16_t* spectra, int ascans, float* out_db) { Run(spectra, ascans, out_db); }

Volume8 ScanVolume(OctScanner& scanner, const ScanPattern& pattern, const ProcessorConfig& config, const Pose& X_WO,
                   const std::function<void(int, int)>& progress) {
  Volume8 v;
  v.depth = config.depth_samples;
  v.ascans = pattern.ascans;
  v.bscans = pattern.bscans;
  v.depth_pixel_m = scanner.sweep().depth_pixel_m;
  v.pattern = pattern;
  v.X_WO = X_WO;
  v.voxels.resize(static_cast<size_t>(v.depth) * v.ascans * v.bscans);  // every voxel is written below
#ifdef __linux__
  // a volume is hundreds of MB touched once: huge pages spare most of the page faults
  {
    const std::uintptr_t b = reinterpret_cast<std::uintptr_t>(v.voxels.data()), e = b + v.voxels.size();
    const std::uintptr_t huge = 2u << 20, b2 = (b + huge - 1) & ~(huge - 1), e2 = e & ~(huge - 1);
    if (e2 > b2) madvise(reinterpret_cast<void*>(b2), e2 - b2, MADV_HUGEPAGE);
  }
#endif
  AscanProcessor proc(scanner.sweep(), config);
  int done = 0;
  scanner.Acquire(pattern, [&](int b, const std::uint16_t* spectra, int ascans) {
    if (b < 0 || b >= v.bscans || ascans != v.ascans)
      throw std::runtime_error("scan: the scanner delivered B-scan " + std::to_string(b) + " with " +
                               std::to_string(ascans) + " A-scans; the pattern has " + std::to_string(v.bscans) +
                               " B-scans of " + std::to_string(v.ascans));
    proc.Process(spectra, ascans, v.voxels.data() + static_cast<size_t>(b) * v.ascans * v.depth);
    if (progress) progress(done + 1, v.bscans);
    ++done;
  });
  if (done != v.bscans)
    throw std::runtime_error("scan: the scanner delivered " + std::to_string(done) + " of the pattern's " +
                             std::to_string(v.bscans) + " B-scans");
  return v;
}

}  // namespace octsuture
