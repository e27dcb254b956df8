// libFuzzer target: arbitrary 64-bit readings (four per exchange) straight into every
// estimator, including hostile extremes that no parser would produce.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "chronoscan/sync/estimators.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace cs = chronoscan::sync;
  const std::size_t n = size / 32;
  if (n == 0 || n > 4000) return 0;
  for (const auto& name : cs::estimator_names()) {
    if (name == "batch-lp" && n > 300) continue;
    auto est = cs::make_estimator(name);
    for (std::size_t i = 0; i < n; ++i) {
      std::int64_t v[4];
      std::memcpy(v, data + 32 * i, sizeof v);
      const cs::Exchange e{cs::ClientTime::from_ns(v[0]), cs::ServerTime::from_ns(v[1]),
                           cs::ServerTime::from_ns(v[2]), cs::ClientTime::from_ns(v[3])};
      est->update(e);
      if (auto m = est->model()) {
        (void)m->to_server(e.client_recv);
        (void)m->to_client(e.server_send);
        (void)est->error_bound().at(e.server_send);
      }
      (void)est->status();
    }
  }
  return 0;
}
