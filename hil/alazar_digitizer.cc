#include "hil/alazar_digitizer.h"

#include <cmath>
#include <stdexcept>

#include <AlazarApi.h>

namespace octsuture::hil {

namespace {
// the call's name and the board's own text for a failure
void Check(RETURN_CODE rc, const char* call) {
  if (rc != ApiSuccess)
    throw std::runtime_error(std::string("AlazarTech digitizer: ") + call + " failed: " + AlazarErrorToText(rc) +
                             " (" + std::to_string(static_cast<int>(rc)) + ")");
}
}  // namespace

AlazarDigitizer::AlazarDigitizer(const AlazarOptions& options) : options_(options) {
  if (options.trigger_level > 255) throw std::invalid_argument("AlazarTech digitizer: the trigger level must be 0 … 255");
  board_ = AlazarGetBoardBySystemID(options.system_id, options.board_id);
  if (!board_)
    throw std::runtime_error("AlazarTech digitizer: no board at system " + std::to_string(options.system_id) +
                             ", board " + std::to_string(options.board_id));
}

AlazarDigitizer::~AlazarDigitizer() { Abort(); }

std::string AlazarDigitizer::Describe() const {
  return "AlazarTech board " + std::to_string(options_.system_id) + "/" + std::to_string(options_.board_id);
}

void AlazarDigitizer::Configure(const DigitizerSetup& s) {
  std::string why;
  if (!s.IsValid(&why)) throw std::runtime_error(why);
  Abort();  // (a previous acquisition's)
  setup_ = s;
  // the laser's k-clock drives the ADC: an external clock, sampling on its rising edge
  Check(AlazarSetCaptureClock(board_, EXTERNAL_CLOCK_AC, SAMPLE_RATE_USER_DEF, CLOCK_EDGE_RISING, 0), "AlazarSetCaptureClock");
  Check(AlazarInputControlEx(board_, CHANNEL_A, DC_COUPLING, INPUT_RANGE_PM_400_MV, IMPEDANCE_50_OHM), "AlazarInputControlEx");
  // a record per sweep: the external trigger on engine J, engine K unused
  Check(AlazarSetTriggerOperation(board_, TRIG_ENGINE_OP_J, TRIG_ENGINE_J, TRIG_EXTERNAL, TRIGGER_SLOPE_POSITIVE,
                                  options_.trigger_level, TRIG_ENGINE_K, TRIG_DISABLE, TRIGGER_SLOPE_POSITIVE, 128),
        "AlazarSetTriggerOperation");
  Check(AlazarSetExternalTrigger(board_, DC_COUPLING, ETR_5V), "AlazarSetExternalTrigger");
  Check(AlazarSetTriggerTimeOut(board_, 0), "AlazarSetTriggerTimeOut");  // wait for the trigger: never trigger by itself
  Check(AlazarSetRecordSize(board_, 0, static_cast<U32>(s.samples_per_record)), "AlazarSetRecordSize");
  Check(AlazarBeforeAsyncRead(board_, CHANNEL_A, 0, static_cast<U32>(s.samples_per_record),
                              static_cast<U32>(s.records_per_buffer),
                              static_cast<U32>(s.records_per_buffer) * static_cast<U32>(s.buffers),
                              ADMA_EXTERNAL_STARTCAPTURE | ADMA_NPT),
        "AlazarBeforeAsyncRead");
  armed_ = true;
}

void AlazarDigitizer::Post(uint16_t* buffer) {
  Check(AlazarPostAsyncBuffer(board_, buffer, static_cast<U32>(setup_.words() * sizeof(uint16_t))), "AlazarPostAsyncBuffer");
}

void AlazarDigitizer::Start() { Check(AlazarStartCapture(board_), "AlazarStartCapture"); }

BufferWait AlazarDigitizer::Wait(uint16_t* buffer, double timeout_s, std::string* why) {
  const double ms = std::ceil(std::max(0.0, timeout_s) * 1e3);
  const RETURN_CODE rc = AlazarWaitAsyncBufferComplete(board_, buffer, static_cast<U32>(std::min(ms, 4.0e9)));
  why->clear();
  if (rc == ApiSuccess) return BufferWait::kDone;
  *why = AlazarErrorToText(rc);
  if (rc == ApiWaitTimeout) return BufferWait::kTimeout;
  if (rc == ApiBufferOverflow) return BufferWait::kOverflow;
  return BufferWait::kFailed;
}

void AlazarDigitizer::Abort() {
  if (!armed_ || !board_) return;
  armed_ = false;
  AlazarAbortAsyncRead(board_);  // (its result changes nothing: the acquisition ends either way)
}

}  // namespace octsuture::hil
