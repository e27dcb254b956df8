// Uses the installed chronoscan::sync: TICSync+ on simulated exchanges must converge.
#include <cmath>
#include <cstdio>

#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

int main() {
  namespace cs = chronoscan::sync;
  cs::SimulationOptions o;
  o.duration_s = 30;
  o.clock.skew = 50e-6;
  o.clock.initial_offset_s = 0.1;
  cs::TicSyncPlus t;
  cs::SimulatedExchange last;
  for (const auto& x : cs::simulate_exchanges(o)) {
    t.update(x.exchange);
    last = x;
  }
  const auto est = t.to_server_time(last.exchange.client_recv);
  if (!est) return 1;
  const double err = static_cast<double>((est->time - last.true_server_at_client_recv).count());
  std::printf("installed chronoscan::sync: error %.0f ns, bound %.0f ns, status %s\n", err,
              est->error_bound_ns, std::string(cs::to_string(t.status())).c_str());
  return std::fabs(err) < 1e6 ? 0 : 1;
}
