#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "chronoscan/net/access_list.hpp"

namespace cn = chronoscan::net;

namespace {

cn::IpAddress ip(const std::string& text) {
  const auto n = cn::parse_network(text, nullptr);
  EXPECT_TRUE(n && !n->all && n->prefix == n->base.bits()) << text;
  return n ? n->base : cn::IpAddress{};
}

cn::Endpoint endpoint(const std::string& text) {
  const auto e = cn::parse_endpoint(text, nullptr);
  EXPECT_TRUE(e.has_value()) << text;
  return e.value_or(cn::Endpoint{});
}

cn::AccessList list(const std::vector<std::pair<bool, std::string>>& rules) {
  cn::AccessList l;
  for (const auto& [allow, text] : rules) {
    std::string error;
    EXPECT_TRUE(l.add(allow, text, &error)) << error;
  }
  return l;
}

}  // namespace

TEST(ParseNetwork, AcceptsTheForms) {
  const std::pair<const char*, const char*> cases[] = {
      {"all", "all"},
      {"10.0.0.0/8", "10.0.0.0/8"},
      {"10.1.2.3/8", "10.0.0.0/8"},  // host bits ignored
      {"10.1.2.3", "10.1.2.3/32"},
      {"0.0.0.0/0", "0.0.0.0/0"},
      {"192.168.1.128/25", "192.168.1.128/25"},
      {"192.168.1.200/25", "192.168.1.128/25"},
      {"::1", "::1/128"},
      {"fe80::/10", "fe80::/10"},
      {"febf:ffff::/10", "fe80::/10"},
      {"::/0", "::/0"},
      {"2001:DB8::/32", "2001:db8::/32"},
      {"2001:db8:1:2:3:4:5:6/64", "2001:db8:1:2::/64"},
      {"::ffff:10.0.0.0/104", "10.0.0.0/8"},  // v4-mapped is IPv4
      {"::ffff:127.0.0.1", "127.0.0.1/32"},
      {"10.0.0.0/08", "10.0.0.0/8"},
  };
  for (const auto& [text, canonical] : cases) {
    SCOPED_TRACE(text);
    std::string error;
    const auto n = cn::parse_network(text, &error);
    ASSERT_TRUE(n.has_value()) << error;
    EXPECT_EQ(n->to_string(), canonical);
  }
}

TEST(ParseNetwork, RejectsNamingTheText) {
  const char* cases[] = {"",          "10.0.0.0/33",   "::/129",    "10.0.0/8",     "abc",
                         "10.0.0.0/", "10.0.0.0/8x",   "/8",        "fe80::1%eth0", "10.0.0.0/-1",
                         "all/8",     "10.0.0.0/1000", " 10.0.0.1", "ALL",          "10.0.0.256",
                         "localhost"};
  for (const char* text : cases) {
    SCOPED_TRACE(text);
    std::string error;
    EXPECT_FALSE(cn::parse_network(text, &error).has_value());
    EXPECT_NE(error.find(std::string("'") + text + "'"), std::string::npos) << error;
  }
}

TEST(AccessList, EmptyAllowsEverything) {
  const cn::AccessList l;
  EXPECT_TRUE(l.permits(ip("10.1.2.3")));
  EXPECT_TRUE(l.permits(ip("::1")));
  EXPECT_FALSE(l.permits(cn::Endpoint{}));
}

TEST(AccessList, UnmatchedFollowsWhetherThereAreAllowRules) {
  const auto only_deny = list({{false, "10.0.0.0/8"}});
  EXPECT_FALSE(only_deny.permits(ip("10.1.1.1")));
  EXPECT_TRUE(only_deny.permits(ip("11.1.1.1")));
  EXPECT_TRUE(only_deny.permits(ip("2001:db8::1")));
  const auto with_allow = list({{true, "10.0.0.0/8"}, {false, "192.168.0.0/16"}});
  EXPECT_TRUE(with_allow.permits(ip("10.1.1.1")));
  EXPECT_FALSE(with_allow.permits(ip("11.1.1.1")));
  EXPECT_FALSE(with_allow.permits(ip("2001:db8::1")));
}

TEST(AccessList, MostSpecificWinsWhateverTheOrder) {
  for (const bool deny_first : {false, true}) {
    SCOPED_TRACE(deny_first);
    const auto l = deny_first ? list({{false, "10.1.0.0/16"}, {true, "10.0.0.0/8"}})
                              : list({{true, "10.0.0.0/8"}, {false, "10.1.0.0/16"}});
    EXPECT_FALSE(l.permits(ip("10.1.2.3")));
    EXPECT_TRUE(l.permits(ip("10.2.2.3")));
    EXPECT_FALSE(l.permits(ip("11.0.0.1")));  // there are allow rules
  }
  // A single address beats its network; "all" is weaker than /0.
  const auto l = list({{false, "all"}, {true, "0.0.0.0/0"}, {false, "10.0.0.7"}});
  EXPECT_TRUE(l.permits(ip("8.8.8.8")));
  EXPECT_FALSE(l.permits(ip("10.0.0.7")));
  EXPECT_FALSE(l.permits(ip("::1")));  // only "all" matches IPv6
}

TEST(AccessList, LaterRuleWinsATie) {
  EXPECT_FALSE(list({{true, "10.0.0.0/8"}, {false, "10.9.9.9/8"}}).permits(ip("10.1.1.1")));
  EXPECT_TRUE(list({{false, "10.0.0.0/8"}, {true, "10.0.0.0/8"}}).permits(ip("10.1.1.1")));
  EXPECT_TRUE(list({{false, "all"}, {true, "all"}}).permits(ip("::2")));
}

TEST(AccessList, FamiliesAndMappedSources) {
  const auto l = list({{false, "all"}, {true, "127.0.0.0/8"}, {true, "::1"}});
  EXPECT_TRUE(l.permits(endpoint("127.0.0.1:5")));
  EXPECT_TRUE(l.permits(endpoint("[::ffff:127.0.0.2]:5")));  // dual-stack socket's view
  EXPECT_TRUE(l.permits(endpoint("[::1]:5")));
  EXPECT_FALSE(l.permits(endpoint("[::2]:5")));
  EXPECT_FALSE(l.permits(endpoint("10.0.0.1:5")));
  // An IPv6 rule never matches IPv4 (and ::/0 does not cover the v4-mapped range's IPv4).
  const auto v6 = list({{false, "::/0"}});
  EXPECT_FALSE(v6.permits(ip("2001:db8::1")));
  EXPECT_TRUE(v6.permits(endpoint("[::ffff:10.0.0.1]:5")));
  EXPECT_EQ(list({{true, "10.0.0.0/8"}, {false, "all"}}).to_string(), "allow 10.0.0.0/8, deny all");
}

// A brute-force oracle written from the documented rule, bit by bit, against seeded random
// rules and addresses clustered so that networks nest and collide.
TEST(AccessList, MatchesBruteForceOracle) {
  std::mt19937_64 rng(20240613);
  auto bit = [](const cn::IpAddress& a, unsigned i) { return (a.bytes[i / 8] >> (7 - i % 8)) & 1; };
  auto random_address = [&](bool v6) {
    cn::IpAddress a;
    a.v6 = v6;
    // A few bases, then random low bits: many addresses share long prefixes.
    const std::uint64_t base = rng() % 3;
    for (unsigned i = 0; i < a.bits(); ++i) {
      const bool low = i >= a.bits() - (rng() % (a.bits() + 1));
      const unsigned b =
          low ? static_cast<unsigned>(rng() & 1) : static_cast<unsigned>((base >> (i % 2)) & 1);
      a.bytes[i / 8] = static_cast<std::uint8_t>(a.bytes[i / 8] | (b << (7 - i % 8)));
    }
    return a;
  };
  for (int trial = 0; trial < 300; ++trial) {
    cn::AccessList l;
    struct R {
      bool allow;
      bool all;
      cn::IpAddress a;
      unsigned prefix;
    };
    std::vector<R> rules;
    const int n_rules = static_cast<int>(rng() % 8);
    for (int i = 0; i < n_rules; ++i) {
      R r{(rng() & 1) != 0, rng() % 10 == 0, random_address(rng() % 2 == 0), 0};
      r.prefix = static_cast<unsigned>(rng() % (r.a.bits() + 1));
      // Through the parser, in text form.
      const std::string text = r.all ? "all" : r.a.to_string() + "/" + std::to_string(r.prefix);
      std::string error;
      ASSERT_TRUE(l.add(r.allow, text, &error)) << error;
      rules.push_back(r);
    }
    for (int q = 0; q < 200; ++q) {
      const cn::IpAddress a = random_address(rng() % 2 == 0);
      // Oracle: best = the longest matching prefix ("all" counts as -1), latest on ties.
      int best_len = -2;
      bool decision = true;
      bool any_allow = false;
      for (const R& r : rules) {
        any_allow = any_allow || r.allow;
        bool match = r.all;
        int len = -1;
        if (!r.all && r.a.v6 == a.v6) {
          match = true;
          for (unsigned i = 0; i < r.prefix; ++i) match = match && bit(r.a, i) == bit(a, i);
          len = static_cast<int>(r.prefix);
        }
        if (match && len >= best_len) {
          best_len = len;
          decision = r.allow;
        }
      }
      if (best_len == -2) decision = !any_allow;
      ASSERT_EQ(l.permits(a), decision)
          << "trial " << trial << ": " << l.to_string() << " for " << a.to_string();
    }
  }
}
