#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/common/text.hpp"

namespace cc = chronoscan::common;
using cc::NumberStatus;

TEST(Text, TrimAndSplit) {
  EXPECT_EQ(cc::trim(" \t a b \r\f\v"), "a b");
  EXPECT_EQ(cc::trim("\n x \n"), "\n x \n");  // newlines are not trimmed
  EXPECT_EQ(cc::trim("   "), "");
  EXPECT_EQ(cc::split_ws("  a\tbb  c\r"), (std::vector<std::string_view>{"a", "bb", "c"}));
  EXPECT_TRUE(cc::split_ws(" \t ").empty());
  EXPECT_TRUE(cc::is_space('\v'));
  EXPECT_FALSE(cc::is_space('\n'));
}

TEST(Text, QuoteIsSafeForHostileBytes) {
  struct Case {
    std::string in;
    std::string out;
  };
  const std::string forty(40, 'a');
  const Case cases[] = {
      {"", "''"},
      {"abc", "'abc'"},
      {"it's", "'it\\x27s'"},
      {std::string("a\0b", 3), "'a\\x00b'"},
      {"\x1b[31m\n\x7f\xff", "'\\x1b[31m\\x0a\\x7f\\xff'"},
      {forty, "'" + forty + "'"},
      {forty + "b", "'" + forty + "...'"},
  };
  for (const auto& c : cases) EXPECT_EQ(cc::quote(c.in), c.out) << c.in;
  EXPECT_EQ(cc::quote("abcdef", 3), "'abc...'");
  EXPECT_EQ(cc::quote("\x01\x02", 1), "'\\x01...'");
}

TEST(Text, EndsWithCi) {
  EXPECT_TRUE(cc::ends_with_ci("scan.PLY", ".ply"));
  EXPECT_TRUE(cc::ends_with_ci("a.ply", ".ply"));
  EXPECT_TRUE(cc::ends_with_ci("x", ""));
  EXPECT_FALSE(cc::ends_with_ci("ply", ".ply"));
  EXPECT_FALSE(cc::ends_with_ci("a.plyx", ".ply"));
}

TEST(Text, ParseReal) {
  struct Case {
    const char* in;
    NumberStatus status;
    double value;
  };
  const double inf = std::numeric_limits<double>::infinity();
  const Case cases[] = {
      {"0", NumberStatus::kOk, 0},
      {"1.5", NumberStatus::kOk, 1.5},
      {"-2.5e3", NumberStatus::kOk, -2500},
      {"+7", NumberStatus::kOk, 7},
      {".5", NumberStatus::kOk, 0.5},
      {"5.", NumberStatus::kOk, 5},
      {"1E2", NumberStatus::kOk, 100},
      {"1.7976931348623157e308", NumberStatus::kOk, 1.7976931348623157e308},
      {"", NumberStatus::kNotANumber, 0},
      {"+", NumberStatus::kNotANumber, 0},
      {"-", NumberStatus::kNotANumber, 0},
      {"++1", NumberStatus::kNotANumber, 0},
      {"+-1", NumberStatus::kNotANumber, 0},
      {"--1", NumberStatus::kNotANumber, 0},
      {" 1", NumberStatus::kNotANumber, 0},
      {"1 ", NumberStatus::kNotANumber, 0},
      {"1,5", NumberStatus::kNotANumber, 0},
      {"0x10", NumberStatus::kNotANumber, 0},
      {"1e", NumberStatus::kNotANumber, 0},
      {"e5", NumberStatus::kNotANumber, 0},
      {"abc", NumberStatus::kNotANumber, 0},
      {"1e999", NumberStatus::kOutOfRange, 0},
      {"-1e999", NumberStatus::kOutOfRange, 0},
      {"inf", NumberStatus::kNotFinite, inf},
      {"-inf", NumberStatus::kNotFinite, -inf},
      {"+infinity", NumberStatus::kNotFinite, inf},
      {"nan", NumberStatus::kNotFinite, 0},
  };
  for (const auto& c : cases) {
    double v = -12345;
    EXPECT_EQ(cc::parse_real(c.in, &v), c.status) << "'" << c.in << "'";
    if (c.status == NumberStatus::kOk || (c.status == NumberStatus::kNotFinite && c.value != 0)) {
      EXPECT_EQ(v, c.value) << c.in;
    }
    if (c.status == NumberStatus::kNotANumber || c.status == NumberStatus::kOutOfRange) {
      EXPECT_EQ(v, -12345) << c.in << ": *out is left alone";
    }
    EXPECT_EQ(cc::parse_double(c.in).has_value(), c.status == NumberStatus::kOk) << c.in;
  }
}

TEST(Text, ParseIntegers) {
  struct Case {
    const char* in;
    std::optional<std::int64_t> i;
    std::optional<std::uint64_t> u;
  };
  const Case cases[] = {
      {"0", 0, 0u},
      {"42", 42, 42u},
      {"+42", 42, 42u},
      {"-42", -42, std::nullopt},
      {"007", 7, 7u},
      {"9223372036854775807", INT64_MAX, 9223372036854775807u},
      {"-9223372036854775808", INT64_MIN, std::nullopt},
      {"9223372036854775808", std::nullopt, 9223372036854775808u},
      {"18446744073709551615", std::nullopt, UINT64_MAX},
      {"18446744073709551616", std::nullopt, std::nullopt},
      {"-9223372036854775809", std::nullopt, std::nullopt},
      {"", std::nullopt, std::nullopt},
      {"+", std::nullopt, std::nullopt},
      {"+-1", std::nullopt, std::nullopt},
      {" 1", std::nullopt, std::nullopt},
      {"1 ", std::nullopt, std::nullopt},
      {"1.0", std::nullopt, std::nullopt},
      {"1e3", std::nullopt, std::nullopt},
      {"0x10", std::nullopt, std::nullopt},
      {"nan", std::nullopt, std::nullopt},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(cc::parse_int(c.in), c.i) << "'" << c.in << "'";
    EXPECT_EQ(cc::parse_uint(c.in), c.u) << "'" << c.in << "'";
  }
  std::int64_t v = 5;
  EXPECT_EQ(cc::parse_integer("99999999999999999999", &v), NumberStatus::kOutOfRange);
  EXPECT_EQ(cc::parse_integer("12x", &v), NumberStatus::kNotANumber);
  EXPECT_EQ(v, 5);
}

TEST(Text, ToNumberThrowsNamingTheField) {
  EXPECT_EQ(cc::to_double("2.5", "--rate"), 2.5);
  EXPECT_EQ(cc::to_int("-3", "--n"), -3);
  try {
    cc::to_double("fast", "--rate");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--rate: 'fast' is not a number");
  }
  try {
    cc::to_int("1.5", "--n");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--n: '1.5' is not a number");
  }
  EXPECT_THROW(cc::to_double("nan", "x"), std::invalid_argument);
  EXPECT_THROW(cc::to_double("1e999", "x"), std::invalid_argument);
}

TEST(Text, Lists) {
  EXPECT_EQ(cc::split_list("a", "w"), (std::vector<std::string>{"a"}));
  EXPECT_EQ(cc::split_list("a,b c,d", "w"), (std::vector<std::string>{"a", "b c", "d"}));
  for (const char* bad : {"", ",", "a,", ",a", "a,,b"}) {
    try {
      cc::split_list(bad, "--sizes");
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), std::string("--sizes: empty item in '") + bad + "'");
    }
  }
  EXPECT_EQ(cc::parse_number_list("4,8.5,-16", "w"), (std::vector<double>{4, 8.5, -16}));
  EXPECT_THROW(cc::parse_number_list("4,x", "w"), std::invalid_argument);
  EXPECT_THROW(cc::parse_number_list("4,,5", "w"), std::invalid_argument);
  EXPECT_THROW(cc::parse_number_list("4, 5", "w"), std::invalid_argument);
}

TEST(Text, RoundTrip) {
  EXPECT_EQ(cc::round_trip(0.1), "0.10000000000000001");
  EXPECT_EQ(cc::round_trip(2), "2");
  EXPECT_EQ(cc::round_trip(-1e-300), "-1e-300");
  EXPECT_EQ(cc::round_trip(1.0 / 3), "0.33333333333333331");
  for (double v : {0.1, 1.0 / 3, 6.02214076e23, -5e-324}) {
    EXPECT_EQ(*cc::parse_double(cc::round_trip(v)), v) << cc::round_trip(v);
  }
}
