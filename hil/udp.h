// A UDP socket for the EGM link (IPv4): bind, wait for a datagram with a
// timeout, send to an address.  Nothing here allocates after Bind.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace octsuture::hil {

struct UdpEndpoint {
  uint32_t address = 0;  // IPv4, host byte order
  uint16_t port = 0;
  bool operator==(const UdpEndpoint&) const = default;
  std::string ToString() const;  // a.b.c.d:port
};

// "a.b.c.d" (or "localhost", "0.0.0.0" for every interface) and a port;
// throws std::invalid_argument naming `what` and the text
UdpEndpoint ParseUdpEndpoint(const std::string& host, int port, const std::string& what);

class UdpSocket {
 public:
  // bound to the endpoint (port 0: a free one); throws std::runtime_error
  // naming the endpoint and the system's reason
  explicit UdpSocket(const UdpEndpoint& local);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  uint16_t port() const { return port_; }  // the bound port

  // Waits up to timeout_s (0: only what is already there) for a datagram:
  // its size, which is more than capacity when it did not fit (the rest is
  // lost), with its sender in *from; -1 when none came in time.  Throws
  // std::runtime_error on a socket error.
  long Receive(uint8_t* buf, size_t capacity, double timeout_s, UdpEndpoint* from);
  // throws std::runtime_error naming the address on a socket error
  void SendTo(const uint8_t* data, size_t size, const UdpEndpoint& to);

 private:
  int fd_ = -1;
  uint16_t port_ = 0;
};

// The calling thread under SCHED_FIFO at `priority` (1 … 99) where the
// system allows it (root, or CAP_SYS_NICE): a cycle's answer then waits for
// no ordinary process.  False (the thread unchanged) where it does not.
bool TryRealtimeScheduling(int priority);

}  // namespace octsuture::hil
