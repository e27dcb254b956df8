// A load generator for the time server: many emulated native clients from one process,
// each polling at a fixed rate, with the share of unanswered requests and the server's
// turnaround (t2 - t1) and round-trip percentiles.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/endpoint.hpp"

namespace chronoscan::net {

struct LoadOptions {
  Endpoint server;
  std::size_t clients = 2000;  ///< emulated clients (distinct client ids)
  std::size_t sockets = 50;    ///< source sockets they share
  double rate_hz = 10;         ///< per client
  double duration_s = 10;
  double drain_s = 1;  ///< wait this long after the last request for replies
  std::optional<Key> key;
  std::string validate() const;
};

struct LoadReport {
  std::uint64_t sent = 0;
  std::uint64_t answered = 0;
  std::uint64_t send_failures = 0;
  double unanswered_fraction = 0;
  double achieved_rate_hz = 0;   ///< requests per second actually sent
  double turnaround_p50_ns = 0;  ///< server t2 - t1
  double turnaround_p99_ns = 0;
  double turnaround_max_ns = 0;
  double rtt_p50_ns = 0;  ///< client-measured round trip
  double rtt_p99_ns = 0;
  double late_send_p99_ns = 0;  ///< how late requests left against their schedule
  std::string json() const;
};

/// Runs the load; returns when the duration and drain have passed or `stop` is set.
LoadReport run_load(const LoadOptions& options, const std::atomic<bool>& stop);

}  // namespace chronoscan::net
