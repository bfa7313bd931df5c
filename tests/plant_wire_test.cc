// The plant's wire (a fake controller in its own process moving the
// simulated world's arm): its frames against byte strings written by hand
// from its layout (little-endian IEEE doubles), every malformed frame
// refused with the field named, and a controller's calls served on the
// loopback — the arm's refusals, a silent or absent peer, a closed
// connection each an error that says so.
#include "hil/plant_wire.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace octsuture::hil {
namespace {

using Bytes = std::vector<uint8_t>;

// 0.004 and 0.5, -1.25 as little-endian doubles
const Bytes k0_004 = {0xFC, 0xA9, 0xF1, 0xD2, 0x4D, 0x62, 0x70, 0x3F};
const Bytes k0_5 = {0, 0, 0, 0, 0, 0, 0xE0, 0x3F};
const Bytes kMinus1_25 = {0, 0, 0, 0, 0, 0, 0xF4, 0xBF};
const Bytes kZero(8, 0);

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes b;
  for (const Bytes& p : parts) b.insert(b.end(), p.begin(), p.end());
  return b;
}

// follow, dt 4 ms, toward (0.5, -1.25, 0, 0, 0, 0.5)
Bytes FollowBytes() {
  return Cat({{'O', 'S', 'P', 'Q', 1, 3, 0, 0}, k0_004, k0_5, kMinus1_25, kZero, kZero, kZero, k0_5});
}

TEST(PlantWire, ARequestIsItsHandWrittenBytes) {
  PlantRequest r;
  r.kind = PlantRequestKind::kFollow;
  r.dt_s = 0.004;
  r.reference_rad << 0.5, -1.25, 0.0, 0.0, 0.0, 0.5;
  uint8_t out[kPlantRequestSize];
  EncodePlantRequest(r, out);
  EXPECT_EQ(Bytes(out, out + kPlantRequestSize), FollowBytes());
  PlantRequest back;
  std::string why;
  const Bytes b = FollowBytes();
  ASSERT_TRUE(DecodePlantRequest(b.data(), b.size(), &back, &why)) << why;
  EXPECT_EQ(back.kind, PlantRequestKind::kFollow);
  EXPECT_EQ(back.dt_s, 0.004);
  EXPECT_EQ(back.reference_rad, r.reference_rad);
}

TEST(PlantWire, AReplyIsItsHandWrittenBytes) {
  PlantReply r;
  r.kind = PlantRequestKind::kDescribe;
  r.arm.q_rad << 0.5, 0, 0, 0, 0, 0;
  r.arm.lower_rad = JointVector::Constant(-1.25);
  r.arm.upper_rad = JointVector::Constant(0.5);
  r.arm.max_speed_rad_s = JointVector::Constant(0.5);
  uint8_t out[kPlantReplySize];
  EncodePlantReply(r, out);
  Bytes want = Cat({{'O', 'S', 'P', 'R', 1, 1, 0, 0}, k0_5, kZero, kZero, kZero, kZero, kZero});
  for (int k = 0; k < 6; ++k) want = Cat({want, kMinus1_25});
  for (int k = 0; k < 12; ++k) want = Cat({want, k0_5});
  want.resize(kPlantReplySize, 0);  // no reason
  EXPECT_EQ(Bytes(out, out + kPlantReplySize), want);
  PlantReply back;
  std::string why;
  ASSERT_TRUE(DecodePlantReply(want.data(), want.size(), &back, &why)) << why;
  EXPECT_EQ(back.arm.q_rad, r.arm.q_rad);
  EXPECT_EQ(back.arm.lower_rad, r.arm.lower_rad);
  EXPECT_FALSE(back.refused);
  // a refusal carries its reason, cut to the field's 55 bytes
  r.refused = true;
  r.reason = std::string(80, 'x');
  EncodePlantReply(r, out);
  EXPECT_EQ(out[6], 1);
  ASSERT_TRUE(DecodePlantReply(out, kPlantReplySize, &back, &why)) << why;
  EXPECT_TRUE(back.refused);
  EXPECT_EQ(back.reason, std::string(55, 'x'));
}

// each malformed request refused, naming what is wrong
TEST(PlantWire, AMalformedRequestIsRefusedNamingItsField) {
  struct Case {
    size_t at;
    uint8_t value;
    const char* says;
  };
  const Case cases[] = {{0, 'X', "bytes 0-3"},  {4, 2, "version 2"},       {5, 0, "kind 0"},
                        {5, 9, "kind 9"},       {6, 1, "bytes 6-7"},       {15, 0xBF, "dt"}};
  for (const Case& c : cases) {
    Bytes b = FollowBytes();
    b[c.at] = c.value;
    PlantRequest r;
    std::string why;
    EXPECT_FALSE(DecodePlantRequest(b.data(), b.size(), &r, &why)) << c.says;
    EXPECT_NE(why.find(c.says), std::string::npos) << why;
  }
  Bytes b = FollowBytes();
  PlantRequest r;
  std::string why;
  EXPECT_FALSE(DecodePlantRequest(b.data(), b.size() - 1, &r, &why));
  EXPECT_NE(why.find("63 bytes, not 64"), std::string::npos) << why;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(b.data() + 16 + 8 * 4, &nan, 8);
  EXPECT_FALSE(DecodePlantRequest(b.data(), b.size(), &r, &why));
  EXPECT_NE(why.find("joint 5 (bytes 48-55)"), std::string::npos) << why;
}

TEST(PlantWire, AMalformedReplyIsRefusedNamingItsField) {
  PlantReply r;
  r.kind = PlantRequestKind::kDescribe;
  r.arm.lower_rad = JointVector::Constant(-1.0);
  r.arm.upper_rad = JointVector::Constant(1.0);
  r.arm.max_speed_rad_s = JointVector::Constant(2.0);
  uint8_t good[kPlantReplySize];
  EncodePlantReply(r, good);
  auto refused = [&](size_t at, uint8_t v, const char* says) {
    uint8_t b[kPlantReplySize];
    std::memcpy(b, good, sizeof b);
    b[at] = v;
    PlantReply out;
    std::string why;
    EXPECT_FALSE(DecodePlantReply(b, sizeof b, &out, &why)) << says;
    EXPECT_NE(why.find(says), std::string::npos) << why;
  };
  refused(0, 'x', "bytes 0-3");
  refused(6, 2, "status 2");
  refused(255, 'x', "does not end in NUL");
  refused(7, 1, "byte 7");
  // the encoders not finite, lower limits above the upper ones, a speed of zero
  PlantReply bad = r;
  bad.arm.q_rad[5] = std::numeric_limits<double>::infinity();
  uint8_t b[kPlantReplySize];
  EncodePlantReply(bad, b);
  PlantReply out;
  std::string why;
  EXPECT_FALSE(DecodePlantReply(b, sizeof b, &out, &why));
  EXPECT_NE(why.find("encoders' joints (bytes 8-55)"), std::string::npos) << why;
  bad = r;
  bad.arm.lower_rad[2] = 2.0;
  EncodePlantReply(bad, b);
  EXPECT_FALSE(DecodePlantReply(b, sizeof b, &out, &why));
  EXPECT_NE(why.find("joint limits"), std::string::npos) << why;
  bad = r;
  bad.arm.max_speed_rad_s[0] = 0.0;
  EncodePlantReply(bad, b);
  EXPECT_FALSE(DecodePlantReply(b, sizeof b, &out, &why));
  EXPECT_NE(why.find("speed limits"), std::string::npos) << why;
}

// a plant that moves half-way to its reference each cycle, and refuses a
// reference beyond 2 rad
class HalfWay : public FakeEgmPlant {
 public:
  JointVector Measured() override { return q; }
  void Follow(const JointVector& reference, double dt) override {
    if (reference.cwiseAbs().maxCoeff() > 2.0) throw std::runtime_error("the arm cannot go there");
    q += 0.5 * (reference - q);
    time_s += dt;
  }
  JointVector q = JointVector::Constant(0.1);
  double time_s = 0.0;
};

PlantDescription Limits() {
  PlantDescription d;
  d.lower_rad = JointVector::Constant(-3.0);
  d.upper_rad = JointVector::Constant(3.0);
  d.max_speed_rad_s = JointVector::Constant(4.0);
  return d;
}

TEST(PlantWire, AControllersCallsAreServedOnThePlant) {
  HalfWay plant;
  PlantServer server(plant, Limits(), 0);
  std::atomic<bool> quit{false};
  std::string ended = "not yet";
  std::thread serve([&] { ended = server.Serve(quit, 5.0); });
  {
    RemotePlant remote(UdpEndpoint{0x7F000001u, server.port()}, 5.0, 5.0);
    const PlantDescription d = remote.Describe();
    EXPECT_EQ(d.q_rad, JointVector::Constant(0.1));  // where it is, with the limits
    EXPECT_EQ(d.upper_rad, JointVector::Constant(3.0));
    EXPECT_EQ(d.max_speed_rad_s, JointVector::Constant(4.0));
    remote.Follow(JointVector::Constant(1.1), 0.004);
    remote.Follow(JointVector::Constant(1.1), 0.004);
    EXPECT_NEAR((remote.Measured() - JointVector::Constant(0.85)).cwiseAbs().maxCoeff(), 0.0, 1e-15);
    EXPECT_DOUBLE_EQ(plant.time_s, 0.008);
    // the plant's refusal comes back as the controller's error, and ends the wire
    try {
      remote.Follow(JointVector::Constant(2.5), 0.004);
      ADD_FAILURE() << "the refusal did not reach the controller";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("the arm refused: the arm cannot go there"), std::string::npos) << e.what();
    }
  }
  serve.join();
  EXPECT_NE(ended.find("the arm cannot go there"), std::string::npos) << ended;
  EXPECT_EQ(server.requests(), 5);
}

TEST(PlantWire, AMalformedRequestEndsTheWireWithItsReason) {
  HalfWay plant;
  PlantServer server(plant, Limits(), 0);
  std::atomic<bool> quit{false};
  std::string ended;
  std::thread serve([&] { ended = server.Serve(quit, 5.0); });
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(0x7F000001u);
  a.sin_port = htons(server.port());
  ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  Bytes b = FollowBytes();
  b[4] = 7;  // version 7
  ASSERT_EQ(::send(fd, b.data(), b.size(), 0), static_cast<ssize_t>(b.size()));
  uint8_t reply[kPlantReplySize];
  size_t got = 0;
  while (got < sizeof reply) {
    const ssize_t r = ::recv(fd, reply + got, sizeof reply - got, 0);
    ASSERT_GT(r, 0);
    got += static_cast<size_t>(r);
  }
  ::close(fd);
  serve.join();
  PlantReply r;
  std::string why;
  ASSERT_TRUE(DecodePlantReply(reply, sizeof reply, &r, &why)) << why;
  EXPECT_TRUE(r.refused);
  EXPECT_NE(r.reason.find("version 7"), std::string::npos) << r.reason;
  EXPECT_NE(ended.find("version 7 (byte 4)"), std::string::npos) << ended;
  EXPECT_EQ(plant.time_s, 0.0);  // the plant never moved
}

TEST(PlantWire, NoControllerAndNoArmAreErrorsThatSaySo) {
  HalfWay plant;
  uint16_t port = 0;
  {
    PlantServer server(plant, Limits(), 0);
    port = server.port();
    std::atomic<bool> quit{false};
    try {
      server.Serve(quit, 0.05);
      ADD_FAILURE() << "served without a controller";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("no controller connected"), std::string::npos) << e.what();
    }
  }
  // the port no longer listens
  try {
    RemotePlant remote(UdpEndpoint{0x7F000001u, port}, 0.1, 1.0);
    ADD_FAILURE() << "connected to nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect to the arm at 127.0.0.1:" + std::to_string(port)), std::string::npos)
        << e.what();
  }
}

TEST(PlantWire, TheArmsSideClosingIsTheControllersError) {
  HalfWay plant;
  PlantServer server(plant, Limits(), 0);
  std::atomic<bool> quit{false};
  std::thread serve([&] { server.Serve(quit, 5.0); });
  RemotePlant remote(UdpEndpoint{0x7F000001u, server.port()}, 5.0, 5.0);
  remote.Measured();
  quit = true;
  serve.join();
  EXPECT_THROW(remote.Measured(), PlantWireClosed);
}

}  // namespace
}  // namespace octsuture::hil
