// The wiring between a fake controller and the arm it moves when that arm
// is in another process: the simulated world's arm served over TCP on the
// loopback (PlantServer, in the trial's process) to `octsuture fake-egm
// --world-port` (RemotePlant, a FakeEgmPlant), so that the fake controller
// runs as a process of its own and still moves the world's arm — the
// motor's reference out, the encoders back, one cycle at a time.
//
// Frames of fixed size, little-endian IEEE doubles.  A request (64 bytes):
// "OSPQ", version 1, its kind (1 the arm's description, 2 the encoders,
// 3 one cycle toward a reference), two bytes zero; the cycle's dt; the
// reference's six joints (rad).  A reply (256 bytes): "OSPR", version 1,
// the request's kind, its status (0 done, 1 refused), a byte zero; the
// encoders' six joints; the joints' lower and upper limits and speed limits
// (rad, rad/s: the description's; zero otherwise); the refusal's reason,
// NUL-padded (56 bytes).  A frame that is not one of these ends the
// connection with an error naming what is wrong.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "hil/fake_egm.h"
#include "hil/udp.h"

namespace octsuture::hil {

enum class PlantRequestKind : uint8_t { kDescribe = 1, kMeasure = 2, kFollow = 3 };

struct PlantRequest {
  PlantRequestKind kind = PlantRequestKind::kMeasure;
  double dt_s = 0.0;  // kFollow: in (0, 1] s
  JointVector reference_rad = JointVector::Zero();
};

// The arm as its controller is configured for it
struct PlantDescription {
  JointVector q_rad = JointVector::Zero();  // where it is
  JointVector lower_rad = JointVector::Zero(), upper_rad = JointVector::Zero();
  JointVector max_speed_rad_s = JointVector::Zero();
};

struct PlantReply {
  PlantRequestKind kind = PlantRequestKind::kMeasure;
  bool refused = false;
  std::string reason;  // refused: why (at most 55 bytes go on the wire)
  PlantDescription arm;  // q_rad always; the limits for kDescribe
};

constexpr size_t kPlantRequestSize = 64, kPlantReplySize = 256;

void EncodePlantRequest(const PlantRequest& r, uint8_t out[kPlantRequestSize]);
// false with *why naming the field where the bytes are not a request
bool DecodePlantRequest(const uint8_t* in, size_t size, PlantRequest* r, std::string* why);
void EncodePlantReply(const PlantReply& r, uint8_t out[kPlantReplySize]);
bool DecodePlantReply(const uint8_t* in, size_t size, PlantReply* r, std::string* why);

// The arm's side: listens on the loopback (port 0: a free one) and serves
// one controller at a time, each request on `plant`.
class PlantServer {
 public:
  PlantServer(FakeEgmPlant& plant, const PlantDescription& limits, uint16_t port);
  ~PlantServer();
  PlantServer(const PlantServer&) = delete;
  PlantServer& operator=(const PlantServer&) = delete;
  uint16_t port() const { return port_; }
  // Waits up to accept_timeout_s for a controller, then serves it until it
  // closes the connection or `quit`.  Returns why it ended ("" when the
  // controller closed it after a valid exchange); throws std::runtime_error
  // when no controller came in time.
  std::string Serve(const std::atomic<bool>& quit, double accept_timeout_s);
  long requests() const { return requests_; }

 private:
  FakeEgmPlant& plant_;
  PlantDescription limits_;
  int listen_fd_ = -1;
  uint16_t port_ = 0;
  std::atomic<long> requests_{0};
};

// The arm's side ended the connection (its trial is over), between frames
// or with a request unanswered
struct PlantWireClosed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The controller's side: a FakeEgmPlant whose calls go over the wire.
// Each call throws std::runtime_error when the arm's side refuses or says
// nothing for reply_timeout_s, PlantWireClosed when it closes the connection.
class RemotePlant : public FakeEgmPlant {
 public:
  // connects to `arm` (a loopback or other IPv4 address), trying again for
  // up to connect_timeout_s while nothing listens there
  RemotePlant(const UdpEndpoint& arm, double connect_timeout_s, double reply_timeout_s);
  ~RemotePlant() override;
  RemotePlant(const RemotePlant&) = delete;
  RemotePlant& operator=(const RemotePlant&) = delete;
  PlantDescription Describe();
  JointVector Measured() override;
  void Follow(const JointVector& reference, double dt) override;

 private:
  PlantReply Call(const PlantRequest& r);
  int fd_ = -1;
  UdpEndpoint arm_;
  double reply_timeout_s_;
};

}  // namespace octsuture::hil
