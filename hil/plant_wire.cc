#include "hil/plant_wire.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "hil/detail.h"

namespace octsuture::hil {
namespace {

constexpr uint8_t kVersion = 1;
constexpr size_t kReasonBytes = 56;

void PutDouble(double v, uint8_t* p) {
  uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(u >> (8 * i));
}
double GetDouble(const uint8_t* p) {
  uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u |= static_cast<uint64_t>(p[i]) << (8 * i);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}
void PutJoints(const JointVector& q, uint8_t* p) {
  for (int j = 0; j < 6; ++j) PutDouble(q[j], p + 8 * j);
}
JointVector GetJoints(const uint8_t* p) {
  JointVector q;
  for (int j = 0; j < 6; ++j) q[j] = GetDouble(p + 8 * j);
  return q;
}
bool KnownKind(uint8_t k) { return k >= 1 && k <= 3; }

using detail::ErrnoReason;
std::string Seconds(double s) { return detail::Number(s) + " s"; }

// waits up to timeout_s (negative: without end) for fd to be readable; false on timeout
bool WaitReadable(int fd, double timeout_s) {
  pollfd p{fd, POLLIN, 0};
  const int ms = timeout_s < 0.0 ? -1 : static_cast<int>(std::ceil(timeout_s * 1e3));
  for (;;) {
    const int r = ::poll(&p, 1, ms);
    if (r > 0) return true;
    if (r == 0) return false;
    if (errno != EINTR) throw std::runtime_error("the plant's wire: poll: " + ErrnoReason());
  }
}

// reads exactly n bytes; false when the peer closed the connection before
// the first byte; throws on a short frame, a timeout or an error
bool ReadFrame(int fd, uint8_t* buf, size_t n, double timeout_s, const std::string& what) {
  size_t got = 0;
  while (got < n) {
    if (!WaitReadable(fd, timeout_s))
      throw std::runtime_error(what + ": nothing for " + Seconds(timeout_s));
    const ssize_t r = ::recv(fd, buf + got, n - got, 0);
    if (r == 0) {
      if (got == 0) return false;
      throw std::runtime_error(what + ": the connection closed " + std::to_string(got) + " bytes into a " +
                               std::to_string(n) + "-byte frame");
    }
    if (r < 0) {
      if (errno == EINTR) continue;
      if (errno == ECONNRESET) throw PlantWireClosed(what + ": the other side reset the connection");
      throw std::runtime_error(what + ": " + ErrnoReason());
    }
    got += static_cast<size_t>(r);
  }
  return true;
}

void WriteFrame(int fd, const uint8_t* buf, size_t n, const std::string& what) {
  size_t sent = 0;
  while (sent < n) {
    const ssize_t r = ::send(fd, buf + sent, n - sent, MSG_NOSIGNAL);
    if (r < 0) {
      if (errno == EINTR) continue;
      if (errno == ECONNRESET || errno == EPIPE) throw PlantWireClosed(what + ": the other side closed the connection");
      throw std::runtime_error(what + ": " + ErrnoReason());
    }
    sent += static_cast<size_t>(r);
  }
}

void NoDelay(int fd) {
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

}  // namespace

void EncodePlantRequest(const PlantRequest& r, uint8_t out[kPlantRequestSize]) {
  std::memset(out, 0, kPlantRequestSize);
  std::memcpy(out, "OSPQ", 4);
  out[4] = kVersion;
  out[5] = static_cast<uint8_t>(r.kind);
  PutDouble(r.dt_s, out + 8);
  PutJoints(r.reference_rad, out + 16);
}

bool DecodePlantRequest(const uint8_t* in, size_t size, PlantRequest* r, std::string* why) {
  auto bad = [&](const std::string& w) {
    *why = "the plant's request: " + w;
    return false;
  };
  if (size != kPlantRequestSize) return bad(std::to_string(size) + " bytes, not " + std::to_string(kPlantRequestSize));
  if (std::memcmp(in, "OSPQ", 4) != 0) return bad("bytes 0-3 are not \"OSPQ\"");
  if (in[4] != kVersion) return bad("version " + std::to_string(in[4]) + " (byte 4), not " + std::to_string(kVersion));
  if (!KnownKind(in[5])) return bad("kind " + std::to_string(in[5]) + " (byte 5) is none of 1 (describe), 2 (measure), 3 (follow)");
  if (in[6] != 0 || in[7] != 0) return bad("bytes 6-7 are not zero");
  r->kind = static_cast<PlantRequestKind>(in[5]);
  r->dt_s = GetDouble(in + 8);
  r->reference_rad = GetJoints(in + 16);
  if (r->kind == PlantRequestKind::kFollow) {
    if (!(r->dt_s > 0.0 && r->dt_s <= 1.0)) return bad("a follow's dt (bytes 8-15) is not in (0, 1] s");
    for (int j = 0; j < 6; ++j)
      if (!std::isfinite(r->reference_rad[j]) || std::abs(r->reference_rad[j]) > 100.0)
        return bad("a follow's reference, joint " + std::to_string(j + 1) + " (bytes " + std::to_string(16 + 8 * j) + "-" +
                   std::to_string(23 + 8 * j) + "), is not a finite angle");
  }
  return true;
}

void EncodePlantReply(const PlantReply& r, uint8_t out[kPlantReplySize]) {
  std::memset(out, 0, kPlantReplySize);
  std::memcpy(out, "OSPR", 4);
  out[4] = kVersion;
  out[5] = static_cast<uint8_t>(r.kind);
  out[6] = r.refused ? 1 : 0;
  PutJoints(r.arm.q_rad, out + 8);
  PutJoints(r.arm.lower_rad, out + 56);
  PutJoints(r.arm.upper_rad, out + 104);
  PutJoints(r.arm.max_speed_rad_s, out + 152);
  std::memcpy(out + 200, r.reason.data(), std::min(r.reason.size(), kReasonBytes - 1));
}

bool DecodePlantReply(const uint8_t* in, size_t size, PlantReply* r, std::string* why) {
  auto bad = [&](const std::string& w) {
    *why = "the plant's reply: " + w;
    return false;
  };
  if (size != kPlantReplySize) return bad(std::to_string(size) + " bytes, not " + std::to_string(kPlantReplySize));
  if (std::memcmp(in, "OSPR", 4) != 0) return bad("bytes 0-3 are not \"OSPR\"");
  if (in[4] != kVersion) return bad("version " + std::to_string(in[4]) + " (byte 4), not " + std::to_string(kVersion));
  if (!KnownKind(in[5])) return bad("kind " + std::to_string(in[5]) + " (byte 5) is none of 1, 2, 3");
  if (in[6] > 1) return bad("status " + std::to_string(in[6]) + " (byte 6) is neither 0 (done) nor 1 (refused)");
  if (in[7] != 0) return bad("byte 7 is not zero");
  if (in[200 + kReasonBytes - 1] != 0) return bad("the reason (bytes 200-255) does not end in NUL");
  r->kind = static_cast<PlantRequestKind>(in[5]);
  r->refused = in[6] == 1;
  r->reason.assign(reinterpret_cast<const char*>(in + 200), ::strnlen(reinterpret_cast<const char*>(in + 200), kReasonBytes));
  r->arm.q_rad = GetJoints(in + 8);
  r->arm.lower_rad = GetJoints(in + 56);
  r->arm.upper_rad = GetJoints(in + 104);
  r->arm.max_speed_rad_s = GetJoints(in + 152);
  if (r->refused) return true;
  if (!r->arm.q_rad.allFinite()) return bad("the encoders' joints (bytes 8-55) are not finite");
  if (r->kind == PlantRequestKind::kDescribe) {
    const PlantDescription& a = r->arm;
    if (!a.lower_rad.allFinite() || !a.upper_rad.allFinite() || (a.lower_rad.array() >= a.upper_rad.array()).any())
      return bad("the joint limits (bytes 56-151) are not finite with lower below upper");
    if (!a.max_speed_rad_s.allFinite() || (a.max_speed_rad_s.array() <= 0.0).any())
      return bad("the speed limits (bytes 152-199) are not finite and positive");
  }
  return true;
}

PlantServer::PlantServer(FakeEgmPlant& plant, const PlantDescription& limits, uint16_t port)
    : plant_(plant), limits_(limits) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const UdpEndpoint local{0x7F000001u, port};
  if (listen_fd_ < 0) throw std::runtime_error("the plant's wire: a TCP socket for " + local.ToString() + ": " + ErrnoReason());
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const sockaddr_in s = detail::ToSockaddr(local);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&s), sizeof s) != 0 || ::listen(listen_fd_, 1) != 0) {
    const std::string why = ErrnoReason();
    ::close(listen_fd_);
    throw std::runtime_error("the plant's wire: cannot listen on " + local.ToString() + ": " + why);
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
}

PlantServer::~PlantServer() {
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

std::string PlantServer::Serve(const std::atomic<bool>& quit, double accept_timeout_s) {
  // a controller, in time
  int fd = -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(accept_timeout_s);
  while (fd < 0) {
    if (quit) return "told to quit before a controller came";
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0.0)
      throw std::runtime_error("the plant's wire: no controller connected to 127.0.0.1:" + std::to_string(port_) + " within " +
                               Seconds(accept_timeout_s));
    if (!WaitReadable(listen_fd_, std::min(left, 0.1))) continue;
    fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0 && errno != EINTR && errno != EAGAIN && errno != ECONNABORTED)
      throw std::runtime_error("the plant's wire: accept: " + ErrnoReason());
  }
  NoDelay(fd);
  std::string ended;
  uint8_t in[kPlantRequestSize], out[kPlantReplySize];
  try {
    for (;;) {
      if (quit) {
        ended = "told to quit";
        break;
      }
      if (!WaitReadable(fd, 0.1)) continue;
      if (!ReadFrame(fd, in, sizeof in, 5.0, "the plant's wire")) break;  // the controller closed it
      PlantRequest q;
      PlantReply r;
      std::string why;
      if (!DecodePlantRequest(in, sizeof in, &q, &why)) {
        r.refused = true;
        r.reason = why.substr(0, kReasonBytes - 1);
        EncodePlantReply(r, out);
        WriteFrame(fd, out, sizeof out, "the plant's wire");
        ended = why;
        break;
      }
      r.kind = q.kind;
      try {
        if (q.kind == PlantRequestKind::kFollow) plant_.Follow(q.reference_rad, q.dt_s);
        if (q.kind == PlantRequestKind::kDescribe) r.arm = limits_;
        r.arm.q_rad = plant_.Measured();
      } catch (const std::exception& e) {
        r.refused = true;
        r.reason = std::string(e.what()).substr(0, kReasonBytes - 1);
        ended = std::string("the plant: ") + e.what();
      }
      EncodePlantReply(r, out);
      WriteFrame(fd, out, sizeof out, "the plant's wire");
      ++requests_;
      if (r.refused) break;
    }
  } catch (const std::exception& e) {
    ended = e.what();
  }
  ::close(fd);
  return ended;
}

RemotePlant::RemotePlant(const UdpEndpoint& arm, double connect_timeout_s, double reply_timeout_s)
    : arm_(arm), reply_timeout_s_(reply_timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(connect_timeout_s);
  const sockaddr_in s = detail::ToSockaddr(arm);
  for (;;) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("the plant's wire: a TCP socket: " + ErrnoReason());
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&s), sizeof s) == 0) break;
    const std::string why = ErrnoReason();
    ::close(fd_);
    fd_ = -1;
    if (std::chrono::steady_clock::now() >= deadline)
      throw std::runtime_error("the plant's wire: cannot connect to the arm at " + arm.ToString() + " within " +
                               Seconds(connect_timeout_s) + ": " + why);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  NoDelay(fd_);
}

RemotePlant::~RemotePlant() {
  if (fd_ >= 0) ::close(fd_);
}

PlantReply RemotePlant::Call(const PlantRequest& q) {
  uint8_t out[kPlantRequestSize], in[kPlantReplySize];
  EncodePlantRequest(q, out);
  const std::string what = "the plant's wire to " + arm_.ToString();
  WriteFrame(fd_, out, sizeof out, what);
  if (!ReadFrame(fd_, in, sizeof in, reply_timeout_s_, what)) throw PlantWireClosed(what + ": the arm's side closed the connection");
  PlantReply r;
  std::string why;
  if (!DecodePlantReply(in, sizeof in, &r, &why)) throw std::runtime_error(what + ": " + why);
  if (r.kind != q.kind) throw std::runtime_error(what + ": a reply of kind " + std::to_string(static_cast<int>(r.kind)) +
                                                 " to a request of kind " + std::to_string(static_cast<int>(q.kind)));
  if (r.refused) throw std::runtime_error(what + ": the arm refused: " + r.reason);
  return r;
}

PlantDescription RemotePlant::Describe() {
  PlantRequest q;
  q.kind = PlantRequestKind::kDescribe;
  return Call(q).arm;
}

JointVector RemotePlant::Measured() {
  PlantRequest q;
  q.kind = PlantRequestKind::kMeasure;
  return Call(q).arm.q_rad;
}

void RemotePlant::Follow(const JointVector& reference, double dt) {
  PlantRequest q;
  q.kind = PlantRequestKind::kFollow;
  q.dt_s = dt;
  q.reference_rad = reference;
  Call(q);
}

}  // namespace octsuture::hil
