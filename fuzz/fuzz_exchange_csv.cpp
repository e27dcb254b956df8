// libFuzzer target: the exchange log parser (`sync replay` input), and every estimator
// fed with whatever it accepts.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/exchange_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  chronoscan::sync::ExchangeCsvLimits limits;
  limits.max_rows = 2000;
  const auto r = chronoscan::sync::read_exchange_csv(in, "fuzz", limits);
  if (!r.ok) {
    if (r.error.empty()) __builtin_trap();  // a failure must say why
    return 0;
  }
  for (const auto& name : chronoscan::sync::estimator_names()) {
    if (name == "batch-lp" && r.rows.size() > 200) continue;  // O(N^2): keep runs fast
    auto est = chronoscan::sync::make_estimator(name);
    for (const auto& row : r.rows) {
      est->update(row.exchange);
      if (auto m = est->model()) {
        (void)m->to_server(row.exchange.client_recv);
        (void)est->error_bound().at(row.exchange.server_send);
      }
    }
  }
  return 0;
}
