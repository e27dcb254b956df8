#include "chronoscan/sync/scenarios.hpp"

#include "chronoscan/sync/estimators.hpp"

namespace chronoscan::sync {

SimulationOptions lan_scenario(std::uint64_t seed, double seconds) {
  SimulationOptions o;
  o.seed = seed;
  o.duration_s = seconds;
  o.rate_hz = 10;
  o.clock.skew = 100e-6;
  o.clock.initial_offset_s = 0.25;
  return o;
}

SimulationOptions thesis_scenario(std::uint64_t seed, double seconds) {
  SimulationOptions o = lan_scenario(seed, seconds);
  o.rate_hz = 5;
  o.link.up.min_delay_s = o.link.down.min_delay_s = 5e-3;
  return o;
}

TicSyncPlusOptions thesis_bank() {
  TicSyncPlusOptions t;
  t.bank_size = 4;
  t.min_window = 20;
  return t;
}

std::vector<NamedScenario> standard_scenarios() {
  std::vector<NamedScenario> v;
  {
    NamedScenario s{
        "quiet", "LAN, 10 Hz, skew 100 PPM, no upset, 10 min", lan_scenario(1, 600), 10, {}};
    v.push_back(s);
  }
  {
    NamedScenario s{"load-change",
                    "LAN; delay scale x4 at 120 s (Fig. 8.6, 3rd event)",
                    lan_scenario(1, 300),
                    10,
                    {}};
    s.options.link.load_changes.push_back({120, 4.0});
    v.push_back(s);
  }
  {
    NamedScenario s{"large-resets",
                    "LAN; resets +50 ms, -20 ms, hiccup +-30 ms, +500 ms (Fig. 8.2)",
                    lan_scenario(1, 300),
                    10,
                    {}};
    s.options.clock.steps = {{60, 0.05}, {120, -0.02}, {180, 0.03}, {185, -0.03}, {240, 0.5}};
    v.push_back(s);
  }
  {
    NamedScenario s{
        "ntp-steps", "LAN; NTP-style steps of +-8 ms and +-500 ms", lan_scenario(1, 300), 10, {}};
    s.options.clock.steps = {{50, 0.008}, {100, -0.008}, {150, 0.5}, {200, -0.5}};
    v.push_back(s);
  }
  {
    NamedScenario s{"small-resets",
                    "thesis: 5 Hz, delta 5 ms; 8 ms resets; load x3 at 230 s (Fig. 8.6)",
                    thesis_scenario(1, 300), 20, thesis_bank()};
    s.options.clock.steps = {{60, 0.008}, {150, -0.008}};
    s.options.link.load_changes.push_back({230, 3.0});
    v.push_back(s);
  }
  {
    NamedScenario s{"skew-changes", "thesis: skew +75 PPM at 60 s, -50 PPM at 180 s (Fig. 8.5)",
                    thesis_scenario(1, 300), 20, thesis_bank()};
    s.options.clock.skew_changes = {{60, 75e-6}, {180, -50e-6}};
    v.push_back(s);
  }
  {
    NamedScenario s{"lan-skew-change", "LAN; skew +50 PPM at 100 s", lan_scenario(1, 300), 10, {}};
    s.options.clock.skew_changes = {{100, 50e-6}};
    v.push_back(s);
  }
  {
    // The path of the live experiment (issue 3): 10 % loss, and 10 % of the packets of
    // each direction held 150 ms by a reordering relay.
    NamedScenario s{"lan-held-packets",
                    "LAN, 10 % loss, 10 % held 150 ms each way; skew +50 PPM at 100 s",
                    lan_scenario(1, 300),
                    10,
                    {}};
    s.options.link.loss = 0.10;
    s.options.link.hold = 0.10;
    s.options.link.hold_extra_s = 0.15;
    s.options.clock.skew_changes = {{100, 50e-6}};
    v.push_back(s);
  }
  {
    NamedScenario s{"drift", "thesis: drift 15 us/s^2 from 60 s to 240 s (Fig. 8.7)",
                    thesis_scenario(1, 300), 20, thesis_bank()};
    s.options.clock.drifts = {{60, 240, 15e-6}};
    v.push_back(s);
  }
  return v;
}

std::unique_ptr<ClockEstimator> make_scenario_estimator(const std::string& name,
                                                        const NamedScenario& scenario) {
  if (name == "ticsync+") return std::make_unique<TicSyncPlus>(scenario.ticsync);
  return make_estimator(name);
}

}  // namespace chronoscan::sync
