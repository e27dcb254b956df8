// Small helpers shared by the net tests.
#pragma once

#include <time.h>

#include <cstdint>
#include <stdexcept>
#include <string>

#include "chronoscan/net/endpoint.hpp"

namespace chronoscan::testing {

/// "127.0.0.1:0" -> Endpoint; a bad literal is a test bug (std::invalid_argument).
inline net::Endpoint ep(const std::string& text) {
  std::string error;
  auto e = net::parse_endpoint(text, &error);
  if (!e) throw std::invalid_argument(error);
  return *e;
}

/// CLOCK_REALTIME in ns.
inline std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace chronoscan::testing
