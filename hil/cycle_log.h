// The EGM link's log: one fixed-size record per cycle (what the controller
// measured, what was commanded, its states) and one per event (activation,
// a refusal, a stop, each with its reason), written as they happen through
// an OutputFile (under NAME.partial until closed: a crash keeps what was
// written, and the reader reads either).  Little-endian binary; ReadCycleLog
// checks it whole and `octsuture egm-log FILE` prints it as CSV.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace octsuture {
class OutputFile;
}

namespace octsuture::hil {

enum class CycleEvent : uint8_t {
  kCycle = 0,       // a controller message answered with a command
  kActivate,        // the first message of a motion: the command is the measured position
  kStale,           // a message older than one answered (reordered or repeated): not answered
  kGap,             // messages missing before this one (their count in `count`)
  kBadMessage,      // a datagram that is not a valid EgmRobot: not answered
  kRefused,         // a command the supervisor refused: not sent
  kWatchdog,        // no valid message for the watchdog's time: hold, stop
  kControllerStop,  // motors, EGM or RAPID not running: no further commands
  kSequenceReset,   // the controller's count started over: stop
  kTracking,        // measured too far from commanded: hold, stop
  kOperatorStop,    // the operator stopped the motion: hold, stop
  kHold,            // the hold command sent (the last measured position)
  kDone,            // the motion's end reached and settled
  kError,           // anything else that ended a motion (the reason says)
  kNote,            // what the link says of itself (its scheduling)
};
constexpr int kCycleEventCount = 15;
const char* CycleEventName(CycleEvent e);  // cycle, activate, stale, …

struct CycleRecord {
  double t_s = 0.0;     // since the log was opened (steady clock)
  uint32_t seqno = 0;   // the controller's message it answers (events: the last one)
  uint32_t tm_ms = 0;   // that message's clock
  uint32_t count = 0;   // the setpoint sent (cycles), or how many messages a gap lost
  CycleEvent event = CycleEvent::kCycle;
  uint8_t motors = 0, mci = 0, rapid = 0;  // EgmMotors, EgmMci, EgmRapid as on the wire
  std::array<double, 6> measured_deg{};
  std::array<double, 6> commanded_deg{};
  char reason[64] = {};  // events: why (cut to 63 bytes)
};
constexpr size_t kCycleRecordBytes = 8 + 4 + 4 + 4 + 4 + 48 + 48 + 64;  // 184

class CycleLogWriter {
 public:
  explicit CycleLogWriter(const std::string& path);  // throws naming the file
  ~CycleLogWriter();                                 // not closed: what was written stays under NAME.partial
  void Write(const CycleRecord& r);                  // buffered; no allocation
  void Close();                                      // flushed, checked, renamed into place
  const std::string& path() const;

 private:
  std::unique_ptr<OutputFile> file_;
};

// Every record, checked: the header, a whole number of records, known events,
// finite joints.  Throws std::runtime_error naming the file and the offset.
std::vector<CycleRecord> ReadCycleLog(const std::string& path);
// The records as CSV, one line each, with a header line.
std::string CycleLogCsv(const std::vector<CycleRecord>& records);

}  // namespace octsuture::hil
