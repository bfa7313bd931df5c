#include "hil/cycle_log.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "octsuture/output_file.h"

namespace octsuture::hil {

static_assert(std::endian::native == std::endian::little, "the log is written as the machine holds it: little-endian");

namespace {
constexpr char kMagic[16] = "OCTSUTURE-EGM-1";  // 15 characters and a NUL
constexpr size_t kMaxLogBytes = size_t{1} << 31;  // a day of cycles at 250 Hz is 4 GB: 2 GB is hours

template <class T>
void Put(char*& p, const T& v) {
  std::memcpy(p, &v, sizeof v);
  p += sizeof v;
}
template <class T>
void Get(const char*& p, T* v) {
  std::memcpy(v, p, sizeof *v);
  p += sizeof *v;
}
}  // namespace

const char* CycleEventName(CycleEvent e) {
  static const char* const names[kCycleEventCount] = {
      "cycle",          "activate",       "stale",    "gap",           "bad_message", "refused", "watchdog",
      "controller_stop", "sequence_reset", "tracking", "operator_stop", "hold",        "done",    "error",  "note"};
  const int i = static_cast<int>(e);
  return i < kCycleEventCount ? names[i] : "unknown";
}

CycleLogWriter::CycleLogWriter(const std::string& path) : file_(std::make_unique<OutputFile>(path)) {
  file_->stream().write(kMagic, sizeof kMagic);
  file_->Flush();
}
CycleLogWriter::~CycleLogWriter() {
  if (file_) {
    try {
      file_->Flush();  // kept under NAME.partial
    } catch (...) {
    }
  }
}
const std::string& CycleLogWriter::path() const { return file_->path(); }

void CycleLogWriter::Write(const CycleRecord& r) {
  char b[kCycleRecordBytes];
  char* p = b;
  Put(p, r.t_s);
  Put(p, r.seqno);
  Put(p, r.tm_ms);
  Put(p, r.count);
  const uint8_t bytes[4] = {static_cast<uint8_t>(r.event), r.motors, r.mci, r.rapid};
  Put(p, bytes);
  Put(p, r.measured_deg);
  Put(p, r.commanded_deg);
  std::memcpy(p, r.reason, sizeof r.reason);
  p[sizeof r.reason - 1] = '\0';
  file_->stream().write(b, sizeof b);
}

void CycleLogWriter::Close() {
  file_->Commit();
  file_.reset();
}

std::vector<CycleRecord> ReadCycleLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the EGM log");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<size_t>(in.tellg());
  if (size > kMaxLogBytes)
    throw std::runtime_error(path + ": " + std::to_string(size) + " bytes, more than an EGM log's limit of " +
                             std::to_string(kMaxLogBytes));
  in.seekg(0);
  char magic[sizeof kMagic];
  if (size < sizeof magic || !in.read(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    throw std::runtime_error(path + ": not an EGM log (its first 16 bytes are not '" + kMagic + "')");
  const size_t body = size - sizeof magic;
  if (body % kCycleRecordBytes != 0)
    throw std::runtime_error(path + ": " + std::to_string(body % kCycleRecordBytes) + " bytes after record " +
                             std::to_string(body / kCycleRecordBytes) + " do not make a whole record of " +
                             std::to_string(kCycleRecordBytes) + " (a log cut short?)");
  std::vector<CycleRecord> out;
  out.reserve(body / kCycleRecordBytes);
  char b[kCycleRecordBytes];
  for (size_t i = 0; i < body / kCycleRecordBytes; ++i) {
    const size_t offset = sizeof magic + i * kCycleRecordBytes;
    if (!in.read(b, sizeof b)) throw std::runtime_error(path + ": cannot read record " + std::to_string(i));
    CycleRecord r;
    const char* p = b;
    Get(p, &r.t_s);
    Get(p, &r.seqno);
    Get(p, &r.tm_ms);
    Get(p, &r.count);
    uint8_t bytes[4];
    Get(p, &bytes);
    Get(p, &r.measured_deg);
    Get(p, &r.commanded_deg);
    std::memcpy(r.reason, p, sizeof r.reason);
    auto bad = [&](const std::string& what) {
      return std::runtime_error(path + ": record " + std::to_string(i) + " (offset " + std::to_string(offset) +
                                "): " + what);
    };
    if (bytes[0] >= kCycleEventCount) throw bad("event " + std::to_string(bytes[0]) + " is not one the log knows");
    if (bytes[1] > 2 || bytes[2] > 3 || bytes[3] > 2) throw bad("a motor, EGM or RAPID state out of range");
    if (!std::isfinite(r.t_s) || r.t_s < 0.0) throw bad("its time is not a finite, non-negative number");
    for (int j = 0; j < 6; ++j)
      if (!std::isfinite(r.measured_deg[j]) || !std::isfinite(r.commanded_deg[j]))
        throw bad("joint " + std::to_string(j + 1) + " is not finite");
    if (r.reason[sizeof r.reason - 1] != '\0') throw bad("its reason is not ended");
    r.event = static_cast<CycleEvent>(bytes[0]);
    r.motors = bytes[1], r.mci = bytes[2], r.rapid = bytes[3];
    out.push_back(r);
  }
  return out;
}

std::string CycleLogCsv(const std::vector<CycleRecord>& records) {
  std::ostringstream o;
  o.precision(10);
  o << "t_s,event,seqno,tm_ms,count,motors,mci,rapid";
  for (int j = 1; j <= 6; ++j) o << ",measured_deg_" << j;
  for (int j = 1; j <= 6; ++j) o << ",commanded_deg_" << j;
  o << ",reason\n";
  for (const CycleRecord& r : records) {
    o << r.t_s << ',' << CycleEventName(r.event) << ',' << r.seqno << ',' << r.tm_ms << ',' << r.count << ','
      << int(r.motors) << ',' << int(r.mci) << ',' << int(r.rapid);
    for (const double v : r.measured_deg) o << ',' << v;
    for (const double v : r.commanded_deg) o << ',' << v;
    o << ',' << CsvField(r.reason) << '\n';
  }
  return o.str();
}

}  // namespace octsuture::hil
