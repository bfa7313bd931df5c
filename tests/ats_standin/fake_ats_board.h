// The fake board behind the stand-in ATS-SDK header: it records every call
// in order and fills posted buffers with a known ramp of 12-bit codes
// (record r, sample k: (7 r + k) mod 4096, in the upper bits), with faults.
#pragma once

#include <deque>
#include <string>
#include <vector>

#include "AlazarApi.h"

namespace fake_ats {

struct Board {
  bool present = true;
  std::vector<std::string> calls;
  U32 clock_source = 0, flags = 0, samples_per_record = 0, records_per_buffer = 0, records_per_acquisition = 0;
  std::deque<void*> posted;
  U32 buffer_bytes = 0;
  bool armed = false, started = false;
  int filled = 0;
  int timeout_after = -1;   // buffers filled before every wait times out
  int overflow_after = -1;  // before the board overflows
};
Board& board();
void Reset();
inline uint16_t Code(int record, int sample) { return static_cast<uint16_t>((7 * record + sample) % 4096); }

}  // namespace fake_ats
