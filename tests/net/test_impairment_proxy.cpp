// run_impairment_proxy (the loop of `chronoscan sync impair`) and the daemon helpers of
// net/daemons.hpp: options validation names the field, the relay forwards and stops.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>

#include "chronoscan/net/daemons.hpp"
#include "chronoscan/net/flood_experiment.hpp"
#include "chronoscan/net/impairment_proxy.hpp"
#include "chronoscan/net/outage_experiment.hpp"

namespace cn = chronoscan::net;

namespace {

cn::Endpoint ep(const char* text) { return *cn::parse_endpoint(text, nullptr); }

TEST(ImpairmentProxyRun, InvalidOptionsNameTheField) {
  cn::ImpairmentProxyOptions o;
  o.listen = ep("127.0.0.1:0");
  o.forward = ep("127.0.0.1:0");
  EXPECT_NE(o.validate().find("forward"), std::string::npos) << o.validate();
  o.forward = ep("127.0.0.1:9");
  o.duration_s = -1;
  EXPECT_NE(o.validate().find("duration_s"), std::string::npos);
  o.duration_s = 0;
  o.impairment.loss = 2;
  EXPECT_NE(o.validate().find("loss"), std::string::npos) << o.validate();
  EXPECT_THROW(cn::run_impairment_proxy(o, nullptr), std::invalid_argument);
}

TEST(ImpairmentProxyRun, ReportsItsAddressAndStopsAfterTheDuration) {
  cn::ImpairmentProxyOptions o;
  o.listen = ep("127.0.0.1:0");
  o.forward = ep("127.0.0.1:9");
  o.duration_s = 0.2;
  o.raise_descriptor_limit = false;
  std::string bound;
  o.on_listening = [&](const cn::Endpoint& l, const cn::Endpoint& f) {
    bound = l.to_string() + " -> " + f.to_string();
  };
  const auto r = cn::run_impairment_proxy(o, nullptr);
  EXPECT_EQ(bound.rfind("127.0.0.1:", 0), 0u) << bound;
  EXPECT_NE(bound.find("-> 127.0.0.1:9"), std::string::npos) << bound;
  EXPECT_TRUE(r.failure.empty()) << r.failure;
  EXPECT_GE(r.elapsed_s, 0.2);
  EXPECT_EQ(r.summary().rfind("impair: ", 0), 0u) << r.summary();
  const std::string json =
      cn::impairment_stats_json(r.stats, o.impairment, o.listen, o.forward, r.elapsed_s, false);
  EXPECT_NE(json.find("\"running\": false"), std::string::npos) << json;
}

TEST(ImpairmentProxyRun, StopsWhenAsked) {
  cn::ImpairmentProxyOptions o;
  o.listen = ep("127.0.0.1:0");
  o.forward = ep("127.0.0.1:9");
  o.raise_descriptor_limit = false;
  const std::atomic<bool> stop{true};
  const auto r = cn::run_impairment_proxy(o, &stop);
  EXPECT_TRUE(r.failure.empty());
  EXPECT_LT(r.elapsed_s, 5);
}

TEST(NetDaemons, ProtocolNameTableRoundTrips) {
  for (const auto p : {cn::SyncProtocol::kNative, cn::SyncProtocol::kNtp})
    EXPECT_EQ(cn::parse_sync_protocol(cn::to_string(p)), p);
  EXPECT_FALSE(cn::parse_sync_protocol("ptp"));
}

TEST(NetDaemons, TimeServerDaemonServesForItsDurationAndSummarises) {
  cn::TimeServerDaemonOptions o;
  o.server.listen.push_back(ep("127.0.0.1:0"));
  o.duration_s = 0.2;
  chronoscan::common::CollectingLog log;
  const auto s = cn::run_time_server_daemon(o, nullptr, &log);
  EXPECT_EQ(s.received, 0u);
  ASSERT_GE(log.lines.size(), 4u);
  EXPECT_EQ(log.lines[1].rfind("serving realtime time on 127.0.0.1:", 0), 0u) << log.lines[1];
  EXPECT_EQ(log.lines.back().rfind("policy: ", 0), 0u) << log.lines.back();
  o.duration_s = -1;
  EXPECT_THROW(cn::run_time_server_daemon(o, nullptr, nullptr), std::invalid_argument);
}

TEST(NetDaemons, QueryNamesAnUnparsableTime) {
  cn::MappingQueryOptions q;
  q.socket_path = "/nonexistent/socket";
  q.to_server_s = "soon";
  try {
    cn::query_mapping(q);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("to_server_s"), std::string::npos) << e.what();
  }
}

TEST(NetReports, FloodAndOutageReportsHaveTheirLines) {
  const cn::FloodExperimentOptions fo;
  const cn::FloodExperimentResult fr;
  const std::string flood = cn::flood_summary(fo, fr);
  EXPECT_EQ(flood.rfind("flood from 127.0.0.2 for 10 s:", 0), 0u) << flood;
  EXPECT_NE(flood.find("\ngood client 127.0.0.1 at 10 Hz"), std::string::npos) << flood;
  const cn::OutageExperimentOptions oo;
  cn::OutageExperimentResult orr;
  EXPECT_EQ(cn::outage_plan(oo).rfind("outage: server up 30 s, gone 25 s", 0), 0u);
  const std::string table = cn::outage_report(orr);
  EXPECT_EQ(table.rfind("phase ", 0), 0u) << table;
  EXPECT_NE(table.find("\nclient: 0 sent"), std::string::npos) << table;
  EXPECT_NE(cn::outage_json(oo, orr).find("\"samples_columns\""), std::string::npos);
}

}  // namespace
