// The ATS-SDK acquisition (hil/alazar_digitizer.cc) against a stand-in
// header with the SDK's documented signatures and a fake board: the NPT
// sequence, the samples' format, and every way out aborting the read.
#include "hil/alazar_digitizer.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "fake_ats_board.h"

namespace octsuture::hil {
namespace {

SweepModel Sweep() {
  SweepModel s;
  s.k_samples = 64;
  s.adc_bits = 12;
  return s;
}
const ScanPattern kPattern = ScanPattern::Region(-1e-3, 1e-3, -1e-3, 1e-3, 8, 5);

long Index(const std::vector<std::string>& calls, const std::string& name, bool last = false) {
  const auto it = last ? std::find(calls.rbegin(), calls.rend(), name).base() - 1 : std::find(calls.begin(), calls.end(), name);
  return it - calls.begin();
}

TEST(AlazarDigitizer, StreamsInNptOnTheKClockAndAbortsAtTheEnd) {
  fake_ats::Reset();
  AlazarDigitizer board({});
  FakeScanWaveform galvo;
  DigitizerScanner scanner(&board, &galvo, Sweep(), {1.0, 3});
  int bscans = 0;
  scanner.Acquire(kPattern, [&](int b, const uint16_t* counts, int ascans, const uint8_t* noise_only) {
    EXPECT_EQ(b, bscans++);
    EXPECT_EQ(ascans, 8);
    EXPECT_EQ(noise_only, nullptr);  // a board cannot know
    for (int r = 0; r < ascans; ++r)
      for (int k = 0; k < 64; ++k) ASSERT_EQ(counts[r * 64 + k], fake_ats::Code(r, k)) << r << " " << k;
  });
  EXPECT_EQ(bscans, 5);
  const fake_ats::Board& f = fake_ats::board();
  EXPECT_EQ(f.clock_source, static_cast<U32>(EXTERNAL_CLOCK_AC));
  EXPECT_EQ(f.flags, static_cast<U32>(ADMA_EXTERNAL_STARTCAPTURE | ADMA_NPT));
  EXPECT_EQ(f.samples_per_record, 64u);
  EXPECT_EQ(f.records_per_buffer, 8u);
  EXPECT_EQ(f.records_per_acquisition, 40u);
  EXPECT_EQ(f.buffer_bytes, 64u * 8u * 2u);
  const auto& c = f.calls;
  // configured, then read armed, then at least two buffers posted before the capture starts
  EXPECT_LT(Index(c, "AlazarSetCaptureClock"), Index(c, "AlazarBeforeAsyncRead"));
  EXPECT_LT(Index(c, "AlazarSetRecordSize"), Index(c, "AlazarBeforeAsyncRead"));
  const long start = Index(c, "AlazarStartCapture");
  EXPECT_GE(std::count(c.begin(), c.begin() + start, std::string("AlazarPostAsyncBuffer")), 2);
  EXPECT_LT(Index(c, "AlazarBeforeAsyncRead"), Index(c, "AlazarPostAsyncBuffer"));
  EXPECT_EQ(std::count(c.begin(), c.end(), std::string("AlazarWaitAsyncBufferComplete")), 5);
  EXPECT_EQ(c.back(), "AlazarAbortAsyncRead");
  EXPECT_EQ(f.filled, 5);  // every wait in posting order (the fake refuses any other)
}

TEST(AlazarDigitizer, ATimeoutOrAnOverflowRefusesTheScanAndAbortsTheRead) {
  for (const bool overflow : {false, true}) {
    fake_ats::Reset();
    (overflow ? fake_ats::board().overflow_after : fake_ats::board().timeout_after) = 2;
    AlazarDigitizer board({});
    FakeScanWaveform galvo;
    DigitizerScanner scanner(&board, &galvo, Sweep(), {0.1, 2});
    int delivered = 0;
    try {
      scanner.Acquire(kPattern, [&](int, const uint16_t*, int, const uint8_t*) { ++delivered; });
      ADD_FAILURE() << "the scan went through";
    } catch (const std::runtime_error& e) {
      const std::string said = e.what();
      EXPECT_NE(said.find("AlazarTech board 1/1: B-scan 3 of 5"), std::string::npos) << said;
      EXPECT_NE(said.find(overflow ? "overflow" : "timeout"), std::string::npos) << said;
      EXPECT_NE(said.find(overflow ? "ApiBufferOverflow" : "ApiWaitTimeout"), std::string::npos) << said;
    }
    EXPECT_EQ(delivered, 2);
    EXPECT_EQ(fake_ats::board().calls.back(), "AlazarAbortAsyncRead");
    EXPECT_FALSE(fake_ats::board().armed);
    EXPECT_FALSE(galvo.running());
  }
}

TEST(AlazarDigitizer, NoBoardIsNamed) {
  fake_ats::Reset();
  fake_ats::board().present = false;
  try {
    AlazarDigitizer board({});
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no board at system 1, board 1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace octsuture::hil
