#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "chronoscan/sync/time.hpp"

namespace cs = chronoscan::sync;

TEST(ParseSeconds, TableDriven) {
  struct Case {
    const char* text;
    bool ok;
    std::int64_t ns;
  };
  const Case cases[] = {
      {"0", true, 0},
      {"1", true, 1000000000},
      {"-1", true, -1000000000},
      {"+2.5", true, 2500000000},
      {"0.000000001", true, 1},
      {"0.0000000005", true, 1},    // tie rounds away from zero
      {"-0.0000000005", true, -1},  // ... on both sides
      {"0.0000000004999", true, 0},
      {"1700000000.123456789", true, 1700000000123456789},
      {"1700000000.1234567894", true, 1700000000123456789},
      {"1700000000.1234567895", true, 1700000000123456790},
      {"1e-3", true, 1000000},
      {"1.5E2", true, 150000000000},
      {"  3.0 ", true, 3000000000},
      {"4.\r", true, 4000000000},
      {".5", true, 500000000},
      {"9223372036.854775807", true, std::numeric_limits<std::int64_t>::max()},
      {"-9223372036.854775808", true, std::numeric_limits<std::int64_t>::min()},
      {"9223372036.854775808", false, 0},
      {"1e300", false, 0},
      {"1e-300", true, 0},
      {"", false, 0},
      {"-", false, 0},
      {".", false, 0},
      {"abc", false, 0},
      {"1.2.3", false, 0},
      {"1e", false, 0},
      {"1e+", false, 0},
      {"nan", false, 0},
      {"inf", false, 0},
      {"12x", false, 0},
      {"0x10", false, 0},
  };
  for (const auto& c : cases) {
    const auto got = cs::parse_seconds_ns(c.text);
    EXPECT_EQ(got.has_value(), c.ok) << "input '" << c.text << "'";
    if (got && c.ok) {
      EXPECT_EQ(*got, c.ns) << "input '" << c.text << "'";
    }
  }
}

TEST(FormatSeconds, RoundTripsEveryNanosecond) {
  const std::int64_t values[] = {0,
                                 1,
                                 -1,
                                 999999999,
                                 -1000000000,
                                 1700000000123456789,
                                 std::numeric_limits<std::int64_t>::max(),
                                 std::numeric_limits<std::int64_t>::min()};
  for (auto v : values) {
    const std::string text = cs::format_seconds(v);
    const auto back = cs::parse_seconds_ns(text);
    ASSERT_TRUE(back.has_value()) << text;
    EXPECT_EQ(*back, v) << text;
  }
  EXPECT_EQ(cs::format_seconds(-1), "-0.000000001");
  EXPECT_EQ(cs::format_seconds(1500000000), "1.500000000");
}

TEST(Exchange, BoundsFollowEquations64And67) {
  cs::Exchange e{cs::ClientTime::from_ns(100), cs::ServerTime::from_ns(1000),
                 cs::ServerTime::from_ns(1010), cs::ClientTime::from_ns(130)};
  EXPECT_EQ(e.lower_bound().count(), 100 - 1000);
  EXPECT_EQ(e.upper_bound().count(), 130 - 1010);
  EXPECT_EQ(e.round_trip().count(), 30 - 10);
  EXPECT_TRUE(cs::validate(e).empty());
  e.client_recv = cs::ClientTime::from_ns(99);
  EXPECT_FALSE(cs::validate(e).empty());
}

TEST(Exchange, ValidateRejectsReadingsTooFarApart) {
  const auto big = std::numeric_limits<std::int64_t>::max();
  cs::Exchange e{cs::ClientTime::from_ns(-big), cs::ServerTime::from_ns(big - 10),
                 cs::ServerTime::from_ns(big), cs::ClientTime::from_ns(-big + 5)};
  EXPECT_NE(cs::validate(e).find("too far apart"), std::string::npos);
}
