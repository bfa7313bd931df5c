#include "hil/digitizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace octsuture::hil {

bool DigitizerSetup::IsValid(std::string* why) const {
  auto bad = [&](const std::string& w) {
    *why = "digitizer: " + w;
    return false;
  };
  if (samples_per_record < 16 || samples_per_record > 65536) return bad("samples per record must be 16 … 65536");
  if (records_per_buffer < 1 || records_per_buffer > 100000) return bad("records per buffer must be 1 … 100000");
  if (buffers < 1 || buffers > 100000) return bad("buffers per acquisition must be 1 … 100000");
  if (bits < 8 || bits > 16) return bad("the ADC's bits must be 8 … 16");
  if (words() > (size_t{1} << 28)) return bad("a buffer of " + std::to_string(words()) + " samples is more than 2^28");
  return true;
}

const char* BufferWaitName(BufferWait w) {
  switch (w) {
    case BufferWait::kDone: return "done";
    case BufferWait::kTimeout: return "timeout";
    case BufferWait::kOverflow: return "overflow";
    default: return "failed";
  }
}

void FakeScanWaveform::Load(const ScanPattern& p) {
  for (const int a : {0, std::max(0, p.ascans - 1)})
    for (const int b : {0, std::max(0, p.bscans - 1)}) {
      const Eigen::Vector2d xz = p.Lateral(a, b);
      if (!xz.allFinite() || xz.x() < x0_ || xz.x() > x1_ || xz.y() < z0_ || xz.y() > z1_) {
        std::ostringstream o;
        o << "scan waveform: the pattern (" << p.Describe() << ") reaches (" << xz.x() << ", " << xz.y()
          << ") m, past the mirrors' field [" << x0_ << ", " << x1_ << "] × [" << z0_ << ", " << z1_ << "] m";
        throw std::runtime_error(o.str());
      }
    }
  pattern_ = p;
}

DigitizerScanner::DigitizerScanner(Digitizer* board, ScanWaveform* galvo, const SweepModel& sweep,
                                   const DigitizerScannerOptions& options)
    : board_(board), galvo_(galvo), sweep_(sweep), options_(options) {
  if (options.posted_buffers < 2 || options.posted_buffers > 64)
    throw std::invalid_argument("digitizer: posted buffers must be 2 … 64 (NPT streaming keeps at least two)");
  if (!(options.buffer_timeout_s > 0.0 && options.buffer_timeout_s <= 600.0))
    throw std::invalid_argument("digitizer: a buffer's timeout must be in (0, 600] s");
}

void DigitizerScanner::Acquire(const ScanPattern& pattern, const RawSink& sink) {
  DigitizerSetup s;
  s.samples_per_record = sweep_.k_samples;
  s.records_per_buffer = pattern.ascans;
  s.buffers = pattern.bscans;
  s.bits = sweep_.adc_bits;
  std::string why;
  if (!s.IsValid(&why)) throw std::runtime_error(why + " (pattern " + pattern.Describe() + ")");
  const int n = std::min(options_.posted_buffers, pattern.bscans);
  buffers_.resize(static_cast<size_t>(n));
  for (auto& b : buffers_) b.resize(s.words());
  counts_.resize(s.words());
  // the acquisition aborted and the mirrors parked on every way out
  struct Ending {
    Digitizer* board;
    ScanWaveform* galvo;
    ~Ending() {
      try {
        board->Abort();
      } catch (...) {
      }
      try {
        galvo->Stop();
      } catch (...) {
      }
    }
  } ending{board_, galvo_};
  board_->Configure(s);
  galvo_->Load(pattern);
  for (auto& b : buffers_) board_->Post(b.data());
  board_->Start();
  galvo_->Start();
  const int shift = 16 - s.bits;
  for (int b = 0; b < pattern.bscans; ++b) {
    std::vector<uint16_t>& buf = buffers_[static_cast<size_t>(b % n)];
    const BufferWait w = board_->Wait(buf.data(), options_.buffer_timeout_s, &why);
    if (w != BufferWait::kDone) {
      std::ostringstream o;
      o << board_->Describe() << ": B-scan " << b + 1 << " of " << pattern.bscans << ": " << BufferWaitName(w);
      if (w == BufferWait::kTimeout) o << " after " << options_.buffer_timeout_s << " s (no trigger or k-clock?)";
      if (w == BufferWait::kOverflow) o << " (the host did not keep up with the board)";
      if (!why.empty()) o << ": " << why;
      o << "; the scan is refused";
      throw std::runtime_error(o.str());
    }
    for (size_t i = 0; i < counts_.size(); ++i) counts_[i] = static_cast<uint16_t>(buf[i] >> shift);
    sink(b, counts_.data(), pattern.ascans, nullptr);
    if (b + n < pattern.bscans) board_->Post(buf.data());
  }
}

// ---- SourceBoard

namespace {
struct Stopped {};  // ends the source's acquisition from inside its sink
}  // namespace

SourceBoard::SourceBoard(OctScanner* source, const FakeScanWaveform* galvo, const SourceBoardOptions& options)
    : source_(source), galvo_(galvo), options_(options) {
  if (!(options.sweep_rate_hz >= 0.0 && std::isfinite(options.sweep_rate_hz)) || options.memory_buffers < 0 ||
      options.memory_buffers > 1024)
    throw std::invalid_argument("source board: the sweep rate must be ≥ 0 and its memory 0 … 1024 buffers");
}

SourceBoard::~SourceBoard() { Abort(); }

std::string SourceBoard::Describe() const { return "source board"; }

void SourceBoard::Configure(const DigitizerSetup& setup) {
  std::string why;
  if (!setup.IsValid(&why)) throw std::runtime_error(why);
  if (running_) throw std::runtime_error("digitizer: configured while an acquisition runs");
  if (setup.samples_per_record != source_->sweep().k_samples)
    throw std::runtime_error("digitizer: " + std::to_string(setup.samples_per_record) +
                             " samples per record, but the source's sweep has " +
                             std::to_string(source_->sweep().k_samples));
  setup_ = setup;
  posted_.clear();
  filled_.clear();
  memory_.clear();
  overflow_ = stop_ = false;
  failure_.clear();
  produced_ = 0;
}

void SourceBoard::Post(uint16_t* buffer) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!memory_.empty()) {  // a sweep held on the board goes straight into it
    std::copy(memory_.front().begin(), memory_.front().end(), buffer);
    memory_.pop_front();
    filled_.push_back(buffer);
  } else {
    posted_.push_back(buffer);
  }
  changed_.notify_all();
}

void SourceBoard::Start() {
  if (running_) throw std::runtime_error("digitizer: started twice");
  running_ = true;
  stop_ = false;
  thread_ = std::thread([this] { Produce(); });
}

void SourceBoard::Produce() {
  const int shift = 16 - setup_.bits;
  const uint32_t top = (1u << setup_.bits) - 1;
  const auto t0 = std::chrono::steady_clock::now();
  long sweeps = 0;
  try {
    source_->Acquire(galvo_->pattern(), [&](int, const uint16_t* spectra, int ascans, const uint8_t*) {
      // the sweeps come at the source's rate
      sweeps += ascans;
      if (options_.sweep_rate_hz > 0.0)
        std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(static_cast<double>(sweeps) / options_.sweep_rate_hz)));
      std::unique_lock<std::mutex> lock(mutex_);
      if (stop_) throw Stopped{};
      if (options_.stall_after_buffers >= 0 && produced_ >= options_.stall_after_buffers) {
        changed_.wait(lock, [&] { return stop_; });  // no trigger comes
        throw Stopped{};
      }
      if (ascans != setup_.records_per_buffer) {
        failure_ = "the source gave " + std::to_string(ascans) + " records, not " + std::to_string(setup_.records_per_buffer);
        changed_.notify_all();
        throw Stopped{};
      }
      if (options_.wait_for_host) {
        changed_.wait(lock, [&] { return stop_ || !posted_.empty(); });
        if (stop_) throw Stopped{};
      }
      uint16_t* buf = nullptr;
      if (!posted_.empty() && memory_.empty()) {
        buf = posted_.front();
        posted_.pop_front();
      } else if (static_cast<int>(memory_.size()) < options_.memory_buffers) {
        memory_.emplace_back(setup_.words());
        buf = memory_.back().data();
      } else {
        overflow_ = true;  // the board's memory full: this and every later sweep lost
        changed_.notify_all();
        throw Stopped{};
      }
      const size_t n = setup_.words();
      for (size_t i = 0; i < n; ++i)
        buf[i] = static_cast<uint16_t>(std::min<uint32_t>(spectra[i], top) << shift);
      if (memory_.empty() || buf != memory_.back().data()) filled_.push_back(buf);
      ++produced_;
      changed_.notify_all();
    });
  } catch (const Stopped&) {
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_ = e.what();
    changed_.notify_all();
  }
}

BufferWait SourceBoard::Wait(uint16_t* buffer, double timeout_s, std::string* why) {
  std::unique_lock<std::mutex> lock(mutex_);
  why->clear();
  const bool ready = changed_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                       [&] { return !filled_.empty() || overflow_ || !failure_.empty(); });
  if (!filled_.empty()) {
    if (filled_.front() != buffer) {
      *why = "waited for a buffer out of posting order";
      return BufferWait::kFailed;
    }
    filled_.pop_front();
    return BufferWait::kDone;
  }
  if (overflow_) {
    *why = "a sweep came with no buffer posted, after " + std::to_string(produced_) + " buffers";
    return BufferWait::kOverflow;
  }
  if (!failure_.empty()) {
    *why = failure_;
    return BufferWait::kFailed;
  }
  (void)ready;
  *why = "no buffer completed, after " + std::to_string(produced_) + " buffers";
  return BufferWait::kTimeout;
}

void SourceBoard::Abort() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    changed_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  posted_.clear();
  filled_.clear();
  memory_.clear();
  if (running_) ++aborts_;
  running_ = false;
}

}  // namespace octsuture::hil
