// The bench's OCT: the galvanometers' scan waveform and a digitizer that
// records one sweep per trigger on the laser's k-clock, behind the core's
// OctScanner.  A digitizer works as AlazarTech's boards do in "no
// pre-trigger" (NPT) streaming: configured for records (one sweep,
// samples_per_record samples) and buffers (records_per_buffer records: one
// B-scan); buffers are posted, the board fills them in posting order, the
// host waits for each in turn and posts it again; a buffer the board has
// no room for is an overflow, a trigger or clock that never comes a
// timeout; the acquisition is aborted on every way out.
//
// Samples are the board's: a b-bit code in the upper bits of each 16-bit
// word (word = code << (16 − b)).  DigitizerScanner turns them back into
// ADC counts for the same A-scan processor the simulated scanner feeds.
//
// Implementations: SourceBoard (below: a recording's replay, or the
// simulated scanner, in the board's format, with faults), and AlazarTech's
// ATS-SDK (alazar_digitizer.h, built where AlazarApi.h is found).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "octsuture/oct/oct.h"

namespace octsuture::hil {

struct DigitizerSetup {
  int samples_per_record = 0;  // one sweep: the sweep's k samples
  int records_per_buffer = 0;  // A-scans per B-scan
  int buffers = 0;             // B-scans in the acquisition
  int bits = 12;               // the ADC's resolution
  bool IsValid(std::string* why) const;
  size_t words() const { return static_cast<size_t>(samples_per_record) * records_per_buffer; }  // per buffer
};

enum class BufferWait { kDone, kTimeout, kOverflow, kFailed };
const char* BufferWaitName(BufferWait w);  // done | timeout | overflow | failed

class Digitizer {
 public:
  virtual ~Digitizer() = default;
  virtual std::string Describe() const = 0;
  // the acquisition's settings; throws std::runtime_error naming the setting
  // and the board's reason
  virtual void Configure(const DigitizerSetup& setup) = 0;
  // one buffer of setup.words() words, filled after those posted before it
  virtual void Post(uint16_t* buffer) = 0;
  virtual void Start() = 0;
  // waits for `buffer` (the oldest posted) to be filled; *why holds the board's reason otherwise
  virtual BufferWait Wait(uint16_t* buffer, double timeout_s, std::string* why) = 0;
  // ends the acquisition and gives every buffer back (harmless when none runs)
  virtual void Abort() = 0;
};

// The galvanometers: a pattern's raster, one trigger per A-scan.
class ScanWaveform {
 public:
  virtual ~ScanWaveform() = default;
  virtual void Load(const ScanPattern& pattern) = 0;  // throws naming what the scanner cannot reach
  virtual void Start() = 0;
  virtual void Stop() = 0;  // the mirrors parked (every way out)
};

// A stand-in for the galvanometers' driver: keeps the pattern (a SourceBoard
// reads it), refuses one past the mirrors' field [x0, x1] × [z0, z1] in O.
class FakeScanWaveform : public ScanWaveform {
 public:
  FakeScanWaveform(double x0_m = -1.0, double x1_m = 1.0, double z0_m = -1.0, double z1_m = 1.0)
      : x0_(x0_m), x1_(x1_m), z0_(z0_m), z1_(z1_m) {}
  void Load(const ScanPattern& pattern) override;
  void Start() override { running_ = true; }
  void Stop() override { running_ = false; }
  const ScanPattern& pattern() const { return pattern_; }
  bool running() const { return running_; }

 private:
  double x0_, x1_, z0_, z1_;
  ScanPattern pattern_;
  std::atomic<bool> running_{false};
};

struct DigitizerScannerOptions {
  double buffer_timeout_s = 2.0;  // a B-scan's wait
  int posted_buffers = 4;         // kept posted (at least 2)
};

// OctScanner over a scan waveform and a digitizer: each B-scan as its
// buffer completes, its codes turned into counts, to the sink; a timeout,
// an overflow or a failure aborts the acquisition, parks the mirrors and
// throws std::runtime_error naming the B-scan and the board's reason (the
// caller's volume is then never made: nothing half-processed is used).
class DigitizerScanner : public OctScanner {
 public:
  DigitizerScanner(Digitizer* board, ScanWaveform* galvo, const SweepModel& sweep, const DigitizerScannerOptions& options);
  const SweepModel& sweep() const override { return sweep_; }
  void Acquire(const ScanPattern& pattern, const RawSink& sink) override;

 private:
  Digitizer* board_;
  ScanWaveform* galvo_;
  SweepModel sweep_;
  DigitizerScannerOptions options_;
  std::vector<std::vector<uint16_t>> buffers_;
  std::vector<uint16_t> counts_;
};

// How a SourceBoard runs, and the faults it plays.
struct SourceBoardOptions {
  double sweep_rate_hz = 100e3;  // sweeps (A-scans) per second, as a swept source triggers (0: as fast as the source gives them)
  int memory_buffers = 8;        // the board's own memory, in buffers, holding sweeps until a buffer is posted
  int stall_after_buffers = -1;  // fault: no trigger after this many buffers (every wait then times out)
  // a source slower than real time (the simulated scanner) waits for the
  // host's next buffer rather than overflowing: it never runs ahead
  bool wait_for_host = false;
};

class SourceBoard : public Digitizer {
 public:
  SourceBoard(OctScanner* source, const FakeScanWaveform* galvo, const SourceBoardOptions& options = {});
  ~SourceBoard() override;
  std::string Describe() const override;
  void Configure(const DigitizerSetup& setup) override;
  void Post(uint16_t* buffer) override;
  void Start() override;
  BufferWait Wait(uint16_t* buffer, double timeout_s, std::string* why) override;
  void Abort() override;
  int aborts() const { return aborts_; }

 private:
  void Produce();
  OctScanner* source_;
  const FakeScanWaveform* galvo_;
  SourceBoardOptions options_;
  DigitizerSetup setup_;
  std::deque<std::vector<uint16_t>> memory_;  // sweeps held on the board, in the board's format
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<uint16_t*> posted_;  // waiting to be filled, in posting order
  std::deque<uint16_t*> filled_;  // filled, not yet waited for
  bool overflow_ = false, running_ = false, stop_ = false;
  std::string failure_;
  int produced_ = 0, aborts_ = 0;
  std::thread thread_;
};

}  // namespace octsuture::hil
