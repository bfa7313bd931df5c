// libFuzzer target: what comes in over the network — the controller's
// EgmRobot and the sensor's EgmSensor datagrams (hil/egm_codec.h), and the
// plant's wire frames (hil/plant_wire.h).  The input's first byte picks the
// reader (0 EgmRobot, 1 EgmSensor, 2 a plant request, 3 a plant reply), the
// rest is the datagram or frame.  A reader refuses only with a reason; what
// it takes in is finite where it must be, and goes out again as what it was
// (encode then decode gives the same message).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "hil/egm_codec.h"
#include "hil/plant_wire.h"

namespace {

using namespace octsuture::hil;

void Check(bool ok) {
  if (!ok) __builtin_trap();
}
bool Finite(const std::array<double, 6>& a) {
  for (double x : a)
    if (!std::isfinite(x)) return false;
  return true;
}
bool Same(const std::array<double, 6>& a, const std::array<double, 6>& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 6) == 0; }

EgmCodec& Codec() {
  static EgmCodec codec;
  return codec;
}

void Robot(const uint8_t* d, size_t n) {
  EgmRobotMessage m;
  std::string why;
  if (!Codec().DecodeRobot(d, n, &m, &why)) return Check(!why.empty());
  Check(!m.has_feedback || Finite(m.feedback_deg));
  Check(!m.has_planned || Finite(m.planned_deg));
  uint8_t out[kEgmMaxDatagram];
  const size_t size = Codec().EncodeRobot(m, out, sizeof out, &why);
  if (size == 0) return Check(!why.empty());
  EgmRobotMessage back;
  Check(Codec().DecodeRobot(out, size, &back, &why));
  Check(back.has_seqno == m.has_seqno && back.seqno == m.seqno && back.has_tm == m.has_tm && back.tm_ms == m.tm_ms);
  Check(back.has_feedback == m.has_feedback && (!m.has_feedback || Same(back.feedback_deg, m.feedback_deg)));
  Check(back.has_planned == m.has_planned && (!m.has_planned || Same(back.planned_deg, m.planned_deg)));
  Check(back.motors == m.motors && back.mci == m.mci && back.rapid == m.rapid);
  Check(back.has_convergence == m.has_convergence && back.convergence_met == m.convergence_met);
}

void Sensor(const uint8_t* d, size_t n) {
  EgmSensorMessage m;
  std::string why;
  if (!Codec().DecodeSensor(d, n, &m, &why)) return Check(!why.empty());
  uint8_t out[kEgmMaxDatagram];
  const size_t size = Codec().EncodeSensor(m, out, sizeof out, &why);
  if (size == 0) return Check(!why.empty());  // a value that is not finite is never sent
  Check(Finite(m.joints_deg));
  EgmSensorMessage back;
  Check(Codec().DecodeSensor(out, size, &back, &why));
  Check(back.seqno == m.seqno && back.tm_ms == m.tm_ms && Same(back.joints_deg, m.joints_deg));
  Check(back.has_speed == m.has_speed && (!m.has_speed || Same(back.speed_deg_s, m.speed_deg_s)));
}

void Request(const uint8_t* d, size_t n) {
  PlantRequest r;
  std::string why;
  if (!DecodePlantRequest(d, n, &r, &why)) return Check(!why.empty());
  Check(r.kind != PlantRequestKind::kFollow || (r.reference_rad.allFinite() && r.dt_s > 0.0 && r.dt_s <= 1.0));
  uint8_t out[kPlantRequestSize];
  EncodePlantRequest(r, out);
  Check(std::memcmp(out, d, kPlantRequestSize) == 0);  // every byte of a request means something
}

void Reply(const uint8_t* d, size_t n) {
  PlantReply r;
  std::string why;
  if (!DecodePlantReply(d, n, &r, &why)) return Check(!why.empty());
  Check(r.refused || r.arm.q_rad.allFinite());
  uint8_t out[kPlantReplySize];
  EncodePlantReply(r, out);
  PlantReply back;
  Check(DecodePlantReply(out, sizeof out, &back, &why));
  Check(back.kind == r.kind && back.refused == r.refused && back.reason == r.reason);
  Check(std::memcmp(out + 8, d + 8, 192) == 0);  // the joints, bit for bit
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const uint8_t* d = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 4) {
    case 0: Robot(d, n); break;
    case 1: Sensor(d, n); break;
    case 2: Request(d, n); break;
    default: Reply(d, n); break;
  }
  return 0;
}
