// The digitizer on an AlazarTech board through its ATS-SDK: NPT streaming
// on the swept laser's k-clock (an external clock, AC-coupled), one record
// per external trigger (the sweep's start), channel A.  Built only where
// the SDK's AlazarApi.h is found (OCTSUTURE_HAVE_ATS); its test builds it
// against a stand-in header and a fake board (tests/ats_standin/).
#pragma once

#include <cstdint>
#include <string>

#include "hil/digitizer.h"

namespace octsuture::hil {

struct AlazarOptions {
  uint32_t system_id = 1, board_id = 1;
  uint32_t trigger_level = 160;  // the external trigger's level, 0 … 255 (128: 0 V)
};

class AlazarDigitizer : public Digitizer {
 public:
  // throws std::runtime_error when no board answers at system_id/board_id
  explicit AlazarDigitizer(const AlazarOptions& options);
  ~AlazarDigitizer() override;
  std::string Describe() const override;
  void Configure(const DigitizerSetup& setup) override;
  void Post(uint16_t* buffer) override;
  void Start() override;
  BufferWait Wait(uint16_t* buffer, double timeout_s, std::string* why) override;
  void Abort() override;

 private:
  void* board_ = nullptr;
  AlazarOptions options_;
  DigitizerSetup setup_;
  bool armed_ = false;  // AlazarBeforeAsyncRead done, not yet aborted
};

}  // namespace octsuture::hil
