// A stand-in for AlazarTech's ATS-SDK header, for the tests alone: the
// types, constants and functions hil/alazar_digitizer.cc uses, declared with
// the SDK's documented signatures and values, so that the acquisition code
// compiles and runs against a fake board (fake_ats_board.cc) where no SDK
// is installed.  The real header comes with the SDK.
#ifndef OCTSUTURE_ATS_STANDIN_ALAZARAPI_H
#define OCTSUTURE_ATS_STANDIN_ALAZARAPI_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef uint8_t U8;
typedef uint16_t U16;
typedef uint32_t U32;
typedef void* HANDLE;

typedef enum RETURN_CODE {
  ApiSuccess = 512,
  ApiFailed = 513,
  ApiInvalidHandle = 572,
  ApiWaitTimeout = 579,
  ApiBufferOverflow = 582,
  ApiInvalidBuffer = 583,
} RETURN_CODE;

// clock
#define EXTERNAL_CLOCK_AC 0x00000005
#define SAMPLE_RATE_USER_DEF 0x00000040
#define CLOCK_EDGE_RISING 0x00000000
// input
#define CHANNEL_A 0x00000001
#define DC_COUPLING 0x00000002
#define INPUT_RANGE_PM_400_MV 0x00000007
#define IMPEDANCE_50_OHM 0x00000002
// trigger
#define TRIG_ENGINE_OP_J 0x00000000
#define TRIG_ENGINE_J 0x00000000
#define TRIG_ENGINE_K 0x00000001
#define TRIG_EXTERNAL 0x00000002
#define TRIG_DISABLE 0x00000003
#define TRIGGER_SLOPE_POSITIVE 0x00000001
#define ETR_5V 0x00000000
// AutoDMA
#define ADMA_EXTERNAL_STARTCAPTURE 0x00000001
#define ADMA_NPT 0x00000200

HANDLE AlazarGetBoardBySystemID(U32 systemId, U32 boardId);
RETURN_CODE AlazarSetCaptureClock(HANDLE handle, U32 source, U32 sampleRateIdOrValue, U32 edgeId, U32 decimation);
RETURN_CODE AlazarInputControlEx(HANDLE handle, U32 channel, U32 couplingId, U32 rangeId, U32 impedanceId);
RETURN_CODE AlazarSetTriggerOperation(HANDLE handle, U32 TriggerOperation, U32 TriggerEngine1, U32 Source1, U32 Slope1,
                                      U32 Level1, U32 TriggerEngine2, U32 Source2, U32 Slope2, U32 Level2);
RETURN_CODE AlazarSetExternalTrigger(HANDLE handle, U32 couplingId, U32 rangeId);
RETURN_CODE AlazarSetTriggerTimeOut(HANDLE handle, U32 timeout_ticks);
RETURN_CODE AlazarSetRecordSize(HANDLE handle, U32 preTriggerSamples, U32 postTriggerSamples);
RETURN_CODE AlazarBeforeAsyncRead(HANDLE handle, U32 channelSelect, long transferOffset, U32 transferLength,
                                  U32 recordsPerBuffer, U32 recordsPerAcquisition, U32 flags);
RETURN_CODE AlazarPostAsyncBuffer(HANDLE handle, void* buffer, U32 bufferLength_bytes);
RETURN_CODE AlazarStartCapture(HANDLE handle);
RETURN_CODE AlazarWaitAsyncBufferComplete(HANDLE handle, void* buffer, U32 timeout_ms);
RETURN_CODE AlazarAbortAsyncRead(HANDLE handle);
const char* AlazarErrorToText(RETURN_CODE code);

#ifdef __cplusplus
}
#endif

#endif
