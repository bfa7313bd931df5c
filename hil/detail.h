// What the bench's sources share among themselves (not part of hil/'s
// interface): a socket address from an endpoint, errno's reason, and a
// number as a message shows it.
#pragma once

#include <netinet/in.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "hil/udp.h"

namespace octsuture::hil::detail {

inline sockaddr_in ToSockaddr(const UdpEndpoint& e) {
  sockaddr_in s{};
  s.sin_family = AF_INET;
  s.sin_addr.s_addr = htonl(e.address);
  s.sin_port = htons(e.port);
  return s;
}

// the last system call's reason (errno), as strerror words it
inline std::string ErrnoReason() { return std::strerror(errno); }

// a number as a message shows it (six significant digits)
inline std::string Number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace octsuture::hil::detail
