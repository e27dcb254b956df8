#include "chronoscan/net/endpoint.hpp"

#include <arpa/inet.h>
#include <net/if.h>
#include <netdb.h>
#include <netinet/in.h>

#include <cerrno>
#include <cstring>

#include "chronoscan/common/os_error.hpp"

namespace chronoscan::net {

namespace {

using common::os_error;

const sockaddr_in& v4(const Endpoint& e) { return *reinterpret_cast<const sockaddr_in*>(&e.addr); }
const sockaddr_in6& v6(const Endpoint& e) {
  return *reinterpret_cast<const sockaddr_in6*>(&e.addr);
}

/// `text` for an error message: at most 200 characters, control bytes as \xNN.
std::string quoted(std::string_view text) {
  static const char hex[] = "0123456789abcdef";
  std::string out = "'";
  const std::size_t limit = 200;
  for (std::size_t i = 0; i < text.size() && i < limit; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (text.size() > limit) out += "...";
  return out + "'";
}

bool all_of(std::string_view s, bool (*pred)(char)) {
  for (char c : s) {
    if (!pred(c)) return false;
  }
  return true;
}
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_digit_or_dot(char c) { return is_digit(c) || c == '.'; }
bool is_alnum(char c) { return is_digit(c) || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

/// Decimal 0..65535, digits only.
std::optional<std::uint16_t> parse_port(std::string_view s) {
  if (s.empty() || !all_of(s, is_digit)) return std::nullopt;
  unsigned value = 0;
  for (char c : s) {
    value = value * 10 + static_cast<unsigned>(c - '0');
    if (value > 65535) return std::nullopt;
  }
  return static_cast<std::uint16_t>(value);
}

/// A plausible DNS host name: labels of letters, digits, '-' and '_' (not starting or
/// ending with '-'), separated by single dots (one trailing dot allowed), at most 253
/// characters and 63 per label. Anything else is rejected without asking the resolver.
bool plausible_host_name(std::string_view s) {
  if (s.empty() || s.size() > 253) return false;
  std::size_t label = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '.') {
      if (label == 0 || s[i - 1] == '-') return false;
      label = 0;
    } else if (is_alnum(c) || c == '_' || (c == '-' && label > 0)) {
      if (++label > 63) return false;
    } else {
      return false;
    }
  }
  return s.back() != '-';
}

Endpoint make_v4(const in_addr& a, std::uint16_t port) {
  Endpoint e;
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = htons(port);
  sin.sin_addr = a;
  std::memcpy(&e.addr, &sin, sizeof sin);
  e.len = sizeof sin;
  return e;
}

Endpoint make_v6(const in6_addr& a, std::uint32_t scope, std::uint16_t port) {
  Endpoint e;
  sockaddr_in6 sin6{};
  sin6.sin6_family = AF_INET6;
  sin6.sin6_port = htons(port);
  sin6.sin6_addr = a;
  sin6.sin6_scope_id = scope;
  std::memcpy(&e.addr, &sin6, sizeof sin6);
  e.len = sizeof sin6;
  return e;
}

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace

int Endpoint::family() const {
  if (len == 0) return AF_UNSPEC;
  return addr.ss_family;
}

std::uint16_t Endpoint::port() const {
  switch (family()) {
    case AF_INET:
      return ntohs(v4(*this).sin_port);
    case AF_INET6:
      return ntohs(v6(*this).sin6_port);
    default:
      return 0;
  }
}

std::string Endpoint::to_string() const {
  char text[INET6_ADDRSTRLEN] = {};
  switch (family()) {
    case AF_INET:
      if (!inet_ntop(AF_INET, &v4(*this).sin_addr, text, sizeof text)) return "(invalid)";
      return std::string(text) + ":" + std::to_string(port());
    case AF_INET6: {
      if (!inet_ntop(AF_INET6, &v6(*this).sin6_addr, text, sizeof text)) return "(invalid)";
      std::string out = "[";
      out += text;
      if (const std::uint32_t scope = v6(*this).sin6_scope_id; scope != 0) {
        char name[IF_NAMESIZE] = {};
        out += '%';
        out += if_indextoname(scope, name) ? std::string(name) : std::to_string(scope);
      }
      return out + "]:" + std::to_string(port());
    }
    default:
      return "(none)";
  }
}

Endpoint Endpoint::from_sockaddr(const sockaddr* sa, socklen_t length) {
  Endpoint e;
  if (sa == nullptr) return e;
  if (sa->sa_family == AF_INET && length >= static_cast<socklen_t>(sizeof(sockaddr_in))) {
    std::memcpy(&e.addr, sa, sizeof(sockaddr_in));
    e.len = sizeof(sockaddr_in);
  } else if (sa->sa_family == AF_INET6 && length >= static_cast<socklen_t>(sizeof(sockaddr_in6))) {
    std::memcpy(&e.addr, sa, sizeof(sockaddr_in6));
    e.len = sizeof(sockaddr_in6);
  }
  return e;
}

bool Endpoint::operator==(const Endpoint& other) const {
  if (family() != other.family()) return false;
  switch (family()) {
    case AF_INET:
      return v4(*this).sin_port == v4(other).sin_port &&
             v4(*this).sin_addr.s_addr == v4(other).sin_addr.s_addr;
    case AF_INET6:
      return v6(*this).sin6_port == v6(other).sin6_port &&
             v6(*this).sin6_scope_id == v6(other).sin6_scope_id &&
             std::memcmp(&v6(*this).sin6_addr, &v6(other).sin6_addr, sizeof(in6_addr)) == 0;
    default:
      return true;
  }
}

std::size_t EndpointHash::operator()(const Endpoint& e) const {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  const int family = e.family();
  h = fnv1a(h, &family, sizeof family);
  if (family == AF_INET) {
    h = fnv1a(h, &v4(e).sin_port, sizeof v4(e).sin_port);
    h = fnv1a(h, &v4(e).sin_addr, sizeof v4(e).sin_addr);
  } else if (family == AF_INET6) {
    h = fnv1a(h, &v6(e).sin6_port, sizeof v6(e).sin6_port);
    h = fnv1a(h, &v6(e).sin6_addr, sizeof v6(e).sin6_addr);
    h = fnv1a(h, &v6(e).sin6_scope_id, sizeof v6(e).sin6_scope_id);
  }
  return static_cast<std::size_t>(h);
}

namespace {

/// IPv4 address (host byte order) that is not a unicast source: 0.0.0.0/8 ("this
/// network", RFC 1122 sec. 3.2.1.3: only a source while booting, never answerable),
/// 224.0.0.0/4 multicast and 240.0.0.0/4 reserved, which includes 255.255.255.255.
bool is_non_unicast_v4(std::uint32_t a) { return (a >> 24) == 0 || (a >> 28) >= 0xe; }

}  // namespace

bool is_unicast_source(const Endpoint& e) {
  if (e.port() == 0) return false;
  switch (e.family()) {
    case AF_INET:
      return !is_non_unicast_v4(ntohl(v4(e).sin_addr.s_addr));
    case AF_INET6: {
      const in6_addr& a = v6(e).sin6_addr;
      if (IN6_IS_ADDR_UNSPECIFIED(&a) || IN6_IS_ADDR_MULTICAST(&a)) return false;
      if (IN6_IS_ADDR_V4MAPPED(&a)) {
        std::uint32_t v = 0;
        std::memcpy(&v, a.s6_addr + 12, sizeof v);
        return !is_non_unicast_v4(ntohl(v));
      }
      return true;
    }
    default:
      return false;
  }
}

std::optional<Endpoint> parse_endpoint(std::string_view text, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<Endpoint> {
    if (error) *error = "endpoint " + quoted(text) + ": " + why;
    return std::nullopt;
  };
  if (text.empty()) return fail("empty (expected HOST:PORT, [IPV6]:PORT or :PORT)");

  std::string_view host, port_text;
  bool bracketed = false;
  if (text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos) return fail("missing ']' after the IPv6 address");
    host = text.substr(1, close - 1);
    const auto rest = text.substr(close + 1);
    if (rest.empty() || rest.front() != ':') return fail("expected ':PORT' after ']'");
    port_text = rest.substr(1);
    bracketed = true;
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string_view::npos) return fail("missing ':PORT'");
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) {
      return fail("IPv6 addresses must be in brackets, e.g. [::1]:123");
    }
  }
  const auto port = parse_port(port_text);
  if (!port) return fail("port must be a decimal number from 0 to 65535");

  if (bracketed) {
    if (host.empty()) return fail("empty IPv6 address");
    const auto percent = host.find('%');
    const std::string address(host.substr(0, percent));
    in6_addr a{};
    if (inet_pton(AF_INET6, address.c_str(), &a) != 1) return fail("not an IPv6 address");
    std::uint32_t scope = 0;
    if (percent != std::string_view::npos) {
      const auto zone = host.substr(percent + 1);
      if (zone.empty() || zone.size() >= IF_NAMESIZE) return fail("bad IPv6 zone");
      if (all_of(zone, is_digit)) {
        std::uint64_t value = 0;
        for (char c : zone) {
          value = value * 10 + static_cast<std::uint64_t>(c - '0');
          if (value > 0xffffffffULL) return fail("bad IPv6 zone");
        }
        scope = static_cast<std::uint32_t>(value);
      } else {
        scope = if_nametoindex(std::string(zone).c_str());
        if (scope == 0) return fail("unknown interface '" + std::string(zone) + "'");
      }
    }
    return make_v6(a, scope, *port);
  }

  if (host.empty() || host == "*") {
    in_addr any{};
    any.s_addr = htonl(INADDR_ANY);
    return make_v4(any, *port);
  }
  if (all_of(host, is_digit_or_dot)) {
    in_addr a{};
    if (inet_pton(AF_INET, std::string(host).c_str(), &a) != 1) {
      return fail("not a valid IPv4 address");
    }
    return make_v4(a, *port);
  }
  if (!plausible_host_name(host)) return fail("not a valid address or host name");

  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* results = nullptr;
  const std::string name(host);
  const int rc = getaddrinfo(name.c_str(), nullptr, &hints, &results);
  if (rc != 0) {
    const std::string why = rc == EAI_SYSTEM ? os_error(errno) : gai_strerror(rc);
    return fail("cannot resolve '" + name + "': " + why);
  }
  std::optional<Endpoint> found;
  for (const addrinfo* r = results; r != nullptr && !found; r = r->ai_next) {
    Endpoint e = Endpoint::from_sockaddr(r->ai_addr, r->ai_addrlen);
    if (e.family() == AF_INET) {
      found = make_v4(v4(e).sin_addr, *port);
    } else if (e.family() == AF_INET6) {
      found = make_v6(v6(e).sin6_addr, v6(e).sin6_scope_id, *port);
    }
  }
  freeaddrinfo(results);
  if (!found) return fail("'" + name + "' has no IPv4 or IPv6 address");
  return found;
}

}  // namespace chronoscan::net
