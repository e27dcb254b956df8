// UDP endpoints (an IPv4 or IPv6 address and a port) and their text form.
//
// Text form, as accepted by parse_endpoint() and (for the first two) written by
// Endpoint::to_string():
//   "127.0.0.1:123"        IPv4 address and port
//   "[::1]:123"            IPv6 address in brackets (a zone is allowed: "[fe80::1%eth0]:123")
//   ":123", "*:123"        the IPv4 wildcard 0.0.0.0
//   "[::]:123"             the IPv6 wildcard (dual-stack when bound by UdpSocket::bind)
//   "localhost:123"        a host name, resolved with getaddrinfo (first result, system order)
// The port is always decimal (0..65535); service names are not looked up.
#pragma once

#include <sys/socket.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace chronoscan::net {

/// An IPv4 or IPv6 socket address. `len == 0` is the empty endpoint (family AF_UNSPEC).
struct Endpoint {
  sockaddr_storage addr{};
  socklen_t len = 0;

  /// AF_INET, AF_INET6, or AF_UNSPEC for the empty endpoint.
  int family() const;
  /// The port in host byte order (0 for the empty endpoint).
  std::uint16_t port() const;
  /// "127.0.0.1:123", "[::1]:123", "[fe80::1%eth0]:123"; "(none)" for the empty endpoint.
  std::string to_string() const;

  /// The address as a sockaddr pointer, for the socket calls.
  const sockaddr* sockaddr_ptr() const { return reinterpret_cast<const sockaddr*>(&addr); }

  /// Copies an AF_INET or AF_INET6 address; anything else (or a length that does not fit
  /// the family) gives the empty endpoint.
  static Endpoint from_sockaddr(const sockaddr* sa, socklen_t length);

  /// Same family, address, port and (IPv6) scope id. IPv6 flow labels are ignored, and an
  /// IPv4-mapped IPv6 address (::ffff:a.b.c.d) is not equal to the plain IPv4 one.
  bool operator==(const Endpoint& other) const;
  bool operator!=(const Endpoint& other) const { return !(*this == other); }
};

/// Hash consistent with Endpoint::operator==.
struct EndpointHash {
  std::size_t operator()(const Endpoint& e) const;
};

/// Whether a datagram from `e` can be answered by unicast: a nonzero port and an address
/// that is not unspecified, limited broadcast, multicast or reserved, i.e. false for IPv4
/// 0.0.0.0/8, 255.255.255.255, 224.0.0.0/4 (multicast) and 240.0.0.0/4 (reserved, RFC
/// 1112 sec. 4), for IPv6 :: and ff00::/8 (RFC 4291 sec. 2.7), for the IPv4-mapped forms
/// (::ffff:a.b.c.d) of the IPv4 ones, and for the empty endpoint. A directed (subnet)
/// broadcast address cannot be recognised without the interface's netmask and passes.
bool is_unicast_source(const Endpoint& e);

/// Parses "HOST:PORT", "[V6]:PORT", ":PORT" / "*:PORT" (any IPv4) or "[::]:PORT" (see the
/// file comment). HOST may be a name, resolved with getaddrinfo (only the port must be
/// numeric); a HOST of digits and dots must be a complete dotted quad. Returns nullopt on
/// failure and, if `error` is not null, stores a message that quotes `text`.
std::optional<Endpoint> parse_endpoint(std::string_view text, std::string* error);

}  // namespace chronoscan::net
