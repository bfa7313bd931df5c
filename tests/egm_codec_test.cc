// The EGM messages against byte strings written by hand from the published
// field numbers (protobuf's wire format: a key is field << 3 | type, type 0
// a varint, 1 eight little-endian bytes, 2 a length and that many bytes;
// proto2's repeated doubles are not packed: one key per joint), so that what
// the link sends is what a controller decodes and what it reads is what a
// controller sends.
#include "hil/egm_codec.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "count_allocations.h"  // the codec's cycle allocates nothing

namespace octsuture::hil {
namespace {

using Bytes = std::vector<uint8_t>;

// key 0x09: EgmJoints.joints (field 1, eight bytes)
const Bytes kJoints = {
    0x09, 0, 0, 0, 0, 0, 0, 0xF0, 0x3F,     // 1.0
    0x09, 0, 0, 0, 0, 0, 0, 0x00, 0x40,     // 2.0
    0x09, 0, 0, 0, 0, 0, 0, 0xE0, 0x3F,     // 0.5
    0x09, 0, 0, 0, 0, 0, 0, 0xF0, 0xBF,     // -1.0
    0x09, 0, 0, 0, 0, 0, 0, 0x00, 0x00,     // 0.0
    0x09, 0, 0, 0, 0, 0, 0x80, 0x56, 0x40,  // 90.0
};
const std::array<double, 6> kJointsDeg = {1.0, 2.0, 0.5, -1.0, 0.0, 90.0};

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes b;
  for (const Bytes& p : parts) b.insert(b.end(), p.begin(), p.end());
  return b;
}

// EgmRobot: header {seqno 300, tm 1000, mtype DATA}, feedBack {joints},
// motorState ON, mciState RUNNING, mciConvergenceMet true, rapidExecState RUNNING
Bytes RobotBytes() {
  return Cat({{0x0A, 0x08, 0x08, 0xAC, 0x02, 0x10, 0xE8, 0x07, 0x18, 0x02},  // 1: header
              {0x12, 0x38, 0x0A, 0x36},                                      // 2: feedBack {1: joints {…}}
              kJoints,
              {0x22, 0x02, 0x08, 0x01},    // 4: motorState {state ON}
              {0x2A, 0x02, 0x08, 0x03},    // 5: mciState {state RUNNING}
              {0x30, 0x01},                // 6: mciConvergenceMet
              {0x42, 0x02, 0x08, 0x02}});  // 8: rapidExecState {state RUNNING}
}

EgmRobotMessage RobotMessage() {
  EgmRobotMessage m;
  m.has_seqno = m.has_tm = true;
  m.seqno = 300;
  m.tm_ms = 1000;
  m.has_feedback = true;
  m.feedback_deg = kJointsDeg;
  m.motors = EgmMotors::kOn;
  m.mci = EgmMci::kRunning;
  m.has_convergence = m.convergence_met = true;
  m.rapid = EgmRapid::kRunning;
  return m;
}

TEST(EgmCodec, TheSensorsReplyIsTheHandWrittenBytes) {
  EgmCodec codec;
  EgmSensorMessage m;
  m.seqno = 7;
  m.tm_ms = 28;
  m.joints_deg = kJointsDeg;
  uint8_t buf[kEgmMaxDatagram];
  std::string why;
  const size_t n = codec.EncodeSensor(m, buf, sizeof buf, &why);
  // 1: header {seqno 7, tm 28, mtype CORRECTION}; 2: planned {1: joints {…}}
  const Bytes expected = Cat({{0x0A, 0x06, 0x08, 0x07, 0x10, 0x1C, 0x18, 0x03}, {0x12, 0x38, 0x0A, 0x36}, kJoints});
  EXPECT_EQ(Bytes(buf, buf + n), expected) << why;

  // with speeds: 3: speedRef {1: joints {…}}
  m.has_speed = true;
  m.speed_deg_s = kJointsDeg;
  const size_t n2 = codec.EncodeSensor(m, buf, sizeof buf, &why);
  EXPECT_EQ(Bytes(buf, buf + n2), Cat({expected, {0x1A, 0x38, 0x0A, 0x36}, kJoints}));
}

TEST(EgmCodec, TheControllersMessageDecodesFromTheHandWrittenBytes) {
  EgmCodec codec;
  // a field the link does not use (10: utilizationRate 0.5) is passed over
  const Bytes bytes = Cat({RobotBytes(), {0x51, 0, 0, 0, 0, 0, 0, 0xE0, 0x3F}});
  EgmRobotMessage r;
  std::string why;
  ASSERT_TRUE(codec.DecodeRobot(bytes.data(), bytes.size(), &r, &why)) << why;
  EXPECT_TRUE(r.has_seqno && r.has_tm);
  EXPECT_EQ(r.seqno, 300u);
  EXPECT_EQ(r.tm_ms, 1000u);
  ASSERT_TRUE(r.has_feedback);
  EXPECT_EQ(r.feedback_deg, kJointsDeg);
  EXPECT_FALSE(r.has_planned);
  EXPECT_EQ(r.motors, EgmMotors::kOn);
  EXPECT_EQ(r.mci, EgmMci::kRunning);
  EXPECT_TRUE(r.has_convergence && r.convergence_met);
  EXPECT_EQ(r.rapid, EgmRapid::kRunning);
}

TEST(EgmCodec, TheControllersSideWritesTheSameBytesAndReadsTheReply) {
  EgmCodec codec;
  uint8_t buf[kEgmMaxDatagram];
  std::string why;
  const size_t n = codec.EncodeRobot(RobotMessage(), buf, sizeof buf, &why);
  EXPECT_EQ(Bytes(buf, buf + n), RobotBytes()) << why;

  const Bytes reply = Cat({{0x0A, 0x06, 0x08, 0x07, 0x10, 0x1C, 0x18, 0x03}, {0x12, 0x38, 0x0A, 0x36}, kJoints});
  EgmSensorMessage s;
  ASSERT_TRUE(codec.DecodeSensor(reply.data(), reply.size(), &s, &why)) << why;
  EXPECT_EQ(s.seqno, 7u);
  EXPECT_EQ(s.tm_ms, 28u);
  EXPECT_EQ(s.joints_deg, kJointsDeg);
  EXPECT_FALSE(s.has_speed);
}

TEST(EgmCodec, RefusesWhatIsNotACycleAndNamesWhy) {
  EgmCodec codec;
  EgmRobotMessage r;
  std::string why;
  struct Case {
    Bytes bytes;
    std::string says;
  };
  Bytes five = RobotBytes();  // the sixth joint dropped: feedBack and joints 9 bytes shorter
  five.erase(five.begin() + 14 + 45, five.begin() + 14 + 54);
  five[11] = 0x38 - 9, five[13] = 0x36 - 9;
  Bytes nan = RobotBytes();
  nan[14 + 7] = 0xF8, nan[14 + 8] = 0x7F;  // joint 1: 0x7FF8000000000000, a NaN
  const std::vector<Case> cases = {
      {five, "feedBack.joints holds 5 joints, not 6"},
      {nan, "feedBack.joints joint 1 is not finite"},
      {{0x12, 0x40, 0x0A}, "not an EgmRobot message"},           // a length past the end
      {{0x22, 0x00}, "without its required fields: motorState.state"},  // motorState without its state
      {Bytes(kEgmMaxDatagram + 1, 0), "more than EGM's"},
  };
  for (const Case& c : cases) {
    r.seqno = 12345;
    EXPECT_FALSE(codec.DecodeRobot(c.bytes.data(), c.bytes.size(), &r, &why)) << c.says;
    EXPECT_NE(why.find(c.says), std::string::npos) << why;
    EXPECT_EQ(r.seqno, 12345u) << "a refused message leaves the output alone";
  }

  // a reply with a value that is not finite is never written
  EgmSensorMessage m;
  m.joints_deg = kJointsDeg;
  uint8_t buf[kEgmMaxDatagram];
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    m.joints_deg[3] = bad;
    std::fill(std::begin(buf), std::end(buf), 0xAB);
    EXPECT_EQ(codec.EncodeSensor(m, buf, sizeof buf, &why), 0u);
    EXPECT_NE(why.find("not finite"), std::string::npos) << why;
    EXPECT_EQ(buf[0], 0xAB);
  }
  m.joints_deg = kJointsDeg;
  EXPECT_EQ(codec.EncodeSensor(m, buf, 10, &why), 0u);  // 68 bytes do not fit in 10
  EXPECT_NE(why.find("does not fit in 10"), std::string::npos) << why;
}

TEST(EgmCodec, ACycleAllocatesNothingOnceWarm) {
  EgmCodec codec;
  const Bytes robot = RobotBytes();
  EgmRobotMessage r;
  EgmSensorMessage s;
  s.has_speed = true;
  uint8_t buf[kEgmMaxDatagram];
  std::string why;
  why.reserve(256);
  auto cycle = [&](int i) {
    ASSERT_TRUE(codec.DecodeRobot(robot.data(), robot.size(), &r, &why));
    s.seqno = static_cast<uint32_t>(i);
    s.joints_deg = r.feedback_deg;
    ASSERT_GT(codec.EncodeSensor(s, buf, sizeof buf, &why), 0u);
  };
  const long start = octsuture::testing::Allocations().load();
  cycle(0);  // the messages' fields are made on first use
  const long before = octsuture::testing::Allocations().load();
  EXPECT_GT(before, start) << "the count sees the codec's allocations";
  for (int i = 1; i <= 1000; ++i) cycle(i);
  EXPECT_EQ(octsuture::testing::Allocations().load() - before, 0);
}

}  // namespace
}  // namespace octsuture::hil
