#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "chronoscan/sync/exchange_csv.hpp"

namespace cs = chronoscan::sync;

namespace {
cs::ExchangeCsvResult parse(const std::string& text) {
  std::istringstream in(text);
  return cs::read_exchange_csv(in, "in.csv");
}
}  // namespace

TEST(ExchangeCsv, ParsesExactNanoseconds) {
  const auto r = parse(
      "client_send,server_recv,server_send,client_recv\n"
      "12.000000001,1700000000.123456789,1700000000.123457,12.001\n"
      "\n# comment\n"
      "13,1700000001,1700000001.5,13.002\r\n");
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.rows.size(), 2u);
  EXPECT_EQ(r.rows[0].exchange.client_send.ns(), 12000000001);
  EXPECT_EQ(r.rows[0].exchange.server_recv.ns(), 1700000000123456789);
  EXPECT_EQ(r.rows[0].exchange.server_send.ns(), 1700000000123457000);
  EXPECT_EQ(r.rows[1].line, 5u);
}

TEST(ExchangeCsv, ColumnsByNameInAnyOrderWithExtras) {
  const auto r = parse("seq,client_recv,server_send,server_recv,client_send\n7,4,3,2,1\n");
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_EQ(r.rows[0].exchange.client_send.ns(), 1000000000);
  EXPECT_EQ(r.rows[0].exchange.client_recv.ns(), 4000000000);
}

TEST(ExchangeCsv, MalformedInputNamesTheLine) {
  struct Case {
    const char* text;
    std::size_t line;
    const char* needle;
  };
  const Case cases[] = {
      {"", 0, "no header"},
      {"a,b,c,d\n1,2,3,4\n", 1, "lacks column 'client_send'"},
      {"client_send,server_recv,server_send,client_recv\n1,2,3\n", 2, "expected 4 fields"},
      {"client_send,server_recv,server_send,client_recv\n1,2,3,4\n1,2,x,4\n", 3,
       "server_send: 'x'"},
      {"client_send,server_recv,server_send,client_recv\n1,2,3,1e999\n", 2, "client_recv"},
      {"client_send,client_send,server_recv,server_send,client_recv\n", 1, "twice"},
      {"client_send,server_recv,server_send,client_recv\n1,2,3,,\n", 2, "expected 4 fields"},
  };
  for (const auto& c : cases) {
    const auto r = parse(c.text);
    EXPECT_FALSE(r.ok) << c.text;
    EXPECT_EQ(r.error_line, c.line) << c.text;
    EXPECT_NE(r.error.find(c.needle), std::string::npos) << r.error;
    EXPECT_EQ(r.error.rfind("in.csv:", 0), 0u) << r.error;
    EXPECT_TRUE(r.rows.empty());
  }
}

TEST(ExchangeCsv, RejectsOverlongLinesWithoutReadingThemWhole) {
  std::string text = "client_send,server_recv,server_send,client_recv\n";
  text += std::string(1 << 20, '1');
  std::istringstream in(text);
  cs::ExchangeCsvLimits lim;
  lim.max_line_bytes = 1000;
  const auto r = cs::read_exchange_csv(in, "big.csv", lim);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error_line, 2u);
}

TEST(ExchangeCsv, WriteThenReadRoundTrips) {
  std::vector<cs::Exchange> xs = {
      {cs::ClientTime::from_ns(-5), cs::ServerTime::from_ns(1700000000000000001),
       cs::ServerTime::from_ns(1700000000000000002), cs::ClientTime::from_ns(7)}};
  std::stringstream s;
  cs::write_exchange_csv(s, xs);
  const auto r = cs::read_exchange_csv(s, "rt");
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_EQ(r.rows[0].exchange.client_send.ns(), -5);
  EXPECT_EQ(r.rows[0].exchange.server_send.ns(), 1700000000000000002);
}
