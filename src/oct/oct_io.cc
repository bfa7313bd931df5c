#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <png.h>
#include <nlohmann/json.hpp>

#include "octsuture/oct/oct.h"
#include "octsuture/output_file.h"

namespace octsuture {

// ---- scan patterns

ScanPattern ScanPattern::Volume(const Scenario::Oct& oct) {
  ScanPattern p;
  p.kind = Kind::kVolume;
  p.ascans = oct.samples.x();
  p.bscans = oct.samples.z();
  p.x0_m = 0.0;
  p.x1_m = oct.field_of_view_m.x();
  p.z0_m = 0.0;
  p.z1_m = oct.field_of_view_m.z();
  return p;
}

ScanPattern ScanPattern::Bscan(double x, double z, double angle, double length, int ascans) {
  if (!(length > 0.0) || !std::isfinite(x) || !std::isfinite(z) || !std::isfinite(angle))
    throw std::invalid_argument("B-scan pattern: the length must be positive and the position and angle finite (got length " +
                                std::to_string(length) + " m)");
  if (ascans < 1) throw std::invalid_argument("B-scan pattern: at least one A-scan");
  ScanPattern p;
  p.kind = Kind::kBscan;
  p.ascans = ascans;
  p.bscans = 1;
  p.x0_m = x;
  p.z0_m = z;
  p.angle_rad = angle;
  p.length_m = length;
  return p;
}

ScanPattern ScanPattern::Region(double x0, double x1, double z0, double z1, int ascans, int bscans) {
  if (!(x1 > x0) || !(z1 > z0))
    throw std::invalid_argument("region pattern: needs x0 < x1 and z0 < z1 (got x " + std::to_string(x0) + ".." +
                                std::to_string(x1) + " m, z " + std::to_string(z0) + ".." + std::to_string(z1) + " m)");
  if (ascans < 1 || bscans < 1) throw std::invalid_argument("region pattern: at least one A-scan and one B-scan");
  ScanPattern p;
  p.kind = Kind::kRegion;
  p.ascans = ascans;
  p.bscans = bscans;
  p.x0_m = x0;
  p.x1_m = x1;
  p.z0_m = z0;
  p.z1_m = z1;
  return p;
}

double ScanPattern::LateralStep_m() const {
  if (kind == Kind::kBscan) return ascans > 1 ? length_m / (ascans - 1) : 0.0;
  return ascans > 1 ? (x1_m - x0_m) / ascans : 0.0;
}

double ScanPattern::BscanStep_m() const { return kind == Kind::kBscan || bscans < 1 ? 0.0 : (z1_m - z0_m) / bscans; }

Eigen::Vector2d ScanPattern::Lateral(int a, int b) const {
  if (kind == Kind::kBscan) {
    const double s = (ascans > 1 ? static_cast<double>(a) / (ascans - 1) - 0.5 : 0.0) * length_m;
    return {x0_m + s * std::cos(angle_rad), z0_m + s * std::sin(angle_rad)};
  }
  // volume and region: voxel centres of a raster
  return {x0_m + (a + 0.5) * LateralStep_m(), z0_m + (b + 0.5) * BscanStep_m()};
}

std::string ScanPattern::Describe() const {
  std::ostringstream o;
  o << std::setprecision(6);
  if (kind == Kind::kBscan)
    o << "B-scan of " << ascans << " A-scans through (" << x0_m * 1e3 << ", " << z0_m * 1e3 << ") mm at "
      << angle_rad * 180.0 / M_PI << " deg, " << length_m * 1e3 << " mm long";
  else
    o << (kind == Kind::kVolume ? "volume" : "region") << " of " << bscans << " B-scans x " << ascans
      << " A-scans over x " << x0_m * 1e3 << ".." << x1_m * 1e3 << " mm, z " << z0_m * 1e3 << ".." << z1_m * 1e3
      << " mm";
  return o.str();
}

Eigen::Vector3d Volume8::PointO(double d, double a, double b) const {
  const Eigen::Vector2d l0 = pattern.Lateral(0, 0);
  if (pattern.kind == ScanPattern::Kind::kBscan) {
    const double s = pattern.LateralStep_m();
    const Eigen::Vector2d dir(std::cos(pattern.angle_rad), std::sin(pattern.angle_rad));
    const Eigen::Vector2d l = l0 + a * s * dir;
    return {l.x(), d * depth_pixel_m, l.y()};
  }
  return {l0.x() + a * pattern.LateralStep_m(), d * depth_pixel_m, l0.y() + b * pattern.BscanStep_m()};
}

namespace {

nlohmann::json PatternJson(const ScanPattern& p) {
  const char* kinds[] = {"volume", "bscan", "region"};
  return {{"kind", kinds[static_cast<int>(p.kind)]}, {"ascans", p.ascans}, {"bscans", p.bscans},
          {"x0_m", p.x0_m}, {"x1_m", p.x1_m}, {"z0_m", p.z0_m}, {"z1_m", p.z1_m},
          {"angle_rad", p.angle_rad}, {"length_m", p.length_m}};
}

// What a file's header may claim, checked before anything is allocated
constexpr int kMaxKSamples = 1 << 16;  // as the scenario's oct.sweep.k_samples
constexpr int kMaxAscans = 100000;     // as the scenario's oct.samples
constexpr int kMaxBscans = 100000;
constexpr int kMaxDepth = 100000;
constexpr double kMaxLateral_m = 1.0;  // a pattern's |x|, |z| and length

std::string Shown(const nlohmann::json& v) {
  const std::string t = v.dump();
  return t.size() > 40 ? t.substr(0, 40) + "…" : t;
}

const nlohmann::json& Member(const nlohmann::json& j, const std::string& prefix, const char* key) {
  if (!j.is_object()) throw std::runtime_error("'" + prefix + "' must be an object, got " + Shown(j));
  const auto it = j.find(key);
  if (it == j.end()) throw std::runtime_error("no key '" + prefix + key + "'");
  return *it;
}

// an integer (not a boolean, not a fraction) in [lo, hi]
int JsonInt(const nlohmann::json& j, const std::string& prefix, const char* key, long long lo, long long hi) {
  const nlohmann::json& v = Member(j, prefix, key);
  if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
    throw std::runtime_error("key '" + prefix + key + "': expected an integer in [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "], got " + Shown(v));
  return static_cast<int>(v.get<long long>());
}

// a finite number in [lo, hi]; above lo where open_lo
double JsonReal(const nlohmann::json& j, const std::string& prefix, const char* key, double lo, double hi,
                bool open_lo = false) {
  const nlohmann::json& v = Member(j, prefix, key);
  const double x = v.is_number() ? v.get<double>() : std::nan("");
  if (!std::isfinite(x) || x < lo || x > hi || (open_lo && x == lo)) {
    std::ostringstream range;
    range << (open_lo ? "(" : "[") << lo << ", " << hi << "]";
    throw std::runtime_error("key '" + prefix + key + "': expected a finite number in " + range.str() + ", got " +
                             Shown(v));
  }
  return x;
}

ScanPattern PatternFromJson(const nlohmann::json& j) {
  ScanPattern p;
  const nlohmann::json& kind = Member(j, "pattern.", "kind");
  const std::string k = kind.is_string() ? kind.get<std::string>() : Shown(kind);
  if (k != "volume" && k != "bscan" && k != "region")
    throw std::runtime_error("key 'pattern.kind': expected volume, bscan or region, got '" + k.substr(0, 40) + "'");
  p.kind = k == "volume" ? ScanPattern::Kind::kVolume : k == "bscan" ? ScanPattern::Kind::kBscan : ScanPattern::Kind::kRegion;
  p.ascans = JsonInt(j, "pattern.", "ascans", 1, kMaxAscans);
  p.bscans = JsonInt(j, "pattern.", "bscans", 1, kMaxBscans);
  p.x0_m = JsonReal(j, "pattern.", "x0_m", -kMaxLateral_m, kMaxLateral_m);
  p.x1_m = JsonReal(j, "pattern.", "x1_m", -kMaxLateral_m, kMaxLateral_m);
  p.z0_m = JsonReal(j, "pattern.", "z0_m", -kMaxLateral_m, kMaxLateral_m);
  p.z1_m = JsonReal(j, "pattern.", "z1_m", -kMaxLateral_m, kMaxLateral_m);
  p.angle_rad = JsonReal(j, "pattern.", "angle_rad", -8.0, 8.0);
  p.length_m = JsonReal(j, "pattern.", "length_m", 0.0, kMaxLateral_m);
  return p;
}

bool SamePattern(const ScanPattern& a, const ScanPattern& b) {
  return a.kind == b.kind && a.ascans == b.ascans && a.bscans == b.bscans && a.x0_m == b.x0_m && a.x1_m == b.x1_m &&
         a.z0_m == b.z0_m && a.z1_m == b.z1_m && a.angle_rad == b.angle_rad && a.length_m == b.length_m;
}

constexpr char kRawMagic[8] = {'O', 'C', 'T', 'R', 'A', 'W', '0', '1'};

void PutU32(std::ostream& o, std::uint32_t v) {
  const unsigned char b[4] = {static_cast<unsigned char>(v), static_cast<unsigned char>(v >> 8),
                              static_cast<unsigned char>(v >> 16), static_cast<unsigned char>(v >> 24)};
  o.write(reinterpret_cast<const char*>(b), 4);
}

bool GetU32(std::istream& in, std::uint32_t* v) {
  unsigned char b[4];
  if (!in.read(reinterpret_cast<char*>(b), 4)) return false;
  *v = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
  return true;
}

}  // namespace

// ---- raw spectra

struct RawWriter::Impl {
  std::unique_ptr<OutputFile> file;  // under a temporary name until Close
  std::ostream* out = nullptr;
  std::string path;
  int k_samples = 0, ascans = 0, bscans = 0;
  std::vector<unsigned char> buf;
};

RawWriter::RawWriter(const std::string& path, const SweepModel& sweep, const ScanPattern& pattern)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->file = std::make_unique<OutputFile>(path);
  impl_->out = &impl_->file->stream();
  impl_->k_samples = sweep.k_samples;
  impl_->ascans = pattern.ascans;
  impl_->bscans = pattern.bscans;
  const nlohmann::json h = {{"format", "octsuture raw spectra"},
                            {"version", 1},
                            {"sweep",
                             {{"k_samples", sweep.k_samples},
                              {"depth_pixel_m", sweep.depth_pixel_m},
                              {"k_centre_rad_m", sweep.k_centre_rad_m},
                              {"k_step_rad_m", sweep.k_step_rad_m},
                              {"nonlinearity", sweep.nonlinearity},
                              {"source_fwhm_k_rad_m", sweep.source_fwhm_k_rad_m},
                              {"adc_bits", sweep.adc_bits}}},
                            {"pattern", PatternJson(pattern)}};
  const std::string text = h.dump(1);
  impl_->out->write(kRawMagic, 8);
  PutU32(*impl_->out, static_cast<std::uint32_t>(text.size()));
  impl_->out->write(text.data(), static_cast<std::streamsize>(text.size()));
}

RawWriter::~RawWriter() = default;  // not closed: the partial recording is removed

void RawWriter::Write(int bscan, const std::uint16_t* spectra, int ascans) {
  Impl& I = *impl_;
  if (ascans != I.ascans) throw std::runtime_error(I.path + ": B-scan with " + std::to_string(ascans) + " A-scans, pattern has " + std::to_string(I.ascans));
  PutU32(*I.out, static_cast<std::uint32_t>(bscan));
  const size_t n = static_cast<size_t>(ascans) * I.k_samples;
  I.buf.resize(2 * n);
  for (size_t i = 0; i < n; ++i) {
    I.buf[2 * i] = static_cast<unsigned char>(spectra[i]);
    I.buf[2 * i + 1] = static_cast<unsigned char>(spectra[i] >> 8);
  }
  I.out->write(reinterpret_cast<const char*>(I.buf.data()), static_cast<std::streamsize>(I.buf.size()));
  I.file->Flush();
}

void RawWriter::Close() {
  impl_->file->Commit();
}

void RecordingScanner::Acquire(const ScanPattern& pattern, const RawSink& sink) {
  inner_->Acquire(pattern, [&](int b, const std::uint16_t* spectra, int ascans, const std::uint8_t* noise_only) {
    if (raw_) raw_->Write(b, spectra, ascans);
    sink(b, spectra, ascans, noise_only);
  });
}

RawReplayScanner::RawReplayScanner(const std::string& path) : path_(path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  char magic[8];
  if (!in.read(magic, 8) || std::memcmp(magic, kRawMagic, 8) != 0)
    throw std::runtime_error(path + ": not an octsuture raw spectra file (bad magic at byte 0)");
  std::uint32_t len = 0;
  if (!GetU32(in, &len) || len > (1u << 24)) throw std::runtime_error(path + ": bad header length at byte 8");
  std::string text(len, '\0');
  if (!in.read(text.data(), len)) throw std::runtime_error(path + ": header truncated (" + std::to_string(len) + " bytes expected at byte 12)");
  try {
    const nlohmann::json h = nlohmann::json::parse(text);
    const nlohmann::json& s = Member(h, "", "sweep");
    sweep_.k_samples = JsonInt(s, "sweep.", "k_samples", 16, kMaxKSamples);
    if (!FftFriendlyLength(sweep_.k_samples))
      throw std::runtime_error("key 'sweep.k_samples': " + std::to_string(sweep_.k_samples) +
                               " has a prime factor above 7 (its FFT would be planned for minutes)");
    sweep_.k_centre_rad_m = JsonReal(s, "sweep.", "k_centre_rad_m", 0.0, 1e9, true);
    sweep_.k_step_rad_m = JsonReal(s, "sweep.", "k_step_rad_m", 0.0, 1e9, true);
    sweep_.depth_pixel_m = JsonReal(s, "sweep.", "depth_pixel_m", 0.0, 1e-3, true);
    // the depth pixel follows from the sweep: π / (k_step · k_samples)
    const double expected = M_PI / (sweep_.k_step_rad_m * sweep_.k_samples);
    if (std::abs(sweep_.depth_pixel_m - expected) > 1e-6 * expected)
      throw std::runtime_error("key 'sweep.depth_pixel_m': " + Shown(s.at("depth_pixel_m")) +
                               " does not follow from the sweep (pi / (k_step_rad_m * k_samples) = " +
                               Shown(nlohmann::json(expected)) + ")");
    sweep_.nonlinearity = JsonReal(s, "sweep.", "nonlinearity", -0.2, 0.2);
    sweep_.source_fwhm_k_rad_m = JsonReal(s, "sweep.", "source_fwhm_k_rad_m", 0.0, 1e9, true);
    sweep_.adc_bits = JsonInt(s, "sweep.", "adc_bits", 8, 16);
    pattern_ = PatternFromJson(Member(h, "", "pattern"));
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": header: " + e.what());
  }
  data_offset_ = 12 + len;
  // the file's length against what the header claims, before any buffer is sized from it
  const std::uint64_t record = 4 + 2ull * pattern_.ascans * sweep_.k_samples;
  const std::uint64_t want = data_offset_ + record * pattern_.bscans;
  std::error_code ec;
  const std::uint64_t have = std::filesystem::file_size(path, ec);
  if (ec) throw std::runtime_error(path + ": cannot read its size: " + ec.message());
  if (have != want)
    throw std::runtime_error(path + ": " + std::to_string(have) + " bytes, " +
                             (have < want ? "truncated: " : "trailing data: ") + "the header's " +
                             std::to_string(pattern_.bscans) + " B-scans of " + std::to_string(pattern_.ascans) + " × " +
                             std::to_string(sweep_.k_samples) + " samples make " + std::to_string(want));
}

RawReplayScanner::~RawReplayScanner() = default;

void RawReplayScanner::Acquire(const ScanPattern& pattern, const RawSink& sink) {
  if (!SamePattern(pattern, pattern_))
    throw std::runtime_error(path_ + ": replay of a different pattern than recorded (" + pattern_.Describe() + ")");
  std::ifstream in(path_, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(data_offset_));
  const size_t n = static_cast<size_t>(pattern_.ascans) * sweep_.k_samples;
  std::vector<unsigned char> buf(2 * n);
  std::vector<std::uint16_t> spectra(n);
  std::vector<std::streamoff> first_at(pattern_.bscans, -1);  // each B-scan once
  for (int b = 0; b < pattern_.bscans; ++b) {
    std::uint32_t index = 0;
    const std::streamoff at = in.tellg();
    if (!GetU32(in, &index) || !in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(buf.size())))
      throw std::runtime_error(path_ + ": truncated at B-scan " + std::to_string(b) + " (byte " + std::to_string(at) + ")");
    if (index >= static_cast<std::uint32_t>(pattern_.bscans))
      throw std::runtime_error(path_ + ": B-scan index " + std::to_string(index) + " out of range at byte " + std::to_string(at));
    if (first_at[index] >= 0)
      throw std::runtime_error(path_ + ": B-scan index " + std::to_string(index) + " at byte " + std::to_string(at) +
                               " again (first at byte " + std::to_string(first_at[index]) + "); each B-scan once");
    first_at[index] = at;
    for (size_t i = 0; i < n; ++i) spectra[i] = static_cast<std::uint16_t>(buf[2 * i] | (buf[2 * i + 1] << 8));
    sink(static_cast<int>(index), spectra.data(), pattern_.ascans, nullptr);
  }
}

// ---- NRRD

void WriteNrrd(const std::string& path, const Volume8& v) {
  OutputFile file(path);
  std::ostream& o = file.stream();
  // axis directions in W, mm per voxel
  const Eigen::Matrix3d R = v.X_WO.linear();
  const Eigen::Vector3d p0 = v.PointO(0, 0, 0);
  const Eigen::Vector3d dd = v.PointO(1, 0, 0) - p0, da = v.PointO(0, 1, 0) - p0, db = v.PointO(0, 0, 1) - p0;
  auto vec = [&](const Eigen::Vector3d& d_O) {
    const Eigen::Vector3d w = R * d_O * 1e3;
    std::ostringstream s;
    s << std::setprecision(12) << "(" << w.x() << "," << w.y() << "," << w.z() << ")";
    return s.str();
  };
  const Eigen::Vector3d origin = v.X_WO * p0 * 1e3;
  Eigen::Vector3d bdir = db;
  if (v.bscans == 1) bdir = R.transpose() * (R * da).cross(R * dd).normalized() * 1e-6;  // any third direction
  o << "NRRD0004\n# octsuture OCT volume: axes depth, A-scan, B-scan; space W (robot base), mm\n"
    << "type: uint8\ndimension: 3\nspace dimension: 3\n"
    << "sizes: " << v.depth << " " << v.ascans << " " << v.bscans << "\n"
    << "space directions: " << vec(dd) << " " << vec(da) << " " << vec(bdir) << "\n"
    << "space origin: (" << std::setprecision(12) << origin.x() << "," << origin.y() << "," << origin.z() << ")\n"
    << "space units: \"mm\" \"mm\" \"mm\"\n"
    << "kinds: domain domain domain\nendian: little\nencoding: raw\n"
    << "octsuture_depth_pixel_m:=" << std::setprecision(12) << v.depth_pixel_m << "\n"
    << "octsuture_pattern:=" << PatternJson(v.pattern).dump() << "\n";
  o << "octsuture_X_WO:=";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) o << std::setprecision(17) << v.X_WO.matrix()(r, c) << (r == 2 && c == 3 ? "" : " ");
  o << "\n\n";
  o.write(reinterpret_cast<const char*>(v.voxels.data()), static_cast<std::streamsize>(v.voxels.size()));
  file.Commit();
}

Volume8 ReadNrrd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  if (!std::getline(in, line) || line.rfind("NRRD", 0) != 0) throw std::runtime_error(path + ": not a NRRD file (line 1)");
  Volume8 v;
  int lineno = 1;
  bool sizes = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) break;
    if (line[0] == '#') continue;
    auto value = [&](const char* key) -> std::string {
      const std::string k = key;
      return line.rfind(k, 0) == 0 ? line.substr(k.size()) : std::string("\x01");
    };
    std::string s;
    if ((s = value("type: ")) != "\x01" && s != "uint8" && s != "unsigned char")
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": type '" + s + "' (only uint8 volumes are read)");
    if ((s = value("encoding: ")) != "\x01" && s != "raw")
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": encoding '" + s + "' (only raw is read)");
    const std::string at = path + ":" + std::to_string(lineno) + ": ";
    if ((s = value("sizes: ")) != "\x01") {
      std::istringstream is(s);
      std::string rest;
      if (!(is >> v.depth >> v.ascans >> v.bscans) || (is >> rest) || v.depth < 1 || v.ascans < 1 || v.bscans < 1 ||
          v.depth > kMaxDepth || v.ascans > kMaxAscans || v.bscans > kMaxBscans)
        throw std::runtime_error(at + "bad sizes '" + s.substr(0, 60) + "' (three counts, depth ≤ " +
                                 std::to_string(kMaxDepth) + ", A-scans ≤ " + std::to_string(kMaxAscans) +
                                 ", B-scans ≤ " + std::to_string(kMaxBscans) + ")");
      sizes = true;
    }
    if ((s = value("octsuture_depth_pixel_m:=")) != "\x01") {
      char* end = nullptr;
      v.depth_pixel_m = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end != '\0' || !std::isfinite(v.depth_pixel_m) || v.depth_pixel_m <= 0.0 ||
          v.depth_pixel_m > 1e-3)
        throw std::runtime_error(at + "octsuture_depth_pixel_m '" + s.substr(0, 40) + "' (a number in (0, 1e-3] m)");
    }
    if ((s = value("octsuture_pattern:=")) != "\x01") {
      try {
        v.pattern = PatternFromJson(nlohmann::json::parse(s));
      } catch (const std::exception& e) {
        throw std::runtime_error(at + "octsuture_pattern: " + e.what());
      }
    }
    if ((s = value("octsuture_X_WO:=")) != "\x01") {
      std::istringstream is(s);
      Eigen::Matrix<double, 3, 4> M;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
          if (!(is >> M(r, c))) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad octsuture_X_WO");
      v.X_WO.linear() = M.leftCols<3>();
      v.X_WO.translation() = M.col(3);
    }
  }
  if (!sizes) throw std::runtime_error(path + ": no 'sizes' field in the header");
  // the data's length against the sizes, before the volume is allocated
  const std::uint64_t want = static_cast<std::uint64_t>(v.depth) * v.ascans * v.bscans;
  const std::streamoff header_end = in.tellg();
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  if (ec || header_end < 0) throw std::runtime_error(path + ": cannot read its size");
  const std::uint64_t have = size - static_cast<std::uint64_t>(header_end);
  if (have != want)
    throw std::runtime_error(path + ": " + std::to_string(have) + " data bytes after the header, sizes " +
                             std::to_string(v.depth) + " × " + std::to_string(v.ascans) + " × " +
                             std::to_string(v.bscans) + " make " + std::to_string(want) +
                             (have < want ? " (truncated)" : " (trailing data)"));
  v.voxels.resize(static_cast<size_t>(want));
  if (!in.read(reinterpret_cast<char*>(v.voxels.data()), static_cast<std::streamsize>(v.voxels.size())))
    throw std::runtime_error(path + ": data truncated (" + std::to_string(v.voxels.size()) + " bytes expected)");
  return v;
}

// ---- pictures

namespace {

void AppendPngBytes(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}

void WritePng(const std::string& path, const std::uint8_t* pixels, int rows, int cols, int channels) {
  std::string bytes;  // encoded in memory, then written through an OutputFile
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error(path + ": PNG encoding failed");
  }
  png_set_write_fn(png, &bytes, AppendPngBytes, nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(cols), static_cast<png_uint_32>(rows), 8,
               channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int r = 0; r < rows; ++r)
    png_write_row(png, const_cast<png_bytep>(pixels + static_cast<size_t>(r) * cols * channels));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  WriteFileAtomically(path, bytes);
}

}  // namespace

void WritePngGray(const std::string& path, const std::uint8_t* pixels, int rows, int cols) {
  WritePng(path, pixels, rows, cols, 1);
}

void WritePngRgb(const std::string& path, const std::uint8_t* rgb, int rows, int cols) {
  WritePng(path, rgb, rows, cols, 3);
}

std::vector<std::uint8_t> BscanImage(const Volume8& v, int b) {
  std::vector<std::uint8_t> img(static_cast<size_t>(v.depth) * v.ascans);
  for (int a = 0; a < v.ascans; ++a)
    for (int d = 0; d < v.depth; ++d) img[static_cast<size_t>(d) * v.ascans + a] = v.at(d, a, b);
  return img;
}

std::vector<std::uint8_t> DepthMip(const Volume8& v, int d0, int d1) {
  if (d1 < 0 || d1 > v.depth) d1 = v.depth;
  std::vector<std::uint8_t> img(static_cast<size_t>(v.bscans) * v.ascans, 0);
  for (int b = 0; b < v.bscans; ++b)
    for (int a = 0; a < v.ascans; ++a) {
      std::uint8_t m = 0;
      const std::uint8_t* col = v.voxels.data() + (static_cast<size_t>(b) * v.ascans + a) * v.depth;
      for (int d = d0; d < d1; ++d) m = std::max(m, col[d]);
      img[static_cast<size_t>(b) * v.ascans + a] = m;
    }
  return img;
}

}  // namespace octsuture
