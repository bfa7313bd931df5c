// ABB Externally Guided Motion's two messages in joint mode, as plain
// structs: the controller's EgmRobot (every cycle: its state and where the
// joints are) and the sensor's EgmSensor (the reply: where the joints go).
// The wire format is hil/egm.proto (proto2, ABB's field numbers); the
// protobuf classes stay inside egm_codec.cc.
//
// A codec keeps its messages between calls, so that after the first cycle a
// decode or an encode allocates nothing (protobuf reuses a message's fields
// and repeated fields' capacity when it is cleared and parsed again).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace octsuture::hil {

enum class EgmMotors : uint8_t { kUndefined = 0, kOn = 1, kOff = 2 };
enum class EgmMci : uint8_t { kUndefined = 0, kError = 1, kStopped = 2, kRunning = 3 };
enum class EgmRapid : uint8_t { kUndefined = 0, kStopped = 1, kRunning = 2 };

const char* EgmMotorsName(EgmMotors s);  // on | off | undefined
const char* EgmMciName(EgmMci s);        // error | stopped | running | undefined
const char* EgmRapidName(EgmRapid s);    // stopped | running | undefined

// One EgmRobot.  Fields the message lacks keep the has_ flag false.
struct EgmRobotMessage {
  bool has_seqno = false, has_tm = false;
  uint32_t seqno = 0;  // the controller's message count
  uint32_t tm_ms = 0;  // its clock
  bool has_feedback = false;
  std::array<double, 6> feedback_deg{};  // the measured joints
  bool has_planned = false;
  std::array<double, 6> planned_deg{};  // the controller's own planned joints
  EgmMotors motors = EgmMotors::kUndefined;
  EgmMci mci = EgmMci::kUndefined;  // EGM's motion state
  bool has_convergence = false, convergence_met = false;
  EgmRapid rapid = EgmRapid::kUndefined;  // the RAPID program
};

// One EgmSensor in joint mode: the header (MSGTYPE_CORRECTION), the joints
// to go to and, optionally, their speeds.
struct EgmSensorMessage {
  uint32_t seqno = 0;
  uint32_t tm_ms = 0;
  std::array<double, 6> joints_deg{};
  bool has_speed = false;
  std::array<double, 6> speed_deg_s{};
};

// Largest message either side sends in joint mode, with room to spare; a
// datagram over it is not EGM's.
constexpr size_t kEgmMaxDatagram = 1400;

class EgmCodec {
 public:
  EgmCodec();
  ~EgmCodec();
  EgmCodec(const EgmCodec&) = delete;
  EgmCodec& operator=(const EgmCodec&) = delete;

  // The controller's message.  False, with *why, when the bytes are not an
  // EgmRobot, or a joint field holds other than six joints or a value that
  // is not finite (the message is then not used at all).
  bool DecodeRobot(const uint8_t* data, size_t size, EgmRobotMessage* out, std::string* why);
  // The reply, into buf: its size, or 0 (and *why) when a value is not
  // finite or it does not fit.  Nothing is written for a refused message.
  size_t EncodeSensor(const EgmSensorMessage& m, uint8_t* buf, size_t capacity, std::string* why);

  // The controller's side (the fake controller, the tests).
  size_t EncodeRobot(const EgmRobotMessage& m, uint8_t* buf, size_t capacity, std::string* why);
  bool DecodeSensor(const uint8_t* data, size_t size, EgmSensorMessage* out, std::string* why);

 private:
  struct Messages;
  std::unique_ptr<Messages> m_;
};

}  // namespace octsuture::hil
