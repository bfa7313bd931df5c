#include "sim/oct_sim.h"

#include "octsuture/clones.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include <fftw3.h>
#include <mujoco/mujoco.h>

namespace octsuture::sim {

// a geom type of the tracer's own beside MuJoCo's: the needle's taper point
constexpr int kConeGeom = -1;
namespace {

std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// a long sequence of standard normal numbers and a table of circular complex Gaussian
// numbers (E|c|² = 1), filled once from a fixed seed
constexpr int kTable = 1 << 12;  // small enough to stay in cache: these lookups are per bin and per sample
struct Tables {
  std::vector<float> long_normal;
  std::vector<std::complex<float>> speckle;
  Tables() : long_normal(1 << 20), speckle(kTable) {
    std::uint64_t s = 12345;
    auto uniform = [&] { return static_cast<double>((s = SplitMix(s)) >> 11) * (1.0 / 9007199254740992.0); };
    for (int i = 0; i < kTable; ++i) {
      const double v1 = std::max(uniform(), 1e-300), v2 = uniform();
      // |c|² exponential with mean 1, phase uniform: fully developed speckle
      speckle[i] = std::polar(static_cast<float>(std::sqrt(-std::log(v1))), static_cast<float>(2.0 * std::numbers::pi * v2));
    }
    for (auto& g : long_normal) {
      const double u1 = std::max(uniform(), 1e-300), u2 = uniform();
      g = static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2));
    }
  }
};
const Tables& T() {
  static const Tables t;
  return t;
}

// speckle of the material: one complex amplitude per 3 µm cell (T), hashed
constexpr double kSpeckleCell_m = 3e-6;

// The speckle table index of the cells under cnt bins, from cell
// coordinates f + j·df (loop fission: this part vectorises, the lookups
// and the accumulation need not)
OCTSUTURE_CLONES void SpeckleCells(double fx, double fy, double fz, double dx, double dy, double dz, int cnt,
                                   std::uint32_t* out) {
  for (int j = 0; j < cnt; ++j) {
    const double x = fx + j * dx, y = fy + j * dy, z = fz + j * dz;
    const int ix = static_cast<int>(x) - (x < static_cast<int>(x));
    const int iy = static_cast<int>(y) - (y < static_cast<int>(y));
    const int iz = static_cast<int>(z) - (z < static_cast<int>(z));
    std::uint32_t h = static_cast<std::uint32_t>(ix) * 73856093u ^ static_cast<std::uint32_t>(iy) * 19349663u ^
                      static_cast<std::uint32_t>(iz) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    out[j] = h & (kTable - 1);
  }
}

// amp_j = a0 · decay^j, j < cnt, by blocks of eight (the products independent,
// so that the loop vectorises)
OCTSUTURE_CLONES void StretchAmplitudes(float a0, float decay, int cnt, float* amp) {
  float pw[8];
  pw[0] = 1.0f;
  for (int i = 1; i < 8; ++i) pw[i] = pw[i - 1] * decay;
  const float d8 = pw[7] * decay;
  float base = a0;
  int j = 0;
  for (; j + 8 <= cnt; j += 8, base *= d8)
    for (int i = 0; i < 8; ++i) amp[j + i] = base * pw[i];
  for (int i = 0; j < cnt; ++j, ++i) amp[j] = base * pw[i];
}

// cnt bins of a scattering stretch into the half-spectrum (interleaved
// complex): bin j gets amp_j · rolloff_j · speckle, conjugated (sign −1) for
// delays on the far side of zero; rolloff and B step by their own strides
OCTSUTURE_CLONES void AccumulateBins(const float* amp, const std::uint32_t* cell, const std::complex<float>* speckle,
                                     const float* roll, int roll_step, int cnt, float sign, float* B, int b_step) {
  for (int j = 0; j < cnt; ++j) {
    const float a = amp[j] * roll[j * roll_step];
    const std::complex<float> c = speckle[cell[j]];
    B[j * b_step] += a * c.real();
    B[j * b_step + 1] += sign * a * c.imag();
  }
}

// fringe_n += Re(block_{n/64} · fine_{n mod 64}), n < cnt
OCTSUTURE_CLONES void AddBlockedCos(const std::complex<float>* block, const std::complex<float>* fine, int cnt,
                                    float* fringe) {
  for (int i = 0; 64 * i < cnt; ++i) {
    const float br = block[i].real(), bi = block[i].imag();
    float* f = fringe + 64 * i;
    const int jn = std::min(64, cnt - 64 * i);
    for (int j = 0; j < jn; ++j) f[j] += br * fine[j].real() - bi * fine[j].imag();
  }
}

// the detector and the digitizer: offset + envelope · (DC + fringe) + noise,
// rounded to the nearest count and clipped to [0, full]
OCTSUTURE_CLONES void Digitize(float offset, float dc, const float* env, const float* fringe, const float* sigma,
                               const float* noise, int full, int n, std::uint16_t* out) {
  for (int i = 0; i < n; ++i) {
    const float v = offset + env[i] * (dc + fringe[i]) + sigma[i] * noise[i];
    int c = static_cast<int>(v + 65536.5f) - 65536;  // round to nearest, also below zero
    c = c < 0 ? 0 : c;
    c = c > full ? full : c;
    out[i] = static_cast<std::uint16_t>(c);
  }
}

// the same without a fringe (a beam that met nothing): the same sums, as
// dc + 0 is dc, their first part (bare = offset + env · dc, the same
// rounding: no contraction in ISO C++) made once for every such beam
OCTSUTURE_CLONES void DigitizeNoFringe(const float* bare, const float* sigma, const float* noise, int full, int n,
                                       std::uint16_t* out) {
  for (int i = 0; i < n; ++i) {
    const float v = bare[i] + sigma[i] * noise[i];
    int c = static_cast<int>(v + 65536.5f) - 65536;
    c = c < 0 ? 0 : c;
    c = c > full ? full : c;
    out[i] = static_cast<std::uint16_t>(c);
  }
}

double Fresnel(double cos_i, double n1, double n2) {
  // unpolarised reflectance
  const double sin_t = n1 / n2 * std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
  if (sin_t >= 1.0) return 1.0;
  const double cos_t = std::sqrt(1.0 - sin_t * sin_t);
  const double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  const double rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
  return 0.5 * (rs * rs + rp * rp);
}

// refracted direction of unit d through a surface of unit normal n (against
// d), from index n1 into n2; false on total internal reflection
bool Refract(const Eigen::Vector3d& d, const Eigen::Vector3d& n_against, double n1, double n2, Eigen::Vector3d* t) {
  const double eta = n1 / n2, cos_i = -n_against.dot(d);
  const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  if (k < 0.0) return false;
  *t = (eta * d + (eta * cos_i - std::sqrt(k)) * n_against).normalized();
  return true;
}

}  // namespace

// ---- synthesis

struct SpectrumSynthesizer::Plans {
  fftwf_plan c2r = nullptr, c2r2 = nullptr;  // N, and 2N for non-linear sweeps
  ~Plans() {
    if (c2r) fftwf_destroy_plan(c2r);
    if (c2r2) fftwf_destroy_plan(c2r2);
  }
};

SpectrumSynthesizer::Scratch::~Scratch() {
  fftwf_free(B);
  fftwf_free(x);
}

SpectrumSynthesizer::SpectrumSynthesizer(const SweepModel& sweep, const Scenario::Oct::Sweep& p)
    : sweep_(sweep), p_(p), plans_(std::make_unique<Plans>()) {
  const int n = sweep.k_samples;
  envelope_.resize(n);
  shot_sigma_.resize(n);
  bare_counts_.resize(n);
  const float offset = static_cast<float>(p_.adc_offset_counts), dc = static_cast<float>(p_.dc_residual_counts);
  for (int i = 0; i < n; ++i) {
    const double e = sweep.Envelope(i);
    envelope_[i] = static_cast<float>(e);
    shot_sigma_[i] = static_cast<float>(std::hypot(p.thermal_noise_counts, p.shot_noise_counts * std::sqrt(e)));
    bare_counts_[i] = offset + envelope_[i] * dc;
  }
  rolloff_bin_.resize(n / 2 + 1);
  for (int m = 0; m <= n / 2; ++m) rolloff_bin_[m] = static_cast<float>(Rolloff(m * sweep.depth_pixel_m));
  auto s = NewScratch();
  plans_->c2r = fftwf_plan_dft_c2r_1d(n, reinterpret_cast<fftwf_complex*>(s->B), s->x, FftwPlannerFlags() | FFTW_DESTROY_INPUT);
  if (!sweep.linear()) plans_->c2r2 = fftwf_plan_dft_c2r_1d(2 * n, reinterpret_cast<fftwf_complex*>(s->B), s->x, FftwPlannerFlags() | FFTW_DESTROY_INPUT);
}

SpectrumSynthesizer::~SpectrumSynthesizer() = default;

std::unique_ptr<SpectrumSynthesizer::Scratch> SpectrumSynthesizer::NewScratch() const {
  auto s = std::make_unique<Scratch>();
  s->n = sweep_.k_samples;
  s->B = reinterpret_cast<float*>(fftwf_alloc_complex(s->n + 1));
  s->x = fftwf_alloc_real(2 * s->n);
  if (!sweep_.linear()) s->fringe.resize(s->n);  // a linear sweep's fringe is x itself
  return s;
}

double SpectrumSynthesizer::Rolloff(double z) const {
  const double r = z / p_.rolloff_6db_m;
  return std::exp(-std::numbers::ln2 * r * r);
}

bool SpectrumSynthesizer::Synthesize(const BeamEvents& ev, std::uint64_t seed, Scratch& s, std::uint16_t* out) const {
  const int n = sweep_.k_samples, bins = n / 2;
  const double dz = sweep_.depth_pixel_m, z_max = bins * dz;
  const bool lin = sweep_.linear();
  const int scale = lin ? 1 : 2;  // depth index spacing in the (zero-padded) grid
  const int nb = scale * bins + 1;
  fftwf_complex* B = reinterpret_cast<fftwf_complex*>(s.B);
  bool any_scatter = false;  // (B is cleared at the first scattering stretch: a beam that meets nothing needs neither)
  // the fringe before the detector: on a linear sweep the c2r transform's own output
  float* fringe = lin ? s.x : s.fringe.data();
  const std::complex<float>* speckle = T().speckle.data();
  // scattering: one speckle amplitude per depth bin; a delay −z folds onto +z
  // with the conjugate phase (the real interferogram cannot tell them apart)
  for (const auto& sc : ev.scatters) {
    const int m0 = static_cast<int>(std::ceil(sc.delay0_m / dz)), m1 = static_cast<int>(std::floor(sc.delay1_m / dz));
    const int lo = std::max(m0, -(bins - 1)), hi = std::min(m1, bins - 1);  // the digitizer's anti-aliasing filter
    if (lo > hi) continue;
    const double step_geo = dz / sc.group_index;
    const float decay = static_cast<float>(std::exp(-sc.mu_t_per_m * step_geo));
    const double s_geo0 = (lo * dz - sc.delay0_m) / sc.group_index;
    const float att = static_cast<float>(0.5 * sc.amp0 * std::exp(-sc.mu_t_per_m * s_geo0));  // the ½ of B_m = c/2
    // the material cell (3 µm) under each bin
    constexpr double inv_cell = 1.0 / kSpeckleCell_m;
    const Eigen::Vector3d p0 = (sc.p0_T + sc.dir_T * s_geo0) * inv_cell, dp = sc.dir_T * (step_geo * inv_cell);
    const int cnt = hi - lo + 1;
    if (!any_scatter) std::memset(B, 0, sizeof(fftwf_complex) * static_cast<size_t>(nb));
    if (static_cast<int>(s.cell.size()) < cnt) {
      s.cell.resize(cnt);
      s.amp.resize(cnt);
    }
    SpeckleCells(p0.x(), p0.y(), p0.z(), dp.x(), dp.y(), dp.z(), cnt, s.cell.data());
    StretchAmplitudes(att, decay, cnt, s.amp.data());
    // x_n = Re(c e^{i2πmn/N}): m > 0 → B_m += c/2; m < 0 → B_|m| += c*/2; m = 0 → B_0 += Re c
    float* b = s.B;
    const float* roll = rolloff_bin_.data();
    const std::uint32_t* cell = s.cell.data();
    const float* amp = s.amp.data();
    const int neg_hi = std::min(hi, -1), pos_lo = std::max(lo, 1);  // bins lo..neg_hi, then 0, then pos_lo..hi
    if (neg_hi >= lo)
      AccumulateBins(amp, cell, speckle, roll - lo, -1, neg_hi - lo + 1, -1.0f, b - 2 * scale * lo, -2 * scale);
    if (lo <= 0 && hi >= 0) {
      const std::complex<float> c0 = (amp[-lo] * roll[0]) * speckle[cell[-lo]];
      b[0] += 2.0f * c0.real();
    }
    if (hi >= pos_lo)
      AccumulateBins(amp + (pos_lo - lo), cell + (pos_lo - lo), speckle, roll + pos_lo, 1, hi - pos_lo + 1, 1.0f,
                     b + 2 * scale * pos_lo, 2 * scale);
    any_scatter = true;
  }
  // without scattering the fringe is zero until a reflector adds to it
  // (not written at all where none does)
  bool fringe_set = any_scatter;
  if (any_scatter) {
    if (lin) {
      fftwf_execute_dft_c2r(plans_->c2r, B, s.x);  // = fringe
    } else {
      // on a linear grid twice as dense, then at the sweep's own wavenumbers (Catmull–Rom)
      fftwf_execute_dft_c2r(plans_->c2r2, B, s.x);
      const int n2 = 2 * n;
      for (int i = 0; i < n; ++i) {
        const double f = (sweep_.k(i) - sweep_.k_linear(0)) / sweep_.k_step_rad_m * 2.0;
        const int j = static_cast<int>(std::floor(f));
        const double t = f - j;
        auto at = [&](int q) { return static_cast<double>(s.x[((q % n2) + n2) % n2]); };
        const double p0 = at(j - 1), p1 = at(j), p2 = at(j + 1), p3 = at(j + 2);
        fringe[i] = static_cast<float>(p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3 + t * (3 * (p1 - p2) + p3 - p0))));
      }
    }
  }
  // discrete reflectors at their exact delays (sub-bin), and the sample's
  // autocorrelation among them (left by imperfect balancing, as the DC)
  auto add_cos = [&](double z, double a) {
    if (std::abs(z) >= z_max || a == 0.0) return;
    if (!fringe_set) std::fill(fringe, fringe + n, 0.0f), fringe_set = true;
    a *= Rolloff(std::abs(z));
    if (lin) {
      // cos(2 k_n z), k_n = k_0 + n δk, n = 64 i + j: e^{i2k_0 z} e^{i2·64iδk z} · e^{i2jδk z},
      // the two short tables from exact phases, the products independent (they vectorise)
      const double w = 2.0 * sweep_.k_step_rad_m * z;
      const int nblocks = (n + 63) / 64;
      s.block.resize(nblocks);
      s.fine.resize(64);
      // (products of exact rotations in double: 64 and ~42 steps keep them to ~1e-14)
      const std::complex<double> rot = std::polar(1.0, w);
      std::complex<double> r = 1.0;
      for (int j = 0; j < 64; ++j, r *= rot) s.fine[j] = std::complex<float>(r);
      const std::complex<double> rot64 = std::polar(1.0, std::remainder(64.0 * w, 2.0 * std::numbers::pi));
      std::complex<double> bph = std::polar(a, std::remainder(2.0 * sweep_.k_linear(0) * z, 2.0 * std::numbers::pi));
      for (int i = 0; i < nblocks; ++i, bph *= rot64) s.block[i] = std::complex<float>(bph);
      AddBlockedCos(s.block.data(), s.fine.data(), n, fringe);
    } else {
      for (int i = 0; i < n; ++i) fringe[i] += static_cast<float>(a * std::cos(2.0 * sweep_.k(i) * z));
    }
  };
  for (const auto& r : ev.reflectors) add_cos(r.delay_m, r.amplitude);
  const double p_ref = 0.5 * p_.fringe_counts;  // reference power in counts (equal arms for a unit reflector)
  const double imbalance = p_ref > 0.0 ? p_.dc_residual_counts / p_ref : 0.0;
  // (terms more than 10 dB under the noise floor — a fringe a gives a peak
  // ≈ a N/4 after the window, the noise ≈ 0.6 σ √N — are left out)
  const double a_min = 0.3 * 2.4 * p_.thermal_noise_counts / std::sqrt(static_cast<double>(n));
  for (size_t i = 0; i < ev.reflectors.size(); ++i)
    for (size_t j = i + 1; j < ev.reflectors.size(); ++j) {
      const double a = imbalance * ev.reflectors[i].amplitude * ev.reflectors[j].amplitude / (2.0 * p_ref);
      if (a >= a_min) add_cos(ev.reflectors[i].delay_m - ev.reflectors[j].delay_m, a);
    }
  // detector and digitizer
  const int full = (1 << sweep_.adc_bits) - 1;
  // noise: a stretch of a long fixed sequence of normal numbers from a
  // random start (sequential reads; two A-scans share noise with a chance
  // of about k_samples / 2^20)
  const std::uint64_t rng = SplitMix(seed);
  const float* noise = T().long_normal.data() + (rng % (T().long_normal.size() - static_cast<size_t>(n)));
  if (fringe_set)
    Digitize(static_cast<float>(p_.adc_offset_counts), static_cast<float>(p_.dc_residual_counts), envelope_.data(), fringe,
             shot_sigma_.data(), noise, full, n, out);
  else
    DigitizeNoFringe(bare_counts_.data(), shot_sigma_.data(), noise, full, n, out);
  return fringe_set;
}

// ---- the world as the beam sees it

struct SimOctScanner::World {
  // deformed top surface in T, bucketed over (x, z)
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> tri;
  std::vector<Eigen::Vector3d> tri_n;  // outward (up) normals
  double x0 = 0, z0 = 0, cell = 2e-4;
  int nx = 0, nz = 0;
  std::vector<std::vector<int>> bucket;
  double y_lo = 0, y_hi = 0;
  // metal and suture geoms (W)
  struct Geom {
    int type = 0;  // a mjtGeom, or kConeGeom
    mjtNum pos[3], mat[9], size[3];  // a cone: size[0] its base radius, size[1] its half-length
    double rbound = 0;
    bool suture = false;
  };
  std::vector<Geom> geoms;
  Pose X_WT, X_TW;
};

SimOctScanner::SimOctScanner(const Scenario& s, const Scene& scene, const Tissue& tissue, const Pose& X_WO_true)
    : s_(s), scene_(scene), tissue_(tissue), X_WO_(X_WO_true), sweep_(SweepModel::FromScenario(s.oct)),
      synth_(sweep_, s.oct.sweep), world_(std::make_unique<World>()), seed_(SplitMix(s.seed ^ 0x0c7ULL)) {}

SimOctScanner::~SimOctScanner() = default;

void SimOctScanner::Refresh() {
  fresh_ = true;
  World& w = *world_;
  w.X_WT = tissue_.X_WT();
  w.X_TW = w.X_WT.inverse();
  const HexGrid& g = tissue_.grid();
  const Eigen::VectorXd& u = tissue_.displacement();
  w.v.resize(g.num_nodes());
  for (int i = 0; i < g.num_nodes(); ++i) w.v[i] = g.X_T[i] + u.segment<3>(3 * i);
  w.tri = tissue_.TopTriangles();
  w.tri_n.resize(w.tri.size());
  double xmin = 1e9, xmax = -1e9, zmin = 1e9, zmax = -1e9;
  w.y_lo = 1e9;
  w.y_hi = -1e9;
  for (size_t t = 0; t < w.tri.size(); ++t) {
    const auto& f = w.tri[t];
    Eigen::Vector3d nrm = (w.v[f[1]] - w.v[f[0]]).cross(w.v[f[2]] - w.v[f[0]]);
    if (nrm.y() < 0) nrm = -nrm;  // the top surface faces up
    w.tri_n[t] = nrm.normalized();
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d& p = w.v[f[c]];
      xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
      zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
      w.y_lo = std::min(w.y_lo, p.y()), w.y_hi = std::max(w.y_hi, p.y());
    }
  }
  w.x0 = xmin;
  w.z0 = zmin;
  w.nx = std::max(1, static_cast<int>((xmax - xmin) / w.cell) + 1);
  w.nz = std::max(1, static_cast<int>((zmax - zmin) / w.cell) + 1);
  w.bucket.assign(static_cast<size_t>(w.nx) * w.nz, {});
  for (size_t t = 0; t < w.tri.size(); ++t) {
    const auto& f = w.tri[t];
    double a0 = 1e9, a1 = -1e9, b0 = 1e9, b1 = -1e9;
    for (int c = 0; c < 3; ++c) {
      a0 = std::min(a0, w.v[f[c]].x()), a1 = std::max(a1, w.v[f[c]].x());
      b0 = std::min(b0, w.v[f[c]].z()), b1 = std::max(b1, w.v[f[c]].z());
    }
    const int i0 = std::clamp(static_cast<int>((a0 - w.x0) / w.cell), 0, w.nx - 1);
    const int i1 = std::clamp(static_cast<int>((a1 - w.x0) / w.cell), 0, w.nx - 1);
    const int k0 = std::clamp(static_cast<int>((b0 - w.z0) / w.cell), 0, w.nz - 1);
    const int k1 = std::clamp(static_cast<int>((b1 - w.z0) / w.cell), 0, w.nz - 1);
    for (int i = i0; i <= i1; ++i)
      for (int k = k0; k <= k1; ++k) w.bucket[static_cast<size_t>(i) * w.nz + k].push_back(static_cast<int>(t));
  }
  // metal: every geom of the robot's bodies and the needle that is visible;
  // the suture's capsules once shown
  const mjModel* m = scene_.model();
  const mjData* d = const_cast<Scene&>(scene_).data();
  w.geoms.clear();
  for (int gi = 0; gi < m->ngeom; ++gi) {
    const char* name = mj_id2name(m, mjOBJ_GEOM, gi);
    const std::string nm = name ? name : "";
    const bool suture = nm.rfind("suture/", 0) == 0;
    if (m->geom_rgba[4 * gi + 3] == 0.0f) continue;  // hidden (the needle after withdrawal, unused suture)
    if (!suture && m->geom_bodyid[gi] == 0) continue;  // table, stage, scanner head, tissue: not metal
    const int type = m->geom_type[gi];
    if (type != mjGEOM_CAPSULE && type != mjGEOM_BOX && type != mjGEOM_SPHERE && type != mjGEOM_CYLINDER &&
        type != mjGEOM_ELLIPSOID)
      continue;
    World::Geom gg;
    gg.type = type;
    for (int a = 0; a < 3; ++a) gg.pos[a] = d->geom_xpos[3 * gi + a], gg.size[a] = m->geom_size[3 * gi + a];
    if (nm == "needle/tip") {  // the taper point: the cone from the wire's radius to the apex
      gg.type = kConeGeom;
      gg.size[0] = 0.5 * s_.needle.width_m;
      gg.rbound = std::hypot(gg.size[0], gg.size[1]);
    }
    for (int a = 0; a < 9; ++a) gg.mat[a] = d->geom_xmat[9 * gi + a];
    if (gg.type != kConeGeom) gg.rbound = m->geom_rbound[gi];
    gg.suture = suture;
    if (suture) {  // suture capsules are placed by geom_pos/quat in the world body
      mjtNum q[4] = {m->geom_quat[4 * gi], m->geom_quat[4 * gi + 1], m->geom_quat[4 * gi + 2], m->geom_quat[4 * gi + 3]};
      mju_quat2Mat(gg.mat, q);
      for (int a = 0; a < 3; ++a) gg.pos[a] = m->geom_pos[3 * gi + a];
      gg.rbound = gg.size[0] + gg.size[1];
    }
    w.geoms.push_back(gg);
  }
}

namespace {

struct Hit {
  double t;
  Eigen::Vector3d n;  // outward normal of the surface hit
};

// ray (o, unit d) against a cone in its frame: apex at z = +h, base of
// radius a at z = −h; entry distance (−1 none) and the outward normal
double ConeHit(double a, double h, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Eigen::Vector3d* n) {
  const double k = a / (2.0 * h), k2 = k * k, u0 = h - o.z();
  const double A = d.x() * d.x() + d.y() * d.y() - k2 * d.z() * d.z();
  const double B = 2.0 * (o.x() * d.x() + o.y() * d.y()) + 2.0 * k2 * d.z() * u0;
  const double C = o.x() * o.x() + o.y() * o.y() - k2 * u0 * u0;
  double best = -1.0;
  auto take = [&](double t) {
    if (!(t > 0.0) || (best >= 0.0 && t >= best)) return;
    const double z = o.z() + t * d.z();
    if (z < -h || z > h) return;
    best = t;
    const Eigen::Vector3d p = o + t * d;
    *n = Eigen::Vector3d(p.x(), p.y(), k2 * (h - p.z())).normalized();
  };
  if (std::abs(A) > 1e-300) {
    const double disc = B * B - 4.0 * A * C;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      take((-B - sq) / (2.0 * A));
      take((-B + sq) / (2.0 * A));
    }
  } else if (std::abs(B) > 1e-300) {
    take(-C / B);
  }
  if (std::abs(d.z()) > 1e-300) {  // the base disc
    const double t = (-h - o.z()) / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (t > 0.0 && (best < 0.0 || t < best) && p.head<2>().squaredNorm() <= a * a) best = t, *n = -Eigen::Vector3d::UnitZ();
  }
  return best;
}

// ray (o, unit d) against a geom: entry distance (−1 none), and the normal there
double GeomHit(int type, const mjtNum* pos, const mjtNum* mat, const mjtNum* size, const Eigen::Vector3d& o,
               const Eigen::Vector3d& d, Eigen::Vector3d* n_out) {
  if (type == kConeGeom) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) R(r, k) = mat[3 * r + k];
    const Eigen::Vector3d c(pos[0], pos[1], pos[2]);
    Eigen::Vector3d nl;
    // MuJoCo's capsule from fromto has its +z from the "to" end (the apex)
    // to the "from" end: flip z for ConeHit's apex at +z
    const Eigen::Vector3d F(1.0, 1.0, -1.0);
    const double t = ConeHit(size[0], size[1], F.cwiseProduct(R.transpose() * (o - c)),
                             F.cwiseProduct(R.transpose() * d), &nl);
    if (t >= 0.0) *n_out = R * F.cwiseProduct(nl);
    return t;
  }
  const mjtNum pnt[3] = {o.x(), o.y(), o.z()}, vec[3] = {d.x(), d.y(), d.z()};
  const double t = mju_rayGeom(pos, mat, size, pnt, vec, type);
  if (t < 0) return -1.0;
  const Eigen::Vector3d p = o + t * d, c(pos[0], pos[1], pos[2]);
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) R(r, k) = mat[3 * r + k];
  const Eigen::Vector3d q = R.transpose() * (p - c);
  Eigen::Vector3d nl;
  switch (type) {
    case mjGEOM_CAPSULE:
      nl = q - Eigen::Vector3d(0, 0, std::clamp(q.z(), -size[1], size[1]));
      break;
    case mjGEOM_BOX: {
      int a = 0;
      double best = -1;
      for (int k = 0; k < 3; ++k)
        if (std::abs(q[k]) / size[k] > best) best = std::abs(q[k]) / size[k], a = k;
      nl = Eigen::Vector3d::Zero();
      nl[a] = q[a] > 0 ? 1 : -1;
      break;
    }
    case mjGEOM_CYLINDER:
      nl = std::abs(q.z()) > size[1] * (1 - 1e-9) ? Eigen::Vector3d(0, 0, q.z() > 0 ? 1 : -1) : Eigen::Vector3d(q.x(), q.y(), 0);
      break;
    case mjGEOM_ELLIPSOID:
      nl = Eigen::Vector3d(q.x() / (size[0] * size[0]), q.y() / (size[1] * size[1]), q.z() / (size[2] * size[2]));
      break;
    default:
      nl = q;
  }
  *n_out = (R * nl).normalized();
  return t;
}

}  // namespace

Eigen::Vector2d SimOctScanner::TrueLateral(const Eigen::Vector2d& lat) const {
  if (!s_.errors.scanner_geometry) return lat;
  const auto& g = s_.oct.galvo;
  const double fx = s_.oct.field_of_view_m.x(), fz = s_.oct.field_of_view_m.z();
  const double u = (lat.x() - 0.5 * fx) / (0.5 * fx), v = (lat.y() - 0.5 * fz) / (0.5 * fz);
  const double z = lat.y() + g.nonlinearity * fz * v * v * v;
  const double x = lat.x() + g.nonlinearity * fx * u * u * u + g.axis_skew_rad * (z - 0.5 * fz);
  return {x, z};
}

void SimOctScanner::TraceInto(const Eigen::Vector2d& commanded, BeamEvents* ev) const {
  const World& w = *world_;
  const auto& op = s_.oct.optics;
  ev->clear();
  const Eigen::Vector2d lat = TrueLateral(commanded);
  // the beam in O, then W
  Eigen::Vector3d o_O, d_O;
  if (op.geometry == "fan" || s_.errors.scanner_geometry) {
    const Eigen::Vector3d pivot(0.5 * s_.oct.field_of_view_m.x(), -op.fan_pivot_m, 0.5 * s_.oct.field_of_view_m.z());
    d_O = (Eigen::Vector3d(lat.x(), 0.0, lat.y()) - pivot).normalized();
    o_O = pivot + d_O * (op.fan_pivot_m - op.beam_start_m);
  } else {
    o_O = Eigen::Vector3d(lat.x(), -op.beam_start_m, lat.y());
    d_O = Eigen::Vector3d::UnitY();
  }
  Eigen::Vector3d o = X_WO_ * o_O, d = X_WO_.linear() * d_O;
  double delay = -op.beam_start_m;  // optical delay at o
  const double z_max = sweep_.depth_bins() * sweep_.depth_pixel_m;
  const bool skin = s_.tissue.material == "porcine_skin";
  const auto& ph = s_.materials.phantom;
  const auto& sk = s_.materials.porcine_skin;
  const double n_g = skin ? sk.group_index : ph.group_index;
  const double lambda = s_.oct.sweep.centre_wavelength_m;
  const double rough = s_.tissue.roughness_rms_m;
  const double specular_coherence = std::exp(-std::pow(4.0 * std::numbers::pi * rough / lambda, 2));
  const double fc = s_.oct.sweep.fringe_counts;
  double amp = 1.0;  // one-way amplitude transmission so far (round trip: amp²)
  const double na = op.numerical_aperture;
  auto collected_specular = [&](double cos_i) {
    const double th = std::acos(std::clamp(cos_i, -1.0, 1.0));
    return std::exp(-std::pow(2.0 * th / na, 2));
  };
  // a return from metal (amplitude a so far, at delay z), and nothing below it
  auto metal_return = [&](double z, double cos_i, double a) {
    const double R = op.metal_reflectance * collected_specular(cos_i) + op.metal_diffuse * cos_i;
    ev->reflectors.push_back({z, fc * a * std::sqrt(R)});
    if (ev->metal_delay_m < 0) ev->metal_delay_m = z;
    ev->shadowed_by_metal = true;
  };
  // nearest metal (or suture) hit along o + t d, t in (0, t_max)
  auto metal = [&](const Eigen::Vector3d& oo, const Eigen::Vector3d& dd, double t_max, Eigen::Vector3d* n, bool* suture,
                   double* t_exit) {
    double best = t_max;
    bool found = false;
    for (const auto& g : w.geoms) {
      const Eigen::Vector3d c(g.pos[0], g.pos[1], g.pos[2]);
      const Eigen::Vector3d oc = c - oo;
      const double tc = oc.dot(dd);
      if ((oc - tc * dd).squaredNorm() > g.rbound * g.rbound) continue;
      if (tc + g.rbound < 0 || tc - g.rbound > best) continue;
      Eigen::Vector3d nn;
      const double t = GeomHit(g.type, g.pos, g.mat, g.size, oo, dd, &nn);
      if (t > 1e-9 && t < best) {
        best = t;
        *n = nn;
        *suture = g.suture;
        found = true;
        if (g.suture) {  // the exit through the thread: from the far side
          const Eigen::Vector3d far = oo + dd * (t + 2.0 * g.size[0] + 1e-6);
          Eigen::Vector3d n2;
          const double back = GeomHit(g.type, g.pos, g.mat, g.size, far, -dd, &n2);
          *t_exit = back > 0 ? t + 2.0 * g.size[0] + 1e-6 - back : t;
        }
      }
    }
    return found ? best : -1.0;
  };
  // crossings of the tissue's top surface, in W parameters
  std::vector<Hit> hits;
  auto surface_hits = [&](const Eigen::Vector3d& oW, const Eigen::Vector3d& dW, double t_max) {
    hits.clear();
    const Eigen::Vector3d oT = w.X_TW * oW, dT = w.X_TW.linear() * dW;
    // the stretch of the ray within the surface's height range
    double ta = 0.0, tb = t_max;
    if (std::abs(dT.y()) > 1e-12) {
      double t1 = (w.y_hi + 1e-6 - oT.y()) / dT.y(), t2 = (w.y_lo - 1e-6 - oT.y()) / dT.y();
      if (t1 > t2) std::swap(t1, t2);
      ta = std::max(ta, t1), tb = std::min(tb, t2);
    }
    if (ta > tb) return;
    const Eigen::Vector3d pa = oT + ta * dT, pb = oT + tb * dT;
    const int i0 = std::clamp(static_cast<int>((std::min(pa.x(), pb.x()) - w.x0) / w.cell), 0, w.nx - 1);
    const int i1 = std::clamp(static_cast<int>((std::max(pa.x(), pb.x()) - w.x0) / w.cell), 0, w.nx - 1);
    const int k0 = std::clamp(static_cast<int>((std::min(pa.z(), pb.z()) - w.z0) / w.cell), 0, w.nz - 1);
    const int k1 = std::clamp(static_cast<int>((std::max(pa.z(), pb.z()) - w.z0) / w.cell), 0, w.nz - 1);
    for (int i = i0; i <= i1; ++i)
      for (int k = k0; k <= k1; ++k)
        for (int t : w.bucket[static_cast<size_t>(i) * w.nz + k]) {
          const auto& f = w.tri[t];
          // Möller–Trumbore
          const Eigen::Vector3d e1 = w.v[f[1]] - w.v[f[0]], e2 = w.v[f[2]] - w.v[f[0]];
          const Eigen::Vector3d pv = dT.cross(e2);
          const double det = e1.dot(pv);
          if (std::abs(det) < 1e-30) continue;
          const Eigen::Vector3d tv = oT - w.v[f[0]];
          const double uu = tv.dot(pv) / det;
          if (uu < 0 || uu > 1) continue;
          const Eigen::Vector3d qv = tv.cross(e1);
          const double vv = dT.dot(qv) / det;
          if (vv < 0 || uu + vv > 1) continue;
          const double th = e2.dot(qv) / det;
          if (th <= 1e-12 || th >= t_max) continue;
          bool dup = false;
          for (const Hit& h : hits) dup = dup || std::abs(h.t - th) < 1e-10;
          if (!dup) hits.push_back({th, w.X_WT.linear() * w.tri_n[t]});
        }
    std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) { return a.t < b.t; });
  };
  for (int leg = 0; leg < 8 && delay < z_max; ++leg) {
    // in air: the first of metal and tissue
    const double reach = z_max - delay + 1e-3;
    Eigen::Vector3d nm = Eigen::Vector3d::Zero();
    bool suture = false;
    double t_exit = 0.0;
    const double tm = metal(o, d, reach, &nm, &suture, &t_exit);
    if (image_tissue_) surface_hits(o, d, reach);
    else hits.clear();
    const Hit* entry = nullptr;
    for (const Hit& h : hits)
      if (h.n.dot(d) < 0) {
        entry = &h;
        break;
      }
    if (tm > 0 && (!entry || tm < entry->t)) {
      const double cos_i = std::abs(nm.dot(d));
      const double z = delay + tm;
      if (suture) {
        ev->reflectors.push_back({z, fc * amp * std::sqrt(op.suture_reflectance * cos_i)});
        // through the thread in air: dimmed, then on
        amp *= std::exp(-op.suture_attenuation_per_m * (t_exit - tm));
        o = o + d * (t_exit + 1e-7);
        delay = delay + t_exit + 1e-7;
        continue;
      }
      metal_return(z, cos_i, amp);
      return;
    }
    if (!entry) return;
    // the tissue's surface: reflection, transmission, refraction
    const Eigen::Vector3d p_in = o + d * entry->t;
    const double z_in = delay + entry->t;
    if (ev->surface_delay_m < 0) ev->surface_delay_m = z_in;
    const double cos_i = -entry->n.dot(d);
    const double RF = Fresnel(cos_i, 1.0, n_g);
    const double Rc = op.surface_reflectance * cos_i + RF * specular_coherence * collected_specular(cos_i);
    ev->reflectors.push_back({z_in, fc * amp * std::sqrt(Rc)});
    Eigen::Vector3d dt;
    if (!Refract(d, entry->n, 1.0, n_g, &dt)) return;
    amp *= std::sqrt(1.0 - RF) * std::sqrt(1.0 - RF);  // in, and back out on the return
    // inside: to the next surface crossing (a wound wall or the far side), or metal, or the suture
    const double reach_in = (z_max - z_in) / n_g + 1e-4;
    surface_hits(p_in + dt * 1e-9, dt, reach_in);
    double t_out = reach_in;
    Eigen::Vector3d n_out = Eigen::Vector3d::Zero();
    bool exits = false;
    for (const Hit& h : hits)
      if (h.n.dot(dt) > 0) {
        t_out = h.t;
        n_out = h.n;
        exits = true;
        break;
      }
    Eigen::Vector3d nm2 = Eigen::Vector3d::Zero();
    bool sut2 = false;
    double sut_exit = 0.0;
    double tm2 = metal(p_in, dt, t_out, &nm2, &sut2, &sut_exit);
    const double t_end = tm2 > 0 ? tm2 : t_out;
    // scattering, by layer
    const Eigen::Vector3d p_in_T = w.X_TW * p_in, dt_T = w.X_TW.linear() * dt;
    const double cos_t = std::max(0.05, -entry->n.dot(dt));
    auto scatter = [&](double s0, double s1, double mu, double back, double a0) {
      if (s1 <= s0) return;
      BeamEvents::Scatter sc;
      sc.delay0_m = z_in + n_g * s0;
      sc.delay1_m = z_in + n_g * s1;
      sc.group_index = n_g;
      sc.amp0 = fc * a0 * std::sqrt(op.backscatter_per_m * back * sweep_.depth_pixel_m / n_g);
      sc.mu_t_per_m = mu;
      sc.p0_T = p_in_T + dt_T * s0;
      sc.dir_T = dt_T;
      ev->scatters.push_back(sc);
    };
    double a_end = amp;
    if (skin) {
      const double s_e = sk.epidermis_thickness_m / cos_t;
      scatter(0.0, std::min(s_e, t_end), sk.epidermis_attenuation_per_m, sk.epidermis_backscatter, amp);
      const double a_d = amp * std::exp(-sk.epidermis_attenuation_per_m * std::min(s_e, t_end));
      scatter(s_e, t_end, sk.dermis_attenuation_per_m, sk.dermis_backscatter, a_d);
      a_end = t_end > s_e ? a_d * std::exp(-sk.dermis_attenuation_per_m * (t_end - s_e)) : a_d;
    } else {
      scatter(0.0, t_end, ph.attenuation_per_m, ph.backscatter, amp);
      a_end = amp * std::exp(-ph.attenuation_per_m * t_end);
    }
    if (tm2 > 0) {
      const double z = z_in + n_g * tm2;
      const double ci = std::abs(nm2.dot(dt));
      if (sut2) {
        // the thread in the tissue: a bright return, dimmer below
        ev->reflectors.push_back({z, fc * a_end * std::sqrt(op.suture_reflectance * ci)});
        const double a_after = a_end * std::exp(-op.suture_attenuation_per_m * (sut_exit - tm2));
        const double mu = skin ? sk.dermis_attenuation_per_m : ph.attenuation_per_m;
        const double back = skin ? sk.dermis_backscatter : ph.backscatter;
        scatter(sut_exit, t_out, mu, back, a_after);
        if (!exits) return;
        a_end = a_after * std::exp(-mu * (t_out - sut_exit));
      } else {
        metal_return(z, ci, a_end);
        return;
      }
    }
    if (!exits) return;
    // out through a wall into the wound's air gap
    const Eigen::Vector3d p_out = p_in + dt * t_out;
    Eigen::Vector3d d_air;
    if (!Refract(dt, -n_out, n_g, 1.0, &d_air)) return;  // total internal reflection: nothing comes back this way
    const double RF2 = Fresnel(n_out.dot(dt), n_g, 1.0);
    amp = a_end * (1.0 - RF2);
    delay = z_in + n_g * t_out;
    o = p_out + d_air * 1e-9;
    d = d_air;
  }
}

BeamEvents SimOctScanner::Trace(const Eigen::Vector2d& lateral_O) {
  if (!fresh_) Refresh();
  BeamEvents ev;
  TraceInto(lateral_O, &ev);
  return ev;
}

void SimOctScanner::Acquire(const ScanPattern& pattern, const RawSink& sink) {
  if (pattern.ascans < 1 || pattern.bscans < 1) throw std::invalid_argument("scan: the pattern has no A-scans");
  Refresh();
  const int n = sweep_.k_samples;
  std::vector<std::uint16_t> buf(static_cast<size_t>(pattern.ascans) * n);
  std::vector<std::uint8_t> noise_only(pattern.ascans);
  const std::uint64_t scan_seed = SplitMix(seed_ + (++scans_));
  const int threads = std::max(1, std::min(threads_ >= 1 ? threads_ : OctThreads(), pattern.ascans));
  std::vector<std::unique_ptr<SpectrumSynthesizer::Scratch>> scratch;
  for (int t = 0; t < threads; ++t) scratch.push_back(synth_.NewScratch());
  std::vector<BeamEvents> events(threads);  // per thread, reused (their lists keep their storage)
  // per thread, the sums of its A-scans' spectra, the flagged and the others
  // apart, each added as it is made (exact integers: any order, any thread)
  std::vector<std::uint32_t> part(static_cast<size_t>(threads) * 2 * n), all(n), flagged(n);
  const RawSums sums{all.data(), flagged.data()};
  for (int b = 0; b < pattern.bscans; ++b) {
    std::fill(part.begin(), part.end(), 0u);
    ParallelChunks(threads, pattern.ascans, 16, [&](int t, int a0, int a1) {
      BeamEvents& ev = events[t];
      std::uint32_t* acc = part.data() + static_cast<size_t>(t) * 2 * n;
      for (int a = a0; a < a1; ++a) {
        TraceInto(pattern.Lateral(a, b), &ev);
        std::uint16_t* spectrum = buf.data() + static_cast<size_t>(a) * n;
        noise_only[a] = !synth_.Synthesize(ev, scan_seed ^ (static_cast<std::uint64_t>(b) << 32 | static_cast<std::uint64_t>(a)),
                                           *scratch[t], spectrum);
        AddSpectrum(spectrum, n, acc + (noise_only[a] ? n : 0));
      }
    });
    for (int i = 0; i < n; ++i) {
      std::uint32_t f = 0, o = 0;
      for (int t = 0; t < threads; ++t) o += part[static_cast<size_t>(t) * 2 * n + i], f += part[(static_cast<size_t>(t) * 2 + 1) * n + i];
      flagged[i] = f, all[i] = o + f;
    }
    delivered_ = &sums;
    struct Clear {
      const RawSums*& p;
      ~Clear() { p = nullptr; }
    } clear{delivered_};
    sink(b, buf.data(), pattern.ascans, noise_only.data());
  }
}

}  // namespace octsuture::sim
