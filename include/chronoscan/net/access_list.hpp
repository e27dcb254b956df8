// Access control for the time server: allow/deny rules of IP networks, as chrony's `allow`
// and `deny` directives (but see the exact rule below, which is ours).
//
// Rule text (parse_network): "all" (every IPv4 and IPv6 address), an address ("10.1.2.3",
// "::1": the single address), or a network in CIDR form ("10.0.0.0/8", "fe80::/10"). Host
// bits below the prefix are ignored ("10.1.2.3/8" is 10.0.0.0/8). IPv6 zones ("%eth0") are
// not accepted. IPv4-mapped IPv6 ("::ffff:10.0.0.0/104") is the IPv4 network, and sources
// arriving as v4-mapped addresses on a dual-stack socket are matched as IPv4.
//
// Decision (AccessList::permits): of the rules that contain the address, the most specific
// one decides, i.e. the longest prefix of the address's family; "all" is less specific
// than any network, even /0. Between equally specific rules (the same network given twice)
// the later one decides. When no rule contains the address: allowed if the list has no
// allow rule at all (an empty list, or only denies), denied otherwise.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/net/endpoint.hpp"

namespace chronoscan::net {

/// An IP address without a port. IPv4 addresses are held in bytes[0..3].
struct IpAddress {
  bool v6 = false;
  std::array<std::uint8_t, 16> bytes{};

  /// The address of an AF_INET or AF_INET6 endpoint; an IPv4-mapped IPv6 address
  /// (::ffff:a.b.c.d) becomes the IPv4 one. nullopt for the empty endpoint.
  static std::optional<IpAddress> from_endpoint(const Endpoint& e);
  /// Bits in the address: 32 or 128.
  unsigned bits() const { return v6 ? 128u : 32u; }
  /// "10.1.2.3", "2001:db8::1".
  std::string to_string() const;
};

/// A network: an address and a prefix length, or every address ("all").
struct Network {
  bool all = false;     ///< matches every IPv4 and IPv6 address
  IpAddress base;       ///< host bits are zero
  unsigned prefix = 0;  ///< 0..32 (IPv4) or 0..128 (IPv6)

  bool contains(const IpAddress& a) const;
  /// "all", "10.0.0.0/8", "::1/128".
  std::string to_string() const;
};

/// Parses "all", an address or ADDR/PREFIX (see the file comment). Returns nullopt on
/// failure and, if `error` is not null, stores a message quoting `text`.
std::optional<Network> parse_network(std::string_view text, std::string* error);

struct AccessRule {
  bool allow = true;
  Network network;
};

class AccessList {
 public:
  /// Appends a rule (later rules win ties).
  void add(bool allow, const Network& network);
  /// Parses `text` with parse_network() and appends it; false (and `error`) on failure.
  bool add(bool allow, std::string_view text, std::string* error);

  /// Whether a request from `a` may be answered (see the file comment).
  bool permits(const IpAddress& a) const;
  /// As above for an endpoint's address; the empty endpoint is never permitted.
  bool permits(const Endpoint& e) const;

  bool empty() const { return rules_.empty(); }
  /// The rules in the order they were added.
  const std::vector<AccessRule>& rules() const { return rules_; }
  /// "allow 10.0.0.0/8, deny all"; "allow all (no rules)" for an empty list.
  std::string to_string() const;

 private:
  std::vector<AccessRule> rules_;
  // Indices into rules_, most specific first, later before earlier among equals: the first
  // match in this order decides.
  std::vector<std::size_t> order_;
  bool any_allow_ = false;
};

}  // namespace chronoscan::net
