#include "chronoscan/net/access_list.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cstring>

namespace chronoscan::net {

namespace {

bool is_v4_mapped(const std::uint8_t* b) {
  static constexpr std::uint8_t kPrefix[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
  return std::memcmp(b, kPrefix, 12) == 0;
}

// Clears the bits below `prefix`.
void mask(IpAddress& a, unsigned prefix) {
  for (unsigned i = 0; i < 16; ++i) {
    const unsigned first_bit = i * 8;
    if (first_bit >= prefix) {
      a.bytes[i] = 0;
    } else if (first_bit + 8 > prefix) {
      a.bytes[i] &= static_cast<std::uint8_t>(0xff << (8 - (prefix - first_bit)));
    }
  }
}

std::string quote(std::string_view text) { return "'" + std::string(text) + "'"; }

bool fail(std::string* error, std::string message) {
  if (error) *error = std::move(message);
  return false;
}

}  // namespace

std::optional<IpAddress> IpAddress::from_endpoint(const Endpoint& e) {
  IpAddress a;
  if (e.family() == AF_INET) {
    const auto& sin = *reinterpret_cast<const sockaddr_in*>(&e.addr);
    std::memcpy(a.bytes.data(), &sin.sin_addr, 4);
    return a;
  }
  if (e.family() == AF_INET6) {
    const auto& sin6 = *reinterpret_cast<const sockaddr_in6*>(&e.addr);
    const auto* b = reinterpret_cast<const std::uint8_t*>(&sin6.sin6_addr);
    if (is_v4_mapped(b)) {
      std::memcpy(a.bytes.data(), b + 12, 4);
    } else {
      a.v6 = true;
      std::memcpy(a.bytes.data(), b, 16);
    }
    return a;
  }
  return std::nullopt;
}

std::string IpAddress::to_string() const {
  char buf[INET6_ADDRSTRLEN];
  if (!inet_ntop(v6 ? AF_INET6 : AF_INET, bytes.data(), buf, sizeof buf)) return "?";
  return buf;
}

bool Network::contains(const IpAddress& a) const {
  if (all) return true;
  if (a.v6 != base.v6) return false;
  IpAddress m = a;
  mask(m, prefix);
  return m.bytes == base.bytes;
}

std::string Network::to_string() const {
  if (all) return "all";
  return base.to_string() + "/" + std::to_string(prefix);
}

std::optional<Network> parse_network(std::string_view text, std::string* error) {
  Network n;
  if (text == "all") {
    n.all = true;
    return n;
  }
  const std::size_t slash = text.find('/');
  const std::string addr(text.substr(0, slash));
  if (addr.empty()) {
    fail(error, "network " + quote(text) + ": no address");
    return std::nullopt;
  }
  std::uint8_t b[16] = {};
  if (inet_pton(AF_INET, addr.c_str(), b) == 1) {
    std::memcpy(n.base.bytes.data(), b, 4);
  } else if (inet_pton(AF_INET6, addr.c_str(), b) == 1) {
    n.base.v6 = true;
    std::memcpy(n.base.bytes.data(), b, 16);
  } else {
    fail(error, "network " + quote(text) + ": " + quote(addr) +
                    " is not an IPv4 or IPv6 address (or 'all')");
    return std::nullopt;
  }
  const unsigned bits = n.base.bits();
  n.prefix = bits;
  if (slash != std::string_view::npos) {
    const std::string_view p = text.substr(slash + 1);
    unsigned v = 0;
    bool ok = !p.empty() && p.size() <= 3;
    for (char c : p) {
      if (c < '0' || c > '9') ok = false;
      v = v * 10 + static_cast<unsigned>(c - '0');
    }
    if (!ok || v > bits) {
      fail(error, "network " + quote(text) + ": prefix length " + quote(p) +
                      " is not a number in [0, " + std::to_string(bits) + "]");
      return std::nullopt;
    }
    n.prefix = v;
  }
  // ::ffff:a.b.c.d/P (P >= 96) is the IPv4 network a.b.c.d/(P - 96): sources are matched
  // as IPv4 after the same conversion.
  if (n.base.v6 && n.prefix >= 96 && is_v4_mapped(n.base.bytes.data())) {
    IpAddress v4;
    std::memcpy(v4.bytes.data(), n.base.bytes.data() + 12, 4);
    n.base = v4;
    n.prefix -= 96;
  }
  mask(n.base, n.prefix);
  return n;
}

void AccessList::add(bool allow, const Network& network) {
  rules_.push_back(AccessRule{allow, network});
  any_allow_ = any_allow_ || allow;
  order_.push_back(rules_.size() - 1);
  auto specificity = [this](std::size_t i) {
    const Network& n = rules_[i].network;
    return n.all ? -1 : static_cast<int>(n.prefix);
  };
  std::sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) {
    const int sa = specificity(a), sb = specificity(b);
    return sa != sb ? sa > sb : a > b;
  });
}

bool AccessList::add(bool allow, std::string_view text, std::string* error) {
  const auto n = parse_network(text, error);
  if (!n) return false;
  add(allow, *n);
  return true;
}

bool AccessList::permits(const IpAddress& a) const {
  for (std::size_t i : order_) {
    if (rules_[i].network.contains(a)) return rules_[i].allow;
  }
  return !any_allow_;
}

bool AccessList::permits(const Endpoint& e) const {
  const auto a = IpAddress::from_endpoint(e);
  return a && permits(*a);
}

std::string AccessList::to_string() const {
  if (rules_.empty()) return "allow all (no rules)";
  std::string out;
  for (const auto& r : rules_) {
    if (!out.empty()) out += ", ";
    out += (r.allow ? "allow " : "deny ") + r.network.to_string();
  }
  return out;
}

}  // namespace chronoscan::net
