// The bench's OCT path: a recording replayed through a board (its 12-bit
// codes in the upper bits of 16-bit words) and back through the same A-scan
// processor gives the same volume as the recording itself; a board that
// stops triggering or overflows refuses the scan, aborted and parked.
#include "hil/digitizer.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "octsuture/scenario.h"

namespace octsuture::hil {
namespace {

struct Recording {
  Recording() {
    const Scenario s = LoadScenario(ProjectPath("scenarios/default.yaml"));
    sweep = SweepModel::FromScenario(s.oct);
    config = ProcessorConfig::FromScenario(s.oct);
    pattern = ScanPattern::Region(-1e-3, 1e-3, -0.5e-3, 0.5e-3, 32, 6);
    // one file per test: ctest runs the tests side by side
    path = std::string(OCTSUTURE_BINARY_DIR) + "/digitizer_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".octraw";
    RawWriter w(path, sweep, pattern);
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, 30.0);
    std::vector<uint16_t> b(static_cast<size_t>(pattern.ascans) * sweep.k_samples);
    for (int bs = 0; bs < pattern.bscans; ++bs) {
      for (int a = 0; a < pattern.ascans; ++a)
        for (int k = 0; k < sweep.k_samples; ++k) {
          // a reflector at a depth that moves across the B-scan, on a DC level
          const double v = 2048.0 + 600.0 * sweep.Envelope(k) * std::cos(0.02 * (40 + a + 3 * bs) * k) + noise(rng);
          b[static_cast<size_t>(a) * sweep.k_samples + k] = static_cast<uint16_t>(std::clamp(v, 0.0, 4095.0));
        }
      w.Write(bs, b.data(), pattern.ascans);
    }
    w.Close();
  }
  SweepModel sweep;
  ProcessorConfig config;
  ScanPattern pattern;
  std::string path;
};

TEST(Digitizer, TheBoardsWordsHoldTheCodesInTheirUpperBits) {
  Recording rec;
  RawReplayScanner replay(rec.path);
  FakeScanWaveform galvo;
  galvo.Load(rec.pattern);
  SourceBoard board(&replay, &galvo);
  DigitizerSetup s{rec.sweep.k_samples, rec.pattern.ascans, rec.pattern.bscans, 12};
  board.Configure(s);
  std::vector<uint16_t> buf(s.words());
  board.Post(buf.data());
  board.Start();
  std::string why;
  ASSERT_EQ(board.Wait(buf.data(), 5.0, &why), BufferWait::kDone) << why;
  std::vector<uint16_t> first;
  replay.Acquire(rec.pattern, [&](int b, const uint16_t* sp, int ascans, const uint8_t*) {
    if (b == 0) first.assign(sp, sp + static_cast<size_t>(ascans) * rec.sweep.k_samples);
  });
  ASSERT_EQ(first.size(), buf.size());
  for (size_t i = 0; i < buf.size(); ++i) {
    ASSERT_EQ(buf[i] & 0xF, 0) << i;                 // the lower four bits clear
    ASSERT_EQ(buf[i] >> 4, first[i]) << i;           // the 12-bit code above them
  }
  board.Abort();
}

TEST(Digitizer, AReplayThroughTheBoardIsTheRecordingsVolume) {
  Recording rec;
  RawReplayScanner direct(rec.path);
  const Volume8 expected = ScanVolume(direct, rec.pattern, rec.config, Pose::Identity());
  const auto [lo, hi] = std::minmax_element(expected.voxels.begin(), expected.voxels.end());
  ASSERT_GT(*hi - *lo, 100);  // an image, not a blank
  RawReplayScanner replay(rec.path);
  FakeScanWaveform galvo;
  SourceBoard board(&replay, &galvo);
  DigitizerScanner bench(&board, &galvo, replay.sweep(), {});
  const Volume8 v = ScanVolume(bench, rec.pattern, rec.config, Pose::Identity());
  ASSERT_EQ(v.voxels.size(), expected.voxels.size());
  EXPECT_TRUE(std::equal(v.voxels.begin(), v.voxels.end(), expected.voxels.begin()));
  EXPECT_EQ(board.aborts(), 1);  // the acquisition ended by its abort
  EXPECT_FALSE(galvo.running());
}

TEST(Digitizer, ABoardThatStopsTriggeringRefusesTheScan) {
  Recording rec;
  RawReplayScanner replay(rec.path);
  FakeScanWaveform galvo;
  SourceBoardOptions stalls;
  stalls.stall_after_buffers = 2;
  SourceBoard board(&replay, &galvo, stalls);
  DigitizerScanner bench(&board, &galvo, replay.sweep(), {0.2, 4});
  int delivered = 0;
  try {
    bench.Acquire(rec.pattern, [&](int, const uint16_t*, int, const uint8_t*) { ++delivered; });
    ADD_FAILURE() << "no timeout";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("B-scan 3 of 6: timeout after 0.2 s (no trigger or k-clock?)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(delivered, 2);
  EXPECT_EQ(board.aborts(), 1);
  EXPECT_FALSE(galvo.running());
  // and the volume a procedure would scan is never made
  EXPECT_THROW(ScanVolume(bench, rec.pattern, rec.config, Pose::Identity()), std::runtime_error);
}

TEST(Digitizer, AHostThatDoesNotKeepUpOverflowsTheBoard) {
  Recording rec;
  RawReplayScanner replay(rec.path);
  FakeScanWaveform galvo;
  SourceBoardOptions no_memory;
  no_memory.memory_buffers = 0;
  SourceBoard board(&replay, &galvo, no_memory);
  DigitizerScanner bench(&board, &galvo, replay.sweep(), {2.0, 2});
  try {
    bench.Acquire(rec.pattern, [&](int, const uint16_t*, int, const uint8_t*) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a slow host
    });
    ADD_FAILURE() << "no overflow";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("overflow (the host did not keep up with the board)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(board.aborts(), 1);
  EXPECT_FALSE(galvo.running());
}

TEST(Digitizer, TheMirrorsRefuseAPatternPastTheirField) {
  Recording rec;
  RawReplayScanner replay(rec.path);
  FakeScanWaveform galvo(-0.5e-3, 0.5e-3, -0.5e-3, 0.5e-3);
  SourceBoard board(&replay, &galvo);
  DigitizerScanner bench(&board, &galvo, replay.sweep(), {});
  try {
    bench.Acquire(rec.pattern, [](int, const uint16_t*, int, const uint8_t*) {});
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("past the mirrors' field"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(galvo.running());
}

}  // namespace
}  // namespace octsuture::hil
