// Synthetic OCT physics through the A-scan processor: a mirror's peak
// position, width and roll-off, the conjugate image, saturation, speckle;
// the raw-spectra file format.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <tuple>
#include <functional>
#include <fstream>
#include <numeric>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sim/oct_sim.h"
#include "octsuture/oct/oct.h"

namespace octsuture::sim {
namespace {

constexpr double kWidthTol = 0.10;       // acceptance: axial resolution within ±10 %
constexpr double kRolloffTol_db = 0.5;   // peak height against the configured roll-off
constexpr double kSpeckleTol = 0.10;     // acceptance: contrast 1 ± 0.1

struct Chain {
  Scenario s;
  SweepModel sweep;
  std::unique_ptr<SpectrumSynthesizer> synth;
  std::unique_ptr<SpectrumSynthesizer::Scratch> scratch;
  ProcessorConfig pc;
  explicit Chain(bool window = false, bool bscan_mean = false, double nonlinearity = 0.0) {
    s.oct.sweep.nonlinearity = nonlinearity;
    sweep = SweepModel::FromScenario(s.oct);
    synth = std::make_unique<SpectrumSynthesizer>(sweep, s.oct.sweep);
    scratch = synth->NewScratch();
    pc = ProcessorConfig::FromScenario(s.oct);
    pc.hann_window = window;
    pc.subtract_bscan_mean = bscan_mean;
    pc.threads = 1;
  }
  // one A-scan per event list, processed to dB
  std::vector<std::vector<float>> Run(const std::vector<BeamEvents>& evs, std::vector<std::uint16_t>* raw_out = nullptr) {
    const int n = sweep.k_samples;
    std::vector<std::uint16_t> raw(evs.size() * n);
    for (size_t a = 0; a < evs.size(); ++a) synth->Synthesize(evs[a], 1000 + a, *scratch, raw.data() + a * n);
    AscanProcessor proc(sweep, pc);
    std::vector<float> db(evs.size() * pc.depth_samples);
    proc.ProcessDb(raw.data(), static_cast<int>(evs.size()), db.data());
    if (raw_out) *raw_out = raw;
    std::vector<std::vector<float>> out(evs.size());
    for (size_t a = 0; a < evs.size(); ++a) out[a].assign(db.begin() + a * pc.depth_samples, db.begin() + (a + 1) * pc.depth_samples);
    return out;
  }
};

// a B-scan of homogeneous tissue: A-scan a a scatterer from d0 to d1 (delays),
// 12.5 µm (the B-scan's lateral spacing) beside the one before
std::vector<BeamEvents> Homogeneous(int ascans, double d0, double d1, double mu_t, double n_g) {
  std::vector<BeamEvents> evs(ascans);
  for (int a = 0; a < ascans; ++a) {
    BeamEvents::Scatter sc;
    sc.delay0_m = d0;
    sc.delay1_m = d1;
    sc.group_index = n_g;
    sc.amp0 = 20.0;
    sc.mu_t_per_m = mu_t;
    sc.p0_T = Eigen::Vector3d(a * 12.5e-6, 0.0, 0.0);
    sc.dir_T = -Eigen::Vector3d::UnitY();
    evs[a].scatters.push_back(sc);
  }
  return evs;
}

BeamEvents Mirror(double z, double amplitude) {
  BeamEvents e;
  e.reflectors.push_back({z, amplitude});
  return e;
}

int PeakNear(const std::vector<float>& db, int around, int half) {
  int best = std::max(0, around - half);
  for (int i = std::max(0, around - half); i <= std::min(static_cast<int>(db.size()) - 1, around + half); ++i)
    if (db[i] > db[best]) best = i;
  return best;
}

// full width at half maximum of the amplitude around a peak (bins): the
// Gaussian through ln|A| at the peak's sample and its two neighbours, which
// is exact for a Gaussian wherever the peak falls between samples (with
// under two samples per FWHM, straight-line interpolation between samples
// would overstate the width by up to a quarter)
double Fwhm(const std::vector<float>& db, int peak) {
  const double l = std::log(10.0) / 20.0;
  const double ym = db[peak - 1] * l, y0 = db[peak] * l, yp = db[peak + 1] * l;
  const double a = 0.5 * (ym + yp) - y0;  // y = c + b x + a x²
  return std::sqrt(-4.0 * std::log(2.0) / a);
}

TEST(OctPhysics, MirrorPeakSitsAtItsDepthWithTheTheoreticalWidth) {
  Chain c;
  const double dz = c.sweep.depth_pixel_m;
  for (double z : {0.8e-3, 2.0137e-3, 3.5e-3}) {
    const auto db = c.Run({Mirror(z, 300.0)})[0];
    const int expected = static_cast<int>(std::lround(z / dz));
    const int peak = PeakNear(db, expected, 20);
    EXPECT_LE(std::abs(peak - z / dz), 1.0) << "z = " << z;
    const double width_m = Fwhm(db, peak) * dz;
    EXPECT_NEAR(width_m / c.sweep.AxialResolution_m(), 1.0, kWidthTol)
        << "z = " << z << ": FWHM " << width_m * 1e6 << " um vs theory " << c.sweep.AxialResolution_m() * 1e6 << " um";
  }
}

TEST(OctPhysics, NonLinearSweepIsResampledToTheSameResolution) {
  Chain c(false, false, 0.02);
  const double z = 2.5e-3, dz = c.sweep.depth_pixel_m;
  const auto db = c.Run({Mirror(z, 300.0)})[0];
  const int peak = PeakNear(db, static_cast<int>(z / dz), 20);
  EXPECT_LE(std::abs(peak - z / dz), 1.0);
  EXPECT_NEAR(Fwhm(db, peak) * dz / c.sweep.AxialResolution_m(), 1.0, kWidthTol);
}

TEST(OctPhysics, PeakFallsWithDepthAsTheRolloff) {
  Chain c;
  const double dz = c.sweep.depth_pixel_m;
  const int bins[] = {100, 400, 700, 1000, 1250};
  std::vector<double> height;
  for (int m : bins) {
    const auto db = c.Run({Mirror(m * dz, 300.0)})[0];
    height.push_back(db[PeakNear(db, m, 2)]);
  }
  for (size_t i = 1; i < height.size(); ++i) {
    const double expected = 20.0 * std::log10(c.synth->Rolloff(bins[i] * dz) / c.synth->Rolloff(bins[0] * dz));
    EXPECT_NEAR(height[i] - height[0], expected, kRolloffTol_db) << "bin " << bins[i];
  }
  // the configured 6 dB point
  EXPECT_NEAR(20.0 * std::log10(c.synth->Rolloff(c.s.oct.sweep.rolloff_6db_m)), -6.02, 0.01);
}

TEST(OctPhysics, ReflectorBeyondZeroDelayAppearsAtItsMirroredDepth) {
  Chain c;
  const double dz = c.sweep.depth_pixel_m, z = 1.5e-3;
  const auto runs = c.Run({Mirror(-z, 300.0), Mirror(z, 300.0)});
  const int m = static_cast<int>(std::lround(z / dz));
  const int p_minus = PeakNear(runs[0], m, 20), p_plus = PeakNear(runs[1], m, 20);
  EXPECT_LE(std::abs(p_minus - z / dz), 1.0);
  EXPECT_NEAR(runs[0][p_minus], runs[1][p_plus], 0.5);  // as bright as its twin in front of zero delay
}

TEST(OctPhysics, OverBrightSpecularClipsTheAdcAndDrawsASaturationLine) {
  Chain c(true, true);
  const double dz = c.sweep.depth_pixel_m, z = 1.0e-3;
  const int ascans = 200;
  // tissue everywhere: a homogeneous scatterer from 0.5 mm on
  std::vector<BeamEvents> evs = Homogeneous(ascans, 0.5e-3, 6.0e-3, 200.0, 1.4);
  // a polished needle face square to the beam in A-scans 95..104
  for (int a = 95; a < 105; ++a) evs[a].reflectors.push_back({z, 3.0e4});
  std::vector<std::uint16_t> raw;
  const auto db = c.Run(evs, &raw);
  const int n = c.sweep.k_samples;
  const int full = (1 << c.sweep.adc_bits) - 1;
  int clipped = 0;
  for (int i = 0; i < n; ++i) clipped += raw[100 * n + i] == 0 || raw[100 * n + i] == full;
  EXPECT_GT(clipped, n / 10) << "the specular A-scan must clip the ADC";
  const int m = static_cast<int>(std::lround(z / dz));
  // the line: in A-scans nowhere near the needle, out to both edges of the
  // B-scan, the needle's depth stands out from the tissue around it
  for (int a : {0, 30, 60, 140, 170, ascans - 1}) {
    std::vector<float> around;
    for (int d = m - 40; d <= m + 40; ++d)
      if (std::abs(d - m) > 6) around.push_back(db[a][d]);
    std::nth_element(around.begin(), around.begin() + around.size() / 2, around.end());
    const float line = *std::max_element(db[a].begin() + m - 2, db[a].begin() + m + 3);
    EXPECT_GT(line - around[around.size() / 2], 10.0) << "A-scan " << a;
  }
  // and clipping is not linear: the clipped A-scan has a harmonic at three
  // times the delay (symmetric clipping: odd harmonics) that the others lack
  auto peak3 = [&](int a) { return *std::max_element(db[a].begin() + 3 * m - 3, db[a].begin() + 3 * m + 4); };
  EXPECT_GT(peak3(100) - peak3(0), 10.0);
}

TEST(OctPhysics, SpeckleIsFullyDeveloped) {
  Chain c(true, true);
  const int ascans = 400;
  const std::vector<BeamEvents> evs = Homogeneous(ascans, 0.3e-3, 3.0e-3, 0.0, 1.41);
  const auto db = c.Run(evs);
  // intensity over a depth window, normalised by its depth profile (roll-off)
  const int d0 = 150, d1 = 250;
  std::vector<double> mean_at(d1 - d0, 0.0);
  for (const auto& a : db)
    for (int d = d0; d < d1; ++d) mean_at[d - d0] += std::pow(10.0, a[d] / 10.0) / ascans;
  double s1 = 0, s2 = 0;
  int cnt = 0;
  for (const auto& a : db)
    for (int d = d0; d < d1; ++d) {
      const double i = std::pow(10.0, a[d] / 10.0) / mean_at[d - d0];
      s1 += i, s2 += i * i, ++cnt;
    }
  const double mean = s1 / cnt, sd = std::sqrt(s2 / cnt - mean * mean);
  EXPECT_NEAR(sd / mean, 1.0, kSpeckleTol);
}

// The noise floor of A-scans flagged noise-only, drawn from its statistics,
// against the same A-scans transformed: a B-scan of 800 A-scans, 100 of
// them (a block, as a needle fills part of a B-scan) with tissue and a
// mirror, the rest empty; the default processing (Hann window, B-scan mean).
// Statistical tolerances: about four standard errors of the difference of
// two estimates over the 700 × 1327 floor pixels (neighbouring bins correlated).
constexpr double kFloorMeanTol_db = 0.05;    // dB: per-pixel sd 5.6 dB
constexpr double kFloorVarianceTol = 0.02;   // relative
constexpr double kFloorContrastTol = 0.01;   // speckle contrast of the intensity (1 for fully developed)
constexpr double kFloorCorrelationTol = 0.01;  // intensity correlation of neighbouring depth bins (about 0.45 with a Hann window)
constexpr double kGhostTol_db = 0.5;         // the B-scan mean's residue at the mirror's depth, a mean over 700 A-scans

// (the depth crop at 0 draws bins below zero from their mirrors, at its
// largest those past n/2; a dispersion correction widens the filter)
class NoiseFloor : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(NoiseFloor, NoiseOnlyAscansGetTheTransformedNoiseFloorsStatistics) {
  Chain c(/*window=*/true, /*bscan_mean=*/true);
  c.pc.crop_start = std::get<0>(GetParam());
  c.pc.dispersion_a2 = std::get<1>(GetParam());
  const int ascans = 800, n = c.sweep.k_samples, depth = c.pc.depth_samples;
  const double dz = c.sweep.depth_pixel_m;
  std::vector<BeamEvents> evs(ascans);
  const std::vector<BeamEvents> tissue = Homogeneous(100, 1.0e-3, 2.5e-3, 2000.0, 1.4);
  const int mirror_bin = 700;
  for (int a = 300; a < 400; ++a) {
    evs[a] = tissue[a - 300];
    evs[a].reflectors.push_back({mirror_bin * dz, 200.0});
  }
  std::vector<std::uint16_t> raw(static_cast<size_t>(ascans) * n);
  std::vector<std::uint8_t> noise_only(ascans);
  for (int a = 0; a < ascans; ++a)
    noise_only[a] = !c.synth->Synthesize(evs[a], 77000 + a, *c.scratch, raw.data() + static_cast<size_t>(a) * n);
  for (int a = 0; a < ascans; ++a) ASSERT_EQ(noise_only[a] != 0, a < 300 || a >= 400) << "A-scan " << a;
  auto process = [&](bool shortcut, const std::uint8_t* flags, long* drawn) {
    ProcessorConfig pc = c.pc;
    pc.noise_floor_shortcut = shortcut;
    AscanProcessor proc(c.sweep, pc);
    std::vector<float> db(static_cast<size_t>(ascans) * depth);
    proc.ProcessDb(raw.data(), ascans, db.data(), flags);
    *drawn = proc.noise_floor_ascans();
    return db;
  };
  long drawn_full = -1, drawn = -1;
  const std::vector<float> full = process(false, noise_only.data(), &drawn_full);
  const std::vector<float> fast = process(true, noise_only.data(), &drawn);
  EXPECT_EQ(drawn_full, 0);
  EXPECT_EQ(drawn, 700);
  // every A-scan with signal as without the shortcut, to the bit
  for (int a = 300; a < 400; ++a)
    for (int d = 0; d < depth; ++d)
      ASSERT_EQ(fast[static_cast<size_t>(a) * depth + d], full[static_cast<size_t>(a) * depth + d]) << a << ", " << d;
  struct Stats {
    double mean_db = 0, var_db = 0, contrast = 0, lag1 = 0, ghost_db = 0;
  };
  auto stats = [&](const std::vector<float>& db, int d_lo) {
    Stats st;
    double s1 = 0, s2 = 0, i1 = 0, i2 = 0, c01 = 0, cnt = 0, pairs = 0, ghost = 0;
    std::vector<double> in(depth);
    for (int a = 0; a < ascans; ++a) {
      if (!noise_only[a]) continue;
      for (int d = 0; d < depth; ++d) in[d] = std::pow(10.0, db[static_cast<size_t>(a) * depth + d] / 10.0);
      ghost += db[static_cast<size_t>(a) * depth + mirror_bin - c.pc.crop_start];
      for (int d = d_lo; d < depth; ++d) {
        const double x = db[static_cast<size_t>(a) * depth + d];
        s1 += x, s2 += x * x, i1 += in[d], i2 += in[d] * in[d], ++cnt;
        if (d + 1 < depth) c01 += in[d] * in[d + 1], ++pairs;
      }
    }
    st.mean_db = s1 / cnt;
    st.var_db = s2 / cnt - st.mean_db * st.mean_db;
    const double im = i1 / cnt, iv = i2 / cnt - im * im;
    st.contrast = std::sqrt(iv) / im;
    st.lag1 = (c01 / pairs - im * im) / iv;
    st.ghost_db = ghost / 700.0;
    return st;
  };
  // over every depth clear of the DC's residue (the background's residue
  // of the tissue and the mirror included), and below them all (the floor alone)
  for (int d_lo : {20, 800}) {
    const Stats a = stats(full, d_lo), b = stats(fast, d_lo);
    EXPECT_NEAR(b.mean_db, a.mean_db, kFloorMeanTol_db) << "from bin " << d_lo;
    EXPECT_NEAR(b.var_db / a.var_db, 1.0, kFloorVarianceTol) << "from bin " << d_lo;
    EXPECT_NEAR(b.contrast, a.contrast, kFloorContrastTol) << "from bin " << d_lo;
    EXPECT_NEAR(b.lag1, a.lag1, kFloorCorrelationTol) << "from bin " << d_lo;
  }
  const Stats a = stats(full, 800), b = stats(fast, 800);
  EXPECT_NEAR(a.contrast, 1.0, 0.05);  // (the floor is fully developed speckle)
  EXPECT_GT(a.lag1, 0.3);  // (the window correlates neighbouring bins)
  // the background's residue (the flagged A-scans' mean less the B-scan's,
  // an eighth of the mirror's fringe) stands above the floor in both
  EXPECT_GT(a.ghost_db, a.mean_db + 10.0);
  EXPECT_NEAR(b.ghost_db, a.ghost_db, kGhostTol_db);
  // 8-bit output: the bins that the bound shows cannot rise above the
  // scale's 0 set so without drawing them, the same bytes as drawn
  auto bytes = [&](bool zero_bins, long* zeroed) {
    ProcessorConfig pc = c.pc;
    pc.noise_floor_zero_bins = zero_bins;
    AscanProcessor proc(c.sweep, pc);
    std::vector<std::uint8_t> u8(static_cast<size_t>(ascans) * depth);
    proc.Process(raw.data(), ascans, u8.data(), noise_only.data());
    *zeroed = proc.noise_floor_zero_bins();
    return u8;
  };
  long zeroed = -1, zeroed_off = -1;
  const std::vector<std::uint8_t> set = bytes(true, &zeroed), drawn_u8 = bytes(false, &zeroed_off);
  EXPECT_TRUE(set == drawn_u8);
  EXPECT_EQ(zeroed_off, 0);
  EXPECT_GT(zeroed, 700L * depth / 2);  // (the default floor: about 16 dB below the scale's 0; 86-93 % here)
  // too few flagged A-scans in a B-scan: all transformed
  std::vector<std::uint8_t> few(ascans, 0);
  std::fill(few.begin(), few.begin() + AscanProcessor::kMinNoiseOnly - 1, 1);
  long drawn_few = -1;
  EXPECT_TRUE(process(true, few.data(), &drawn_few) == full);
  EXPECT_EQ(drawn_few, 0);
}
INSTANTIATE_TEST_SUITE_P(OctPhysics, NoiseFloor,
                         ::testing::Values(std::make_tuple(0, 0.0), std::make_tuple(18, 0.0), std::make_tuple(0, 1.5)));

TEST(OctRaw, FileRoundTripsAndRejectsBadInput) {
  Chain c;
  const auto dir = std::filesystem::temp_directory_path() / "octsuture_oct_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "t.octraw").string();
  const ScanPattern p = ScanPattern::Region(1e-3, 2e-3, 1e-3, 2e-3, 3, 2);
  std::vector<std::uint16_t> b0(3 * c.sweep.k_samples), b1(b0.size());
  for (size_t i = 0; i < b0.size(); ++i) b0[i] = static_cast<std::uint16_t>(i % 4096), b1[i] = static_cast<std::uint16_t>((7 * i) % 4096);
  {
    RawWriter w(path, c.sweep, p);
    w.Write(0, b0.data(), 3);
    w.Write(1, b1.data(), 3);
    w.Close();
  }
  RawReplayScanner r(path);
  EXPECT_EQ(r.sweep().k_samples, c.sweep.k_samples);
  EXPECT_DOUBLE_EQ(r.sweep().depth_pixel_m, c.sweep.depth_pixel_m);
  int seen = 0;
  r.Acquire(p, [&](int b, const std::uint16_t* sp, int n, const std::uint8_t*) {
    ASSERT_EQ(n, 3);
    EXPECT_TRUE(std::equal(sp, sp + b0.size(), (b == 0 ? b0 : b1).begin()));
    ++seen;
  });
  EXPECT_EQ(seen, 2);
  // a different pattern, a truncated file, a foreign file: clear errors
  EXPECT_THROW(r.Acquire(ScanPattern::Region(0, 1e-3, 0, 1e-3, 3, 2), [](int, const std::uint16_t*, int, const std::uint8_t*) {}), std::runtime_error);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 100);
  try {
    RawReplayScanner(path).Acquire(p, [](int, const std::uint16_t*, int, const std::uint8_t*) {});
    ADD_FAILURE() << "truncated file accepted";
  } catch (const std::runtime_error& e) {
    // refused when opened: the file's length against the header's sizes
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  const std::string junk = (dir / "junk.octraw").string();
  std::FILE* f = std::fopen(junk.c_str(), "wb");
  std::fputs("NRRD0004\n", f);
  std::fclose(f);
  EXPECT_THROW(RawReplayScanner{junk}, std::runtime_error);
}

// A raw spectra file taken apart (magic, header length, JSON header, B-scans)
// and put together again with a changed header or data
struct RawParts {
  std::string magic, header, data;
  static RawParts Read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::uint32_t len = static_cast<unsigned char>(all[8]) | static_cast<unsigned char>(all[9]) << 8 |
                              static_cast<unsigned char>(all[10]) << 16 | static_cast<std::uint32_t>(static_cast<unsigned char>(all[11])) << 24;
    return {all.substr(0, 8), all.substr(12, len), all.substr(12 + len)};
  }
  void Write(const std::string& path) const {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    const std::uint32_t n = static_cast<std::uint32_t>(header.size());
    const char len[4] = {static_cast<char>(n), static_cast<char>(n >> 8), static_cast<char>(n >> 16), static_cast<char>(n >> 24)};
    o << magic;
    o.write(len, 4);
    o << header << data;
  }
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(OctRaw, HeadersAreCheckedBeforeAnythingIsAllocated) {
  Chain c;
  const auto dir = std::filesystem::temp_directory_path() / "octsuture_oct_raw_headers";
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "good.octraw").string(), bad = (dir / "bad.octraw").string();
  const ScanPattern p = ScanPattern::Region(1e-3, 2e-3, 1e-3, 2e-3, 3, 2);
  std::vector<std::uint16_t> spectra(3 * c.sweep.k_samples, 100);
  {
    RawWriter w(good, c.sweep, p);
    w.Write(0, spectra.data(), 3);
    w.Write(1, spectra.data(), 3);
    w.Close();
  }
  const RawParts parts = RawParts::Read(good);
  ASSERT_NO_THROW(RawReplayScanner{good});
  // each: a header value changed, and what the error must name
  const std::vector<std::tuple<const char*, nlohmann::json, std::vector<std::string>>> cases = {
      {"/sweep/k_samples", 1048576, {"sweep.k_samples", "65536", "1048576"}},  // was: 3.4 GB resident
      {"/sweep/k_samples", 2689, {"sweep.k_samples", "prime factor"}},         // was: 52 s planning
      {"/pattern/ascans", true, {"pattern.ascans", "integer", "true"}},        // was: read as 1
      {"/pattern/ascans", 2.5, {"pattern.ascans", "integer"}},
      {"/sweep/depth_pixel_m", -1, {"sweep.depth_pixel_m", "-1"}},
      {"/sweep/depth_pixel_m", 2e-6, {"sweep.depth_pixel_m", "does not follow"}},
      {"/sweep/adc_bits", 100, {"sweep.adc_bits", "[8, 16]", "100"}},
      {"/sweep/adc_bits", 0, {"sweep.adc_bits"}},
      {"/pattern/x0_m", nullptr, {"pattern.x0_m", "finite"}},
      {"/pattern/kind", "spiral", {"pattern.kind", "spiral"}},
      {"/pattern/bscans", 3, {"truncated", "3 B-scans"}},  // claims more than the file holds
  };
  for (const auto& [pointer, value, parts_named] : cases) {
    RawParts m = parts;
    nlohmann::json h = nlohmann::json::parse(m.header);
    h[nlohmann::json::json_pointer(pointer)] = value;
    m.header = h.dump();
    m.Write(bad);
    const std::string e = ErrorOf([&] { RawReplayScanner r(bad); });
    EXPECT_NE(e.find("bad.octraw"), std::string::npos) << pointer << ": " << e;
    for (const auto& part : parts_named) EXPECT_NE(e.find(part), std::string::npos) << pointer << " = " << value << ": " << e;
  }
  // trailing data
  RawParts longer = parts;
  longer.data += "xx";
  longer.Write(bad);
  EXPECT_NE(ErrorOf([&] { RawReplayScanner r(bad); }).find("trailing data"), std::string::npos);
  // every B-scan indexed 0: the other's data was never written (an uninitialised buffer downstream)
  RawParts twice = parts;
  const size_t record = 4 + 2 * 3 * static_cast<size_t>(c.sweep.k_samples);
  twice.data[record] = 0;  // the second B-scan's index, little-endian
  twice.Write(bad);
  const std::string e = ErrorOf([&] { RawReplayScanner(bad).Acquire(p, [](int, const std::uint16_t*, int, const std::uint8_t*) {}); });
  EXPECT_NE(e.find("B-scan index 0"), std::string::npos) << e;
  EXPECT_NE(e.find("again"), std::string::npos) << e;
}

TEST(OctNrrd, SizesAndValuesAreCheckedBeforeTheVolumeIsAllocated) {
  const auto dir = std::filesystem::temp_directory_path() / "octsuture_oct_nrrd_headers";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "v.nrrd").string();
  Volume8 v;
  v.depth = 4, v.ascans = 3, v.bscans = 2;
  v.depth_pixel_m = 5e-6;
  v.pattern = ScanPattern::Region(1e-3, 2e-3, 1e-3, 2e-3, 3, 2);
  v.voxels.assign(4 * 3 * 2, 7);
  WriteNrrd(path, v);
  ASSERT_NO_THROW(ReadNrrd(path));
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto mutant = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    const std::string p = (dir / "bad.nrrd").string();
    std::ofstream(p, std::ios::binary | std::ios::trunc) << t;
    return ErrorOf([&] { ReadNrrd(p); });
  };
  EXPECT_NE(mutant("sizes: 4 3 2", "sizes: 400000 3000 2000").find("bad sizes"), std::string::npos);
  EXPECT_NE(mutant("sizes: 4 3 2", "sizes: 4 3 200").find("truncated"), std::string::npos);
  EXPECT_NE(mutant("sizes: 4 3 2", "sizes: 4 3 1").find("trailing data"), std::string::npos);
  EXPECT_NE(mutant("octsuture_depth_pixel_m:=5e-06", "octsuture_depth_pixel_m:=nan").find("octsuture_depth_pixel_m"),
            std::string::npos);
  EXPECT_NE(mutant("\"ascans\":3", "\"ascans\":true").find("pattern.ascans"), std::string::npos);
}

// A scanner of one reflector per A-scan, its depth set by the A-scan's index.
class ReflectorScanner : public OctScanner {
 public:
  ReflectorScanner() : chain_(true, false) {}
  const SweepModel& sweep() const override { return chain_.sweep; }
  const ProcessorConfig& config() const { return chain_.pc; }
  void Acquire(const ScanPattern& p, const RawSink& sink) override {
    const int n = chain_.sweep.k_samples;
    std::vector<std::uint16_t> raw(static_cast<size_t>(p.ascans) * n);
    for (int b = 0; b < p.bscans; ++b) {
      for (int a = 0; a < p.ascans; ++a) {
        BeamEvents ev;
        ev.reflectors.push_back({(0.5e-3 + 20e-6 * ((a + 3 * b) % 50)), 0.3});
        chain_.synth->Synthesize(ev, static_cast<std::uint64_t>(b) * 1000 + a, *chain_.scratch, raw.data() + static_cast<size_t>(a) * n);
      }
      sink(b, raw.data(), p.ascans, nullptr);
    }
  }

 private:
  Chain chain_;
};

// ScanVolumeInto keeps a volume's storage from scan to scan (its pages are
// then not faulted in and zeroed again), grows it at least twofold, and
// gives the same voxels as a volume scanned afresh
TEST(OctVolume, StorageIsKeptAcrossScansAndTheVoxelsAreAFreshScans) {
  ReflectorScanner scanner;
  const ProcessorConfig& pc = scanner.config();
  const ScanPattern big = ScanPattern::Region(0.0, 1e-3, 0.0, 1e-3, 12, 6);
  const ScanPattern small = ScanPattern::Region(0.0, 1e-3, 0.0, 0.5e-3, 10, 4);
  const ScanPattern bigger = ScanPattern::Region(0.0, 1e-3, 0.0, 2e-3, 12, 9);
  Volume8 v;
  ScanVolumeInto(scanner, small, pc, Pose::Identity(), &v);
  const size_t first = v.voxels.capacity();
  ScanVolumeInto(scanner, big, pc, Pose::Identity(), &v);
  const size_t grown = v.voxels.capacity();
  EXPECT_GE(grown, 2 * first);
  const std::uint8_t* storage = v.voxels.data();
  for (const ScanPattern& p : {small, big, small}) {
    ScanVolumeInto(scanner, p, pc, Pose::Identity(), &v);
    EXPECT_EQ(v.voxels.data(), storage) << p.Describe();
    EXPECT_EQ(v.voxels.capacity(), grown) << p.Describe();
    const Volume8 fresh = ScanVolume(scanner, p, pc, Pose::Identity());
    ASSERT_EQ(v.voxels.size(), fresh.voxels.size()) << p.Describe();
    EXPECT_TRUE(std::equal(v.voxels.begin(), v.voxels.end(), fresh.voxels.begin())) << p.Describe();
    EXPECT_EQ(v.ascans, p.ascans);
    EXPECT_EQ(v.bscans, p.bscans);
  }
  ScanVolumeInto(scanner, bigger, pc, Pose::Identity(), &v);
  EXPECT_GE(v.voxels.capacity(), 2 * grown);
}

TEST(OctPattern, RejectsEmptyOrInvertedPatterns) {
  EXPECT_THROW(ScanPattern::Bscan(1e-3, 1e-3, 0.0, 0.0, 100), std::invalid_argument);
  EXPECT_THROW(ScanPattern::Bscan(1e-3, 1e-3, 0.0, 1e-3, 0), std::invalid_argument);
  EXPECT_THROW(ScanPattern::Region(2e-3, 1e-3, 0.0, 1e-3, 10, 10), std::invalid_argument);
  EXPECT_THROW(ScanPattern::Region(0.0, 1e-3, 0.0, 1e-3, 10, 0), std::invalid_argument);
  // a B-scan's A-scans run from one end of its line to the other
  const ScanPattern b = ScanPattern::Bscan(5e-3, 4e-3, 0.5 * M_PI, 2e-3, 21);
  EXPECT_LT((b.Lateral(0, 0) - Eigen::Vector2d(5e-3, 3e-3)).norm(), 1e-15);
  EXPECT_LT((b.Lateral(20, 0) - Eigen::Vector2d(5e-3, 5e-3)).norm(), 1e-15);
}

}  // namespace
}  // namespace octsuture::sim
