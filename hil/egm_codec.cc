#include "hil/egm_codec.h"

#include <cmath>

#include "hil/egm.pb.h"  // generated from hil/egm.proto

namespace octsuture::hil {

const char* EgmMotorsName(EgmMotors s) {
  switch (s) {
    case EgmMotors::kOn: return "on";
    case EgmMotors::kOff: return "off";
    default: return "undefined";
  }
}
const char* EgmMciName(EgmMci s) {
  switch (s) {
    case EgmMci::kError: return "error";
    case EgmMci::kStopped: return "stopped";
    case EgmMci::kRunning: return "running";
    default: return "undefined";
  }
}
const char* EgmRapidName(EgmRapid s) {
  switch (s) {
    case EgmRapid::kStopped: return "stopped";
    case EgmRapid::kRunning: return "running";
    default: return "undefined";
  }
}

struct EgmCodec::Messages {
  abb::egm::EgmRobot robot;
  abb::egm::EgmSensor sensor;
};

EgmCodec::EgmCodec() : m_(std::make_unique<Messages>()) {}
EgmCodec::~EgmCodec() = default;

namespace {

// six finite joints into out; false with *why naming the field
bool Joints(const abb::egm::EgmJoints& j, const char* field, std::array<double, 6>* out, std::string* why) {
  if (j.joints_size() != 6) {
    *why = std::string(field) + " holds " + std::to_string(j.joints_size()) + " joints, not 6";
    return false;
  }
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(j.joints(i))) {
      *why = std::string(field) + " joint " + std::to_string(i + 1) + " is not finite";
      return false;
    }
    (*out)[i] = j.joints(i);
  }
  return true;
}

bool AllFinite(const std::array<double, 6>& a) {
  for (const double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}

void SetJoints(abb::egm::EgmJoints* j, const std::array<double, 6>& a) {
  j->clear_joints();
  for (const double v : a) j->add_joints(v);
}

// the message's bytes into buf, or 0 with *why
size_t Serialise(const google::protobuf::MessageLite& msg, const char* what, uint8_t* buf, size_t capacity,
                 std::string* why) {
  const size_t n = msg.ByteSizeLong();
  if (n > capacity) {
    *why = std::string(what) + " of " + std::to_string(n) + " bytes does not fit in " + std::to_string(capacity);
    return 0;
  }
  msg.SerializeWithCachedSizesToArray(buf);
  return n;
}

}  // namespace

bool EgmCodec::DecodeRobot(const uint8_t* data, size_t size, EgmRobotMessage* out, std::string* why) {
  abb::egm::EgmRobot& r = m_->robot;
  if (size > kEgmMaxDatagram) {
    *why = "a datagram of " + std::to_string(size) + " bytes, more than EGM's " + std::to_string(kEgmMaxDatagram);
    return false;
  }
  if (!r.ParsePartialFromArray(data, static_cast<int>(size))) {
    *why = "not an EgmRobot message (" + std::to_string(size) + " bytes that do not parse)";
    return false;
  }
  if (!r.IsInitialized()) {
    *why = "an EgmRobot message without its required fields: " + r.InitializationErrorString();
    return false;
  }
  EgmRobotMessage m;
  if (r.has_header()) {
    m.has_seqno = r.header().has_seqno();
    m.seqno = r.header().seqno();
    m.has_tm = r.header().has_tm();
    m.tm_ms = r.header().tm();
  }
  if (r.has_feedback() && r.feedback().has_joints()) {
    if (!Joints(r.feedback().joints(), "feedBack.joints", &m.feedback_deg, why)) return false;
    m.has_feedback = true;
  }
  if (r.has_planned() && r.planned().has_joints()) {
    if (!Joints(r.planned().joints(), "planned.joints", &m.planned_deg, why)) return false;
    m.has_planned = true;
  }
  if (r.has_motorstate()) m.motors = static_cast<EgmMotors>(r.motorstate().state());
  if (r.has_mcistate()) m.mci = static_cast<EgmMci>(r.mcistate().state());
  m.has_convergence = r.has_mciconvergencemet();
  m.convergence_met = r.mciconvergencemet();
  if (r.has_rapidexecstate()) m.rapid = static_cast<EgmRapid>(r.rapidexecstate().state());
  *out = m;
  return true;
}

size_t EgmCodec::EncodeSensor(const EgmSensorMessage& m, uint8_t* buf, size_t capacity, std::string* why) {
  if (!AllFinite(m.joints_deg) || (m.has_speed && !AllFinite(m.speed_deg_s))) {
    *why = "an EgmSensor message with a joint or speed that is not finite";
    return 0;
  }
  abb::egm::EgmSensor& s = m_->sensor;
  s.Clear();
  abb::egm::EgmHeader* h = s.mutable_header();
  h->set_seqno(m.seqno);
  h->set_tm(m.tm_ms);
  h->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  SetJoints(s.mutable_planned()->mutable_joints(), m.joints_deg);
  if (m.has_speed) SetJoints(s.mutable_speedref()->mutable_joints(), m.speed_deg_s);
  return Serialise(s, "an EgmSensor message", buf, capacity, why);
}

size_t EgmCodec::EncodeRobot(const EgmRobotMessage& m, uint8_t* buf, size_t capacity, std::string* why) {
  if ((m.has_feedback && !AllFinite(m.feedback_deg)) || (m.has_planned && !AllFinite(m.planned_deg))) {
    *why = "an EgmRobot message with a joint that is not finite";
    return 0;
  }
  abb::egm::EgmRobot& r = m_->robot;
  r.Clear();
  abb::egm::EgmHeader* h = r.mutable_header();
  if (m.has_seqno) h->set_seqno(m.seqno);
  if (m.has_tm) h->set_tm(m.tm_ms);
  h->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  if (m.has_feedback) SetJoints(r.mutable_feedback()->mutable_joints(), m.feedback_deg);
  if (m.has_planned) SetJoints(r.mutable_planned()->mutable_joints(), m.planned_deg);
  if (m.motors != EgmMotors::kUndefined)
    r.mutable_motorstate()->set_state(static_cast<abb::egm::EgmMotorState::MotorStateType>(m.motors));
  if (m.mci != EgmMci::kUndefined)
    r.mutable_mcistate()->set_state(static_cast<abb::egm::EgmMCIState::MCIStateType>(m.mci));
  if (m.has_convergence) r.set_mciconvergencemet(m.convergence_met);
  if (m.rapid != EgmRapid::kUndefined)
    r.mutable_rapidexecstate()->set_state(
        static_cast<abb::egm::EgmRapidCtrlExecState::RapidCtrlExecStateType>(m.rapid));
  return Serialise(r, "an EgmRobot message", buf, capacity, why);
}

bool EgmCodec::DecodeSensor(const uint8_t* data, size_t size, EgmSensorMessage* out, std::string* why) {
  abb::egm::EgmSensor& s = m_->sensor;
  if (size > kEgmMaxDatagram) {
    *why = "a datagram of " + std::to_string(size) + " bytes, more than EGM's " + std::to_string(kEgmMaxDatagram);
    return false;
  }
  if (!s.ParsePartialFromArray(data, static_cast<int>(size)) || !s.IsInitialized()) {
    *why = "not an EgmSensor message (" + std::to_string(size) + " bytes)";
    return false;
  }
  EgmSensorMessage m;
  m.seqno = s.header().seqno();
  m.tm_ms = s.header().tm();
  if (!s.has_planned() || !s.planned().has_joints()) {
    *why = "an EgmSensor message without planned joints (this link guides joints only)";
    return false;
  }
  if (!Joints(s.planned().joints(), "planned.joints", &m.joints_deg, why)) return false;
  if (s.has_speedref() && s.speedref().has_joints()) {
    if (!Joints(s.speedref().joints(), "speedRef.joints", &m.speed_deg_s, why)) return false;
    m.has_speed = true;
  }
  *out = m;
  return true;
}

}  // namespace octsuture::hil
