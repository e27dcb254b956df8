#include <gtest/gtest.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <string>
#include <unordered_set>

#include "chronoscan/net/endpoint.hpp"

namespace cn = chronoscan::net;
using namespace std::string_literals;

namespace {

cn::Endpoint parse_ok(const std::string& text) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  EXPECT_TRUE(e.has_value()) << text << ": " << error;
  return e.value_or(cn::Endpoint{});
}

bool is_loopback(const cn::Endpoint& e) {
  if (e.family() == AF_INET) {
    const auto& sin = *reinterpret_cast<const sockaddr_in*>(&e.addr);
    return (ntohl(sin.sin_addr.s_addr) >> 24) == 127;
  }
  if (e.family() == AF_INET6) {
    const auto& sin6 = *reinterpret_cast<const sockaddr_in6*>(&e.addr);
    return IN6_IS_ADDR_LOOPBACK(&sin6.sin6_addr);
  }
  return false;
}

struct GoodCase {
  std::string text;
  int family;
  std::uint16_t port;
  std::string canonical;  // to_string()
};

TEST(ParseEndpoint, AcceptsNumericForms) {
  const GoodCase cases[] = {
      {"127.0.0.1:123", AF_INET, 123, "127.0.0.1:123"},
      {"0.0.0.0:0", AF_INET, 0, "0.0.0.0:0"},
      {"192.168.1.20:65535", AF_INET, 65535, "192.168.1.20:65535"},
      {"10.0.0.1:00080", AF_INET, 80, "10.0.0.1:80"},
      {":123", AF_INET, 123, "0.0.0.0:123"},
      {"*:9", AF_INET, 9, "0.0.0.0:9"},
      {"[::1]:123", AF_INET6, 123, "[::1]:123"},
      {"[::]:4000", AF_INET6, 4000, "[::]:4000"},
      {"[2001:DB8:0:0::7]:1", AF_INET6, 1, "[2001:db8::7]:1"},
      {"[::ffff:127.0.0.1]:5", AF_INET6, 5, "[::ffff:127.0.0.1]:5"},
      {"[fe80::1%1]:123", AF_INET6, 123, ""},  // zone by number; name depends on the host
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    const auto e = parse_ok(c.text);
    EXPECT_EQ(e.family(), c.family);
    EXPECT_EQ(e.port(), c.port);
    if (!c.canonical.empty()) {
      EXPECT_EQ(e.to_string(), c.canonical);
    }
    // The canonical form parses back to the same endpoint.
    EXPECT_EQ(parse_ok(e.to_string()), e) << e.to_string();
  }
}

TEST(ParseEndpoint, ZoneByInterfaceName) {
  const unsigned lo = if_nametoindex("lo");
  if (lo == 0) GTEST_SKIP() << "no interface named lo";
  const auto e = parse_ok("[fe80::1%lo]:123");
  const auto& sin6 = *reinterpret_cast<const sockaddr_in6*>(&e.addr);
  EXPECT_EQ(sin6.sin6_scope_id, lo);
  EXPECT_EQ(e.to_string(), "[fe80::1%lo]:123");
  EXPECT_EQ(parse_ok("[fe80::1%" + std::to_string(lo) + "]:123"), e);
}

TEST(ParseEndpoint, ResolvesLocalhost) {
  const auto e = parse_ok("localhost:4242");
  EXPECT_TRUE(e.family() == AF_INET || e.family() == AF_INET6) << e.family();
  EXPECT_TRUE(is_loopback(e)) << e.to_string();
  EXPECT_EQ(e.port(), 4242);
}

TEST(ParseEndpoint, RejectsBadInputWithAMessageNamingIt) {
  const std::string cases[] = {
      "",
      "127.0.0.1",
      "127.0.0.1:",
      "127.0.0.1:65536",
      "127.0.0.1:99999999999999999999",
      "127.0.0.1:-1",
      "127.0.0.1:+1",
      "127.0.0.1:12a",
      "127.0.0.1: 12",
      "127.0.0.1:0x10",
      "256.0.0.1:1",
      "1.2.3:1",
      "1.2.3.4.5:1",
      "::1:123",
      "::1",
      "[::1]123",
      "[::1]",
      "[::1]:",
      "[::1",
      "[]:1",
      "[127.0.0.1]:1",
      "[::g]:1",
      "[fe80::1%]:1",
      "[fe80::1%no-such-interface-x]:1",
      "[fe80::1%99999999999]:1",
      "hello world:1",
      "a..b:1",
      ".example:1",
      "exa$mple:1",
      "-:1",
      "-a:1",
      "a-.b:1",
      "ab-:1",
      std::string(300, 'a') + ":1",
      "host\nname:1",
      "local\0host:1"s,
      ":",
      "*:",
  };
  for (const auto& text : cases) {
    SCOPED_TRACE(text);
    std::string error;
    const auto e = cn::parse_endpoint(text, &error);
    EXPECT_FALSE(e.has_value()) << e->to_string();
    EXPECT_FALSE(error.empty());
    // The message quotes the input (control bytes escaped, long inputs cut).
    const std::string head = text.substr(0, std::min<std::size_t>(text.find_first_of("\n\0"s), 50));
    EXPECT_NE(error.find("'" + head), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    // No error pointer is fine too.
    EXPECT_FALSE(cn::parse_endpoint(text, nullptr).has_value());
  }
}

TEST(Endpoint, EmptyEndpoint) {
  const cn::Endpoint e;
  EXPECT_EQ(e.family(), AF_UNSPEC);
  EXPECT_EQ(e.port(), 0);
  EXPECT_EQ(e.to_string(), "(none)");
  EXPECT_EQ(e, cn::Endpoint{});
  EXPECT_NE(e, parse_ok("0.0.0.0:0"));
}

TEST(Endpoint, EqualityAndHash) {
  const auto a = parse_ok("127.0.0.1:123");
  auto b = parse_ok("127.0.0.1:123");
  // Only the meaningful fields count, not padding (sin_zero).
  reinterpret_cast<sockaddr_in*>(&b.addr)->sin_zero[3] = 7;
  EXPECT_EQ(a, b);
  EXPECT_EQ(cn::EndpointHash{}(a), cn::EndpointHash{}(b));
  EXPECT_NE(a, parse_ok("127.0.0.1:124"));
  EXPECT_NE(a, parse_ok("127.0.0.2:123"));
  EXPECT_NE(a, parse_ok("[::ffff:127.0.0.1]:123"));
  auto c = parse_ok("[fe80::1]:1");
  auto d = parse_ok("[fe80::1%1]:1");
  EXPECT_NE(c, d);
  reinterpret_cast<sockaddr_in6*>(&c.addr)->sin6_flowinfo = htonl(5);  // ignored
  EXPECT_EQ(c, parse_ok("[fe80::1]:1"));

  std::unordered_set<cn::Endpoint, cn::EndpointHash> set;
  for (const char* t : {"127.0.0.1:1", "127.0.0.1:2", "[::1]:1", "[::1]:1", "127.0.0.1:1"}) {
    set.insert(parse_ok(t));
  }
  EXPECT_EQ(set.size(), 3u);
}

TEST(Endpoint, FromSockaddrChecksFamilyAndLength) {
  sockaddr_in sin{};
  sin.sin_family = AF_INET;
  sin.sin_port = htons(77);
  sin.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const auto* sa = reinterpret_cast<const sockaddr*>(&sin);
  EXPECT_EQ(cn::Endpoint::from_sockaddr(sa, sizeof sin).to_string(), "127.0.0.1:77");
  EXPECT_EQ(cn::Endpoint::from_sockaddr(sa, sizeof sin - 1).family(), AF_UNSPEC);
  EXPECT_EQ(cn::Endpoint::from_sockaddr(nullptr, 0).family(), AF_UNSPEC);
  sockaddr_storage other{};
  other.ss_family = AF_UNIX;
  EXPECT_EQ(
      cn::Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&other), sizeof other).len, 0u);
}

}  // namespace
