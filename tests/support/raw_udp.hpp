// Hand-built IPv4 + UDP datagrams through a raw socket (IP_HDRINCL), so that the source
// address and port can be anything, port 0 and the limited broadcast included. Needs
// CAP_NET_RAW: the tests use it only inside network namespaces they create.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/ip.h>
#include <netinet/udp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace chronoscan::testing {

/// Sends `count` datagrams src:src_port -> dst:dst_port, the i-th (from 0) carrying
/// payload(i). The kernel fills in the IP checksum (and a zero source address); the UDP
/// checksum is 0, "none", as IPv4 allows (RFC 768). Returns "" or the error.
template <class Payload>
std::string send_raw_udp(in_addr src, std::uint16_t src_port, in_addr dst, std::uint16_t dst_port,
                         long count, Payload payload) {
  const int fd = ::socket(AF_INET, SOCK_RAW | SOCK_CLOEXEC, IPPROTO_RAW);  // implies HDRINCL
  if (fd < 0) return std::string("socket(SOCK_RAW): ") + std::strerror(errno);
  const int on = 1;
  (void)::setsockopt(fd, SOL_SOCKET, SO_BROADCAST, &on, sizeof on);
  std::string error;
  for (long k = 0; k < count && error.empty(); ++k) {
    const std::vector<std::uint8_t> body = payload(k);
    std::vector<std::uint8_t> pkt(sizeof(iphdr) + sizeof(udphdr) + body.size());
    iphdr ip{};
    ip.version = 4;
    ip.ihl = 5;
    ip.ttl = 64;
    ip.protocol = IPPROTO_UDP;
    ip.tot_len = htons(static_cast<std::uint16_t>(pkt.size()));
    ip.saddr = src.s_addr;
    ip.daddr = dst.s_addr;
    udphdr udp{};
    udp.source = htons(src_port);
    udp.dest = htons(dst_port);
    udp.len = htons(static_cast<std::uint16_t>(sizeof(udphdr) + body.size()));
    udp.check = 0;
    std::memcpy(pkt.data(), &ip, sizeof ip);
    std::memcpy(pkt.data() + sizeof ip, &udp, sizeof udp);
    std::memcpy(pkt.data() + sizeof ip + sizeof udp, body.data(), body.size());
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr = dst;
    if (::sendto(fd, pkt.data(), pkt.size(), 0, reinterpret_cast<const sockaddr*>(&to),
                 sizeof to) != static_cast<ssize_t>(pkt.size())) {
      error = std::string("raw sendto: ") + std::strerror(errno);
    }
  }
  ::close(fd);
  return error;
}

}  // namespace chronoscan::testing
