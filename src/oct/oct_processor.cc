#include <algorithm>
#include <atomic>
#include <bit>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <new>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <utility>

#include <fftw3.h>
#ifdef __linux__
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#endif

#include "octsuture/oct/oct.h"
#include "octsuture/clones.h"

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

namespace {

// Worker threads kept for RunOnThreads: a scan hands its threads work once
// per B-scan, and starting and joining threads each time cost as much as a
// tenth of a calibration.  One job at a time; a call made while the pool
// runs one (from a job, or from another thread) starts threads of its own.
class WorkerPool {
 public:
  ~WorkerPool() {
    {
      const std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

  // job(1) … job(threads − 1) on the workers, job(0) here; false (nothing
  // run) where the pool is taken.  A job's exception is rethrown here
  // once every part has ended.
  bool Run(int threads, const std::function<void(int)>& job) {
    std::unique_lock<std::mutex> taken(busy_, std::try_to_lock);
    if (!taken.owns_lock()) return false;
    {
      const std::lock_guard<std::mutex> lock(m_);
      while (static_cast<int>(workers_.size()) < threads - 1) {
        const int index = static_cast<int>(workers_.size()) + 1;
        workers_.emplace_back([this, index] { Work(index); });
      }
      job_ = &job, parts_ = threads, pending_ = threads - 1, error_ = nullptr, ++generation_;
    }
    wake_.notify_all();
    std::exception_ptr mine;
    try {
      job(0);
    } catch (...) {
      mine = std::current_exception();
    }
    std::unique_lock<std::mutex> lock(m_);
    done_.wait(lock, [this] { return pending_ == 0; });
    job_ = nullptr;
    const std::exception_ptr error = mine ? mine : error_;
    lock.unlock();
    if (error) std::rethrow_exception(error);
    return true;
  }

 private:
  void Work(int index) {
#ifdef __linux__
    // the normal policy whichever thread started the pool (threads inherit
    // theirs, and the tissue's factorisation runs at idle priority)
    sched_param normal{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
#endif
    std::uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(m_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      if (index >= parts_) continue;
      const std::function<void(int)>* job = job_;
      lock.unlock();
      std::exception_ptr error;
      try {
        (*job)(index);
      } catch (...) {
        error = std::current_exception();
      }
      lock.lock();
      if (error && !error_) error_ = error;
      if (--pending_ == 0) done_.notify_one();
    }
  }

  std::mutex busy_;  // held for the whole of a Run
  std::mutex m_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> workers_;
  const std::function<void(int)>* job_ = nullptr;
  int parts_ = 0, pending_ = 0;
  std::uint64_t generation_ = 0;
  std::exception_ptr error_;
  bool stop_ = false;
};

WorkerPool& Pool() {
  static WorkerPool pool;
  return pool;
}

}  // namespace

void RunOnThreads(int threads, const std::function<void(int)>& job) {
  if (threads <= 1) {
    job(0);
    return;
  }
  if (Pool().Run(threads, job)) return;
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

OCTSUTURE_CLONES void AddSpectrum(const std::uint16_t* x, int n, std::uint32_t* acc) {
  for (int i = 0; i < n; ++i) acc[i] += x[i];
}

namespace {

// log2 m for m in [1, 2), a least-squares quartic
inline float Log2Mantissa(float m) {
  return -2.50561465f + m * (4.04961687f + m * (-2.09940225f + m * (0.63551110f + m * -0.08001087f)));
}

// 10 log10(x) for x > 0, to 3e-4 dB, branch-free so that loops of it
// vectorise: x = 2^e · m, m in [1, 2), log2 m by Log2Mantissa
inline float FastDb(float x) {
  x = x > 1e-30f ? x : 1e-30f;
  std::uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const int e = static_cast<int>((bits >> 23) & 0xff) - 127;
  bits = (bits & 0x007fffffu) | 0x3f800000u;
  float m;
  std::memcpy(&m, &bits, 4);
  return 3.01029996f * (static_cast<float>(e) + Log2Mantissa(m));
}

// the 8-bit level of db on the scale (lo, scale): the nearest step
// (floor(x + 0.5) for x ≥ −256), clipped to 0 … 255
inline std::uint8_t Level8(float db, float lo, float scale) {
  int v = static_cast<int>((db - lo) * scale + 256.5f) - 256;
  v = v < 0 ? 0 : v;
  v = v > 255 ? 255 : v;
  return static_cast<std::uint8_t>(v);
}

// The per-sample kernels (OCTSUTURE_CLONES)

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

// for the A-scans whose noise's variance is taken from: sum_v += x, sum_sq += x²
OCTSUTURE_CLONES void AccumulateSquares(const std::uint16_t* x, int n, std::uint64_t* sum_v, std::uint64_t* sum_sq) {
  for (int i = 0; i < n; ++i) {
    const std::uint64_t v = x[i];
    sum_v[i] += v, sum_sq[i] += v * v;
  }
}

// out = common + Σ_j kernel_j · g[· + J − j] (split complex), the noise
// floor's depth bins from the white draws g
OCTSUTURE_CLONES void FilterNoise(const float* g_re, const float* g_im, const std::complex<float>* kernel, int half,
                                  const float* common_re, const float* common_im, int nd, float* out_re, float* out_im,
                                  float* interleaved) {
  for (int i = 0; i < nd; ++i) out_re[i] = common_re[i], out_im[i] = common_im[i];
  for (int j = -half; j <= half; ++j) {
    const float kr = kernel[j + half].real(), ki = kernel[j + half].imag();
    const float* gr = g_re + half - j;
    const float* gi = g_im + half - j;
    for (int i = 0; i < nd; ++i) {
      out_re[i] += kr * gr[i] - ki * gi[i];
      out_im[i] += kr * gi[i] + ki * gr[i];
    }
  }
  for (int i = 0; i < nd; ++i) interleaved[2 * i] = out_re[i], interleaved[2 * i + 1] = out_im[i];
}

// FilterNoise and PowerToU8 in one pass, a block of bins at a time held in
// the cache: the same sums in the same order, straight to 8 bits
OCTSUTURE_CLONES void FilterNoiseToU8(const float* g_re, const float* g_im, const std::complex<float>* kernel, int half,
                                      const float* common_re, const float* common_im, int nd, float lo, float scale,
                                      std::uint8_t* out) {
  constexpr int kBlock = 256;
  float re[kBlock], im[kBlock];
  for (int b0 = 0; b0 < nd; b0 += kBlock) {
    const int nb = std::min(kBlock, nd - b0);
    for (int i = 0; i < nb; ++i) re[i] = common_re[b0 + i], im[i] = common_im[b0 + i];
    for (int j = -half; j <= half; ++j) {
      const float kr = kernel[j + half].real(), ki = kernel[j + half].imag();
      const float* gr = g_re + b0 + half - j;
      const float* gi = g_im + b0 + half - j;
      for (int i = 0; i < nb; ++i) {
        re[i] += kr * gr[i] - ki * gi[i];
        im[i] += kr * gi[i] + ki * gr[i];
      }
    }
    for (int i = 0; i < nb; ++i) out[b0 + i] = Level8(FastDb(re[i] * re[i] + im[i] * im[i]), lo, scale);
  }
}

// out = x / √2 for both parts (the half-spectrum's complex bins from unit normals)
OCTSUTURE_CLONES void ScaleCopy(const float* re, const float* im, int cnt, float* out_re, float* out_im) {
  constexpr float kInvSqrt2 = 0.70710678118654752f;
  for (int i = 0; i < cnt; ++i) out_re[i] = kInvSqrt2 * re[i], out_im[i] = kInvSqrt2 * im[i];
}

std::uint64_t Mix(std::uint64_t x) {  // SplitMix64's finaliser
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// standard normal numbers for the noise floor, filled once from a fixed seed
const std::vector<float>& NoiseFloorNormals() {
  static const std::vector<float> table = [] {
    std::vector<float> t(1 << 20);
    std::uint64_t st = 0x6e6f697365ULL;
    auto uniform = [&] { return static_cast<double>((st = Mix(st)) >> 11) * (1.0 / 9007199254740992.0); };
    for (auto& g : t) {
      const double u1 = std::max(uniform(), 1e-300), u2 = uniform();
      g = static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2));
    }
    return t;
  }();
  return table;
}

OCTSUTURE_CLONES void PowerToU8(const float* spectrum, int nd, float lo, float scale, std::uint8_t* out) {
  for (int d = 0; d < nd; ++d) {
    const float re = spectrum[2 * d], im = spectrum[2 * d + 1];
    out[d] = Level8(FastDb(re * re + im * im), lo, scale);
  }
}

// The least power that maps to more than 0 on the 8-bit scale (lo, scale),
// with every positive float below it mapping to 0 (Level8 of FastDb, as the
// output is made): each exponent's largest value of FastDb bounded through
// its mantissas' largest logarithm (the operations are monotonic), then the first exponent not all 0 searched
// from its smallest mantissa. Cached: the scale is a scenario's.
float ZeroBelowPower(float lo, float scale) {
  static const float l2_max = [] {
    float mx = -INFINITY;
    for (std::uint32_t m = 0; m < (1u << 23); ++m) mx = std::max(mx, Log2Mantissa(std::bit_cast<float>(m | 0x3f800000u)));
    return mx;
  }();
  static std::mutex mutex;
  static std::vector<std::tuple<float, float, float>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  for (const auto& [l, sc, p] : cache)
    if (l == lo && sc == scale) return p;
  float p0 = 0.0f;
  for (int e = -126; e < 127; ++e) {
    // the exponent's largest value: 3.01·(e + the largest logarithm of a mantissa)
    // (the clamp at 1e-30 only raises powers below it, within the exponents passed over)
    const float top = 3.01029996f * (static_cast<float>(e) + l2_max);
    if (Level8(top, lo, scale) == 0) continue;
    const std::uint32_t first = static_cast<std::uint32_t>(e + 127) << 23;
    std::uint32_t b = first;
    while (b < first + (1u << 23) && Level8(FastDb(std::bit_cast<float>(b)), lo, scale) == 0) ++b;
    p0 = std::bit_cast<float>(b);
    break;
  }
  cache.emplace_back(lo, scale, p0);
  return p0;
}

// the largest sum of squares of any len consecutive numbers of the noise
// floor's table (cached for each len)
double LargestStretchSquares(int len) {
  static std::mutex mutex;
  static std::vector<double> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  if (static_cast<int>(cache.size()) <= len) cache.resize(len + 1, -1.0);
  if (cache[len] >= 0.0) return cache[len];
  const std::vector<float>& t = NoiseFloorNormals();
  double best = 0.0;
  for (size_t i = 0; i + len <= t.size(); ++i) {
    double sum = 0.0;
    for (int j = 0; j < len; ++j) sum += static_cast<double>(t[i + j]) * t[i + j];
    best = std::max(best, sum);
  }
  return cache[len] = best;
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
  // the noise floor of flagged A-scans (PrepareNoiseFloor), for the current B-scan
  fftwf_plan plan_model = nullptr;  // c2c forward, for the model's two transforms
  fftwf_complex* model_in = nullptr;
  fftwf_complex* model_out = nullptr;
  std::vector<std::uint32_t> flagged_sum;             // over every flagged A-scan
  std::vector<std::uint64_t> var_sum, var_sum_sq;     // over the first kVarianceAscans of them
  int flagged = 0, var_count = 0;
  std::vector<std::complex<float>> kernel;  // taps −J … J of the transform of window × σ, over √n
  int half = 0;                             // J
  std::vector<float> common_re, common_im;  // the flagged A-scans' common part, the kept bins
  // the kept bins that must be drawn in 8-bit output ([first, last) runs);
  // the others are 0 for every draw (noise_floor_zero_bins)
  std::vector<std::pair<int, int>> drawn_bins;
  int zero_bins = 0;
  struct Scratch {
    float* in = nullptr;
    fftwf_complex* cin = nullptr;
    fftwf_complex* out = nullptr;
    std::vector<float> lin;
    std::vector<float> g_re, g_im, o_re, o_im;  // the noise floor's draws and its bins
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
    if (plan_model) fftwf_destroy_plan(plan_model);
    fftwf_free(model_in);
    fftwf_free(model_out);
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
  if (config_.noise_floor_shortcut && sweep.linear()) {
    I.model_in = fftwf_alloc_complex(I.n);
    I.model_out = fftwf_alloc_complex(I.n);
    I.plan_model = fftwf_plan_dft_1d(I.n, I.model_in, I.model_out, FFTW_FORWARD, FftwPlannerFlags());
    I.flagged_sum.resize(I.n);
    I.var_sum.resize(I.n);
    I.var_sum_sq.resize(I.n);
  }
}

bool AscanProcessor::PrepareNoiseFloor() {
  Impl& I = *impl_;
  const int n = I.n, ne = I.flagged;
  if (!I.plan_model || ne < kMinNoiseOnly) return false;
  if (static_cast<size_t>(n) + 2 > NoiseFloorNormals().size()) return false;  // (a sweep longer than the table)
  // per sample: the flagged spectra's mean and variance (the variance
  // smoothed over 65 samples: the noise's σ varies with the source's
  // spectrum, over hundreds; unsmoothed, its estimate's own scatter would
  // spread the filter over every tap)
  std::vector<double> mean(n), var(n);
  const int nv = I.var_count;
  for (int i = 0; i < n; ++i) {
    mean[i] = static_cast<double>(I.flagged_sum[i]) / ne;
    const double mv = static_cast<double>(I.var_sum[i]) / nv;
    var[i] = std::max(0.0, (static_cast<double>(I.var_sum_sq[i]) - nv * mv * mv) / (nv - 1));
  }
  std::vector<double> prefix(n + 1, 0.0);
  for (int i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + var[i];
  constexpr int kSmooth = 32;
  // each flagged A-scan less the flagged mean: the variance times (1 − 1/ne)
  const double keep = 1.0 - 1.0 / ne;
  auto sample_factor = [&](int i) {  // window and dispersion at sample i
    std::complex<float> c(I.window[i], 0.0f);
    if (!I.dispersion.empty()) c *= I.dispersion[i];
    return c;
  };
  for (int i = 0; i < n; ++i) {
    const int lo = std::max(0, i - kSmooth), hi = std::min(n, i + kSmooth + 1);
    const double sigma = std::sqrt(keep * (prefix[hi] - prefix[lo]) / (hi - lo));
    const std::complex<float> c = sample_factor(i) * static_cast<float>(sigma);
    I.model_in[i][0] = c.real(), I.model_in[i][1] = c.imag();
  }
  fftwf_execute_dft(I.plan_model, I.model_in, I.model_out);
  double total = 0.0;
  for (int j = 0; j < n; ++j) total += std::norm(std::complex<double>(I.model_out[j][0], I.model_out[j][1]));
  if (!(total > 0.0)) return false;
  constexpr int kMaxHalf = 16;
  auto tap = [&](int j) {
    const int q = (j % n + n) % n;
    return std::complex<double>(I.model_out[q][0], I.model_out[q][1]);
  };
  double kept = std::norm(tap(0));
  int half = 0;
  while (kept < (1.0 - 1e-4) * total && half < kMaxHalf) ++half, kept += std::norm(tap(half)) + std::norm(tap(-half));
  if (kept < (1.0 - 1e-4) * total) return false;  // (a dispersion chirp spreads it)
  const int depth = config_.depth_samples, c0 = config_.crop_start;
  if (c0 + depth - 1 + half >= n) return false;
  I.half = half;
  I.kernel.resize(2 * half + 1);
  const double inv_sqrt_n = 1.0 / std::sqrt(static_cast<double>(n));
  for (int j = -half; j <= half; ++j) I.kernel[j + half] = std::complex<float>(tap(j) * inv_sqrt_n);
  // the common part: the transform of (flagged mean − background) · window
  for (int i = 0; i < n; ++i) {
    const std::complex<float> c = sample_factor(i) * static_cast<float>(mean[i] - I.background[i]);
    I.model_in[i][0] = c.real(), I.model_in[i][1] = c.imag();
  }
  fftwf_execute_dft(I.plan_model, I.model_in, I.model_out);
  I.common_re.resize(depth), I.common_im.resize(depth);
  for (int d = 0; d < depth; ++d) I.common_re[d] = I.model_out[c0 + d][0], I.common_im[d] = I.model_out[c0 + d][1];
  // The bins that cannot show: bin d's draws are g_d … g_{d+2J}, each part
  // a table number over √2 (where the stretch lies within the half-spectrum's
  // bins 1 … n/2 − 1; the rest mirrored, always drawn), so the noise's norm
  // is at most |kernel| · √(the table's largest stretch of squares)
  // (Cauchy–Schwarz), and the bin's at most |common| more; 0.1 % spare for
  // the sums' rounding
  I.drawn_bins.clear();
  I.zero_bins = 0;
  if (config_.noise_floor_zero_bins) {
    const float lo = static_cast<float>(config_.db_min), scale = static_cast<float>(255.0 / (config_.db_max - config_.db_min));
    const double p0 = ZeroBelowPower(lo, scale);
    double k2 = 0.0;
    for (const std::complex<float>& k : I.kernel) k2 += std::norm(std::complex<double>(k));
    const double noise = std::sqrt(k2 * LargestStretchSquares(2 * half + 1));
    const int first_plain = std::max(0, 1 - (c0 - half)), end_plain = n / 2 - (c0 - half) - 2 * half;  // d's stretch within 1 … n/2 − 1
    for (int d = 0; d < depth; ++d) {
      const double bound = (std::abs(std::complex<double>(I.common_re[d], I.common_im[d])) + noise) * 1.001;
      const bool zero = d >= first_plain && d < end_plain && bound * bound < p0;
      if (zero) {
        ++I.zero_bins;
      } else if (!I.drawn_bins.empty() && I.drawn_bins.back().second == d) {
        ++I.drawn_bins.back().second;
      } else {
        I.drawn_bins.emplace_back(d, d + 1);
      }
    }
  } else {
    I.drawn_bins.emplace_back(0, depth);
  }
  return true;
}

AscanProcessor::~AscanProcessor() = default;

template <class Out>
void AscanProcessor::Run(const std::uint16_t* spectra, int ascans, Out* out, const std::uint8_t* noise_only,
                         const RawSums* sums) {
  Impl& I = *impl_;
  const int n = I.n;
  // the flagged A-scans' statistics are gathered in the background's pass
  I.flagged = I.plan_model && noise_only && config_.subtract_bscan_mean
                  ? static_cast<int>(std::count_if(noise_only, noise_only + ascans, [](std::uint8_t f) { return f != 0; }))
                  : 0;
  const bool gather = I.flagged >= kMinNoiseOnly;
  if (gather) {
    std::fill(I.flagged_sum.begin(), I.flagged_sum.end(), 0);
    std::fill(I.var_sum.begin(), I.var_sum.end(), 0);
    std::fill(I.var_sum_sq.begin(), I.var_sum_sq.end(), 0);
    I.var_count = std::min(I.flagged, kVarianceAscans);
  }
  // background: the B-scan's mean spectrum (the reference arm's DC and
  // anything common to every A-scan), or the ADC's mid-scale
  const int threads = std::min(config_.threads, std::max(ascans, 1));
  if (config_.subtract_bscan_mean) {
    // exact integer sums (up to 65,537 A-scans of 16-bit samples), each thread a stretch of the sweep
    if (ascans > 65537) throw std::invalid_argument("A-scan processor: more than 65,537 A-scans in one B-scan");
    // the scanner's own sums where it gives them (the same integers): then
    // only the variance's flagged A-scans are read here
    const bool given = sums && sums->all && (!gather || sums->flagged);
    RunOnThreads(threads, [&](int t) {
      const int i0 = n * t / threads, i1 = n * (t + 1) / threads;
      if (given) {
        if (gather) {
          std::copy(sums->flagged + i0, sums->flagged + i1, I.flagged_sum.begin() + i0);
          for (int a = 0, seen = 0; a < ascans && seen < I.var_count; ++a)
            if (noise_only[a]) {
              const std::uint16_t* x = spectra + static_cast<size_t>(a) * n + i0;
              AccumulateSquares(x, i1 - i0, I.var_sum.data() + i0, I.var_sum_sq.data() + i0);
              ++seen;
            }
        }
        for (int i = i0; i < i1; ++i) I.background[i] = static_cast<float>(static_cast<double>(sums->all[i]) / ascans);
        return;
      }
      std::vector<std::uint32_t> acc(i1 - i0, 0);
      int seen = 0;  // flagged A-scans so far
      for (int a = 0; a < ascans; ++a) {
        const std::uint16_t* x = spectra + static_cast<size_t>(a) * n + i0;
        // (a flagged A-scan into the flagged sum alone, the others into acc:
        // the B-scan's sum is the two together, exact integers)
        if (gather && noise_only[a]) {
          AddSpectrum(x, i1 - i0, I.flagged_sum.data() + i0);
          if (seen++ < I.var_count) AccumulateSquares(x, i1 - i0, I.var_sum.data() + i0, I.var_sum_sq.data() + i0);
        } else {
          AddSpectrum(x, i1 - i0, acc.data());
        }
      }
      for (int i = i0; i < i1; ++i) {
        const std::uint32_t total = acc[i - i0] + (gather ? I.flagged_sum[i] : 0u);
        I.background[i] = static_cast<float>(static_cast<double>(total) / ascans);
      }
    });
  } else {
    std::fill(I.background.begin(), I.background.end(), static_cast<float>(1 << (sweep_.adc_bits - 1)));
  }
  const int depth = config_.depth_samples, c0 = config_.crop_start;
  const float db0 = static_cast<float>(config_.db_min), per_db = static_cast<float>(255.0 / (config_.db_max - config_.db_min));
  const bool floor = gather && PrepareNoiseFloor();
  if (floor) noise_floor_ascans_ += I.flagged;
  if (floor && !std::is_same_v<Out, float>) noise_floor_zero_bins_ += static_cast<long>(I.flagged) * I.zero_bins;
  const std::vector<float>& normals = NoiseFloorNormals();
  auto work = [&](int t, int a0, int a1) {
    Impl::Scratch& s = I.scratch[t];
    for (int a = a0; a < a1; ++a) {
      const std::uint16_t* raw = spectra + static_cast<size_t>(a) * n;
      if (floor && noise_only[a]) {
        Out* o = out + static_cast<size_t>(a) * depth;
        if constexpr (!std::is_same_v<Out, float>) {
          if (I.drawn_bins.empty()) {  // (no bin can show)
            std::memset(o, 0, static_cast<size_t>(depth));
            continue;
          }
        }
        // white unit draws for the bins c0 − J … c0 + depth − 1 + J: bin m
        // from the half-spectrum's bin |m| (conjugated for m < 0, and past
        // n/2 as the transform of a real sequence is), from a stretch of
        // the table chosen by the spectrum's own samples and its index
        std::uint64_t h = Mix(static_cast<std::uint64_t>(a));
        for (int i = 0; i + 3 < std::min(n, 64); i += 4)
          h = Mix(h ^ (static_cast<std::uint64_t>(raw[i]) | static_cast<std::uint64_t>(raw[i + 1]) << 16 |
                       static_cast<std::uint64_t>(raw[i + 2]) << 32 | static_cast<std::uint64_t>(raw[i + 3]) << 48));
        const int half = I.half, len = depth + 2 * half;
        constexpr float kInvSqrt2 = 0.70710678118654752f;
        // two stretches of the table, the real and the imaginary parts of the
        // half-spectrum's bins 0 … n/2 (bins 0 and n/2 real)
        const size_t span = normals.size() - static_cast<size_t>(n / 2) - 1;
        const float* g_re = normals.data() + h % span;
        const float* g_im = normals.data() + Mix(h) % span;
        s.g_re.resize(len), s.g_im.resize(len), s.o_re.resize(depth), s.o_im.resize(depth);
        const int lo = c0 - half;
        // bins 1 … n/2 − 1 as they are, then those past either end from their mirror
        const int i0 = std::max(0, 1 - lo), i1 = std::min(len, n / 2 - lo);
        ScaleCopy(g_re + lo + i0, g_im + lo + i0, i1 - i0, s.g_re.data() + i0, s.g_im.data() + i0);
        for (int i = 0; i < len; ++i) {
          if (i == i0) i = std::max(i, i1);
          if (i >= len) break;
          int m = lo + i;
          float sign = 1.0f;
          if (m < 0) m = -m, sign = -1.0f;
          if (m > n / 2) m = n - m, sign = -sign;
          if (m == 0 || m == n / 2) {
            s.g_re[i] = g_re[m], s.g_im[i] = 0.0f;
          } else {
            s.g_re[i] = kInvSqrt2 * g_re[m], s.g_im[i] = sign * kInvSqrt2 * g_im[m];
          }
        }
        if constexpr (std::is_same_v<Out, float>) {
          FilterNoise(s.g_re.data(), s.g_im.data(), I.kernel.data(), half, I.common_re.data(), I.common_im.data(), depth, s.o_re.data(),
                      s.o_im.data(), &s.out[c0][0]);
          PowerToDb(&s.out[c0][0], depth, o);
        } else {
          // the bins that can show, each as the whole A-scan's would be; the rest 0
          if (I.zero_bins > 0) std::memset(o, 0, static_cast<size_t>(depth));
          for (const auto& [d0, d1] : I.drawn_bins)
            FilterNoiseToU8(s.g_re.data() + d0, s.g_im.data() + d0, I.kernel.data(), half, I.common_re.data() + d0,
                            I.common_im.data() + d0, d1 - d0, db0, per_db, o + d0);
        }
        continue;
      }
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

void AscanProcessor::Process(const std::uint16_t* spectra, int ascans, std::uint8_t* out, const std::uint8_t* noise_only,
                             const RawSums* sums) {
  Run(spectra, ascans, out, noise_only, sums);
}
void AscanProcessor::ProcessDb(const std::uint16_t* spectra, int ascans, float* out_db, const std::uint8_t* noise_only,
                               const RawSums* sums) {
  Run(spectra, ascans, out_db, noise_only, sums);
}

Volume8 ScanVolume(OctScanner& scanner, const ScanPattern& pattern, const ProcessorConfig& config, const Pose& X_WO,
                   const std::function<void(int, int)>& progress) {
  Volume8 v;
  ScanVolumeInto(scanner, pattern, config, X_WO, &v, progress);
  return v;
}

void ScanVolumeInto(OctScanner& scanner, const ScanPattern& pattern, const ProcessorConfig& config, const Pose& X_WO,
                    Volume8* out, const std::function<void(int, int)>& progress) {
  Volume8& v = *out;
  v.depth = config.depth_samples;
  v.ascans = pattern.ascans;
  v.bscans = pattern.bscans;
  v.depth_pixel_m = scanner.sweep().depth_pixel_m;
  v.pattern = pattern;
  v.X_WO = X_WO;
  const size_t size = static_cast<size_t>(v.depth) * v.ascans * v.bscans;
  // The storage is kept from scan to scan, so that its pages, once touched,
  // are not faulted in and zeroed again. New storage has room for a volume a
  // quarter larger and at least twice the storage before (the pages beyond
  // the volume are not touched, so not resident); storage is given back
  // where it is more than twice the volume's and more than 512 MB larger (a
  // whole volume's before a run of regions: the calibration's regions,
  // 80-430 MB in a default trial, share one).
  constexpr size_t kGiveBack = size_t{512} << 20;
  const size_t capacity = v.voxels.capacity();
  const bool give_back = capacity / 2 > size && capacity - size > kGiveBack;
  const bool fresh = capacity < size || give_back;
  if (fresh) {
    const size_t room = give_back ? size + size / 4 : std::max(size + size / 4, 2 * capacity);
    v.voxels = VoxelBuffer();  // (nothing copied into the new storage)
    try {
      try {
        v.voxels.reserve(room);
      } catch (const std::bad_alloc&) {
        v.voxels.reserve(size);  // without the room to spare
      }
    } catch (const std::bad_alloc&) {
      std::ostringstream e;
      e << "scan: the " << pattern.Describe() << " (" << v.depth << " × " << v.ascans << " × " << v.bscans << " voxels, "
        << std::fixed << std::setprecision(2) << static_cast<double>(size) / 1e9
        << " GB) does not fit in the memory this process may use";
      throw std::runtime_error(e.str());
    }
  }
  v.voxels.resize(size);  // every voxel is written below
#ifdef __linux__
  // a volume is hundreds of MB touched once: huge pages spare most of the page faults
  if (fresh) {
    const std::uintptr_t b = reinterpret_cast<std::uintptr_t>(v.voxels.data()), e = b + v.voxels.capacity();
    const std::uintptr_t huge = 2u << 20, b2 = (b + huge - 1) & ~(huge - 1), e2 = e & ~(huge - 1);
    if (e2 > b2) madvise(reinterpret_cast<void*>(b2), e2 - b2, MADV_HUGEPAGE);
  }
#endif
  AscanProcessor proc(scanner.sweep(), config);
  int done = 0;
  scanner.Acquire(pattern, [&](int b, const std::uint16_t* spectra, int ascans, const std::uint8_t* noise_only) {
    if (b < 0 || b >= v.bscans || ascans != v.ascans)
      throw std::runtime_error("scan: the scanner delivered B-scan " + std::to_string(b) + " with " +
                               std::to_string(ascans) + " A-scans; the pattern has " + std::to_string(v.bscans) +
                               " B-scans of " + std::to_string(v.ascans));
    proc.Process(spectra, ascans, v.voxels.data() + static_cast<size_t>(b) * v.ascans * v.depth, noise_only,
                 scanner.DeliveredSums());
    if (progress) progress(done + 1, v.bscans);
    ++done;
  });
  if (done != v.bscans)
    throw std::runtime_error("scan: the scanner delivered " + std::to_string(done) + " of the pattern's " +
                             std::to_string(v.bscans) + " B-scans");
}

}  // namespace octsuture
