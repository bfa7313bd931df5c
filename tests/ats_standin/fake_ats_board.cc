#include "fake_ats_board.h"

#include <cstring>

namespace fake_ats {
Board& board() {
  static Board b;
  return b;
}
void Reset() { board() = Board{}; }
}  // namespace fake_ats

using fake_ats::board;

namespace {
RETURN_CODE Call(HANDLE h, const char* name) {
  board().calls.push_back(name);
  return h == &board() ? ApiSuccess : ApiInvalidHandle;
}
}  // namespace

extern "C" {

HANDLE AlazarGetBoardBySystemID(U32 systemId, U32 boardId) {
  board().calls.push_back("AlazarGetBoardBySystemID");
  return board().present && systemId == 1 && boardId == 1 ? &board() : nullptr;
}
RETURN_CODE AlazarSetCaptureClock(HANDLE h, U32 source, U32, U32, U32) {
  board().clock_source = source;
  return Call(h, "AlazarSetCaptureClock");
}
RETURN_CODE AlazarInputControlEx(HANDLE h, U32, U32, U32, U32) { return Call(h, "AlazarInputControlEx"); }
RETURN_CODE AlazarSetTriggerOperation(HANDLE h, U32, U32, U32, U32, U32, U32, U32, U32, U32) {
  return Call(h, "AlazarSetTriggerOperation");
}
RETURN_CODE AlazarSetExternalTrigger(HANDLE h, U32, U32) { return Call(h, "AlazarSetExternalTrigger"); }
RETURN_CODE AlazarSetTriggerTimeOut(HANDLE h, U32) { return Call(h, "AlazarSetTriggerTimeOut"); }
RETURN_CODE AlazarSetRecordSize(HANDLE h, U32, U32) { return Call(h, "AlazarSetRecordSize"); }
RETURN_CODE AlazarBeforeAsyncRead(HANDLE h, U32, long, U32 samples, U32 records, U32 total, U32 flags) {
  board().samples_per_record = samples;
  board().records_per_buffer = records;
  board().records_per_acquisition = total;
  board().flags = flags;
  board().armed = true;
  return Call(h, "AlazarBeforeAsyncRead");
}
RETURN_CODE AlazarPostAsyncBuffer(HANDLE h, void* buffer, U32 bytes) {
  if (!board().armed) return ApiFailed;
  board().posted.push_back(buffer);
  board().buffer_bytes = bytes;
  return Call(h, "AlazarPostAsyncBuffer");
}
RETURN_CODE AlazarStartCapture(HANDLE h) {
  board().started = true;
  return Call(h, "AlazarStartCapture");
}
RETURN_CODE AlazarWaitAsyncBufferComplete(HANDLE h, void* buffer, U32) {
  const RETURN_CODE rc = Call(h, "AlazarWaitAsyncBufferComplete");
  fake_ats::Board& b = board();
  if (rc != ApiSuccess || !b.started) return ApiFailed;
  if (b.posted.empty() || b.posted.front() != buffer) return ApiInvalidBuffer;  // not the oldest posted
  if (b.timeout_after >= 0 && b.filled >= b.timeout_after) return ApiWaitTimeout;
  if (b.overflow_after >= 0 && b.filled >= b.overflow_after) return ApiBufferOverflow;
  auto* words = static_cast<uint16_t*>(buffer);
  for (U32 r = 0; r < b.records_per_buffer; ++r)
    for (U32 k = 0; k < b.samples_per_record; ++k)
      words[r * b.samples_per_record + k] =
          static_cast<uint16_t>(fake_ats::Code(static_cast<int>(r), static_cast<int>(k)) << 4);
  b.posted.pop_front();
  ++b.filled;
  return ApiSuccess;
}
RETURN_CODE AlazarAbortAsyncRead(HANDLE h) {
  board().armed = board().started = false;
  board().posted.clear();
  return Call(h, "AlazarAbortAsyncRead");
}
const char* AlazarErrorToText(RETURN_CODE code) {
  switch (code) {
    case ApiSuccess: return "ApiSuccess";
    case ApiWaitTimeout: return "ApiWaitTimeout";
    case ApiBufferOverflow: return "ApiBufferOverflow";
    case ApiInvalidBuffer: return "ApiInvalidBuffer";
    case ApiInvalidHandle: return "ApiInvalidHandle";
    default: return "ApiFailed";
  }
}

}  // extern "C"
