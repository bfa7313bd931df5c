#include "hil/udp.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "hil/detail.h"

namespace octsuture::hil {

std::string UdpEndpoint::ToString() const {
  return std::to_string(address >> 24) + "." + std::to_string((address >> 16) & 255) + "." +
         std::to_string((address >> 8) & 255) + "." + std::to_string(address & 255) + ":" + std::to_string(port);
}

UdpEndpoint ParseUdpEndpoint(const std::string& host, int port, const std::string& what) {
  if (port < 0 || port > 65535)
    throw std::invalid_argument(what + ": port " + std::to_string(port) + " is not in 0 … 65535");
  UdpEndpoint e;
  e.port = static_cast<uint16_t>(port);
  const std::string h = host == "localhost" ? "127.0.0.1" : host;
  in_addr a{};
  if (h.size() > 15 || inet_pton(AF_INET, h.c_str(), &a) != 1)
    throw std::invalid_argument(what + ": '" + host.substr(0, 80) + "' is not an IPv4 address (a.b.c.d)");
  e.address = ntohl(a.s_addr);
  return e;
}

using detail::ErrnoReason;
using detail::ToSockaddr;

UdpSocket::UdpSocket(const UdpEndpoint& local) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("UDP socket for " + local.ToString() + ": " + ErrnoReason());
  const sockaddr_in s = ToSockaddr(local);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&s), sizeof s) != 0) {
    const std::string why = ErrnoReason();
    ::close(fd_);
    throw std::runtime_error("UDP: cannot bind " + local.ToString() + ": " + why);
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

long UdpSocket::Receive(uint8_t* buf, size_t capacity, double timeout_s, UdpEndpoint* from) {
  pollfd p{fd_, POLLIN, 0};
  const double t = std::max(0.0, timeout_s);
  timespec ts{static_cast<time_t>(std::floor(t)), static_cast<long>((t - std::floor(t)) * 1e9)};
  for (;;) {
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno == EINTR) continue;  // (the wait starts over: a signal is rare here)
    if (r < 0) throw std::runtime_error("UDP port " + std::to_string(port_) + ": waiting for a datagram: " + ErrnoReason());
    if (r == 0) return -1;
    break;
  }
  sockaddr_in s{};
  socklen_t len = sizeof s;
  const ssize_t n = ::recvfrom(fd_, buf, capacity, MSG_TRUNC, reinterpret_cast<sockaddr*>(&s), &len);
  if (n < 0) throw std::runtime_error("UDP port " + std::to_string(port_) + ": receiving: " + ErrnoReason());
  if (from) {
    from->address = ntohl(s.sin_addr.s_addr);
    from->port = ntohs(s.sin_port);
  }
  return static_cast<long>(n);
}

void UdpSocket::SendTo(const uint8_t* data, size_t size, const UdpEndpoint& to) {
  const sockaddr_in s = ToSockaddr(to);
  const ssize_t n = ::sendto(fd_, data, size, 0, reinterpret_cast<const sockaddr*>(&s), sizeof s);
  if (n < 0 || static_cast<size_t>(n) != size)
    throw std::runtime_error("UDP: sending " + std::to_string(size) + " bytes to " + to.ToString() + ": " +
                             (n < 0 ? ErrnoReason() : "sent in part"));
}

bool TryRealtimeScheduling(int priority) {
  if (priority < 1 || priority > 99) return false;
  sched_param p{};
  p.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
}

}  // namespace octsuture::hil
