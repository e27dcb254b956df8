#include "chronoscan/sync/scenario_study.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/scenarios.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::sync {

namespace {

ScenarioStudyRow study_one(const NamedScenario& sc, const std::string& name,
                           const ScenarioStudyOptions& a, const std::function<void()>& tick) {
  ScenarioStudyRow row;
  row.scenario = sc.name;
  row.description = sc.description;
  row.estimator = name;
  row.seeds = a.seeds;
  auto est = make_scenario_estimator(name, sc);
  double cov = 0;
  std::size_t bounded_runs = 0;
  for (std::size_t k = 0; k < a.seeds; ++k) {
    auto opt = sc.options;
    opt.seed = a.seed + k;
    const auto r = run_scenario(opt, *est);
    row.false_alarms += r.false_alarms;
    for (const auto& u : r.upsets) {
      if (u.detected_after_s) {
        row.detection_delays_s.push_back(*u.detected_after_s);
      } else {
        ++row.missed;
      }
    }
    const auto s = summarize(r.trace, sc.warmup_s, 1e300);
    row.mean_abs_error_us += s.mean_abs_ns / 1e3;
    row.p95_abs_error_us += s.p95_abs_ns / 1e3;
    row.max_abs_error_us = std::max(row.max_abs_error_us, s.max_abs_ns / 1e3);
    if (s.bounded) {
      cov += s.coverage;
      ++bounded_runs;
    }
    tick();
  }
  row.mean_abs_error_us /= static_cast<double>(a.seeds);
  row.p95_abs_error_us /= static_cast<double>(a.seeds);
  row.detects = name == "ticsync+";
  const auto& clock = sc.options.clock;
  row.has_upsets = !clock.steps.empty() || !clock.skew_changes.empty() || !clock.drifts.empty();
  if (row.detects && row.has_upsets) {
    std::sort(row.detection_delays_s.begin(), row.detection_delays_s.end());
  }
  row.bound_coverage = bounded_runs ? cov / static_cast<double>(bounded_runs) : NAN;
  return row;
}

struct Variant {
  const char* name;
  bool table81;
  double confidence;
  bool scaling;
};

AblationRow ablate_one(const Variant& v, const ScenarioStudyOptions& a,
                       const std::function<void()>& tick) {
  TicSyncPlusOptions opt;
  opt.table81_thresholds = v.table81;
  opt.detection_confidence = v.confidence;
  opt.window_delay_scaling = v.scaling;
  TicSyncPlus t(opt);
  const double seconds = a.hours * 3600;
  AblationRow row;
  row.thresholds = v.name;
  std::vector<double> delays;
  for (std::size_t k = 0; k < a.seeds; ++k) {
    const std::uint64_t seed = a.seed + k;
    const EvaluationOptions eval{60, false};
    row.false_alarms_quiet += run_scenario(lan_scenario(seed, seconds), t, eval).false_alarms;
    auto load = lan_scenario(seed, seconds);
    load.link.load_changes.push_back({seconds / 2, 4.0});
    row.false_alarms_load_x4 += run_scenario(load, t, eval).false_alarms;
    for (double dk : {50e-6, -20e-6}) {
      auto sc = lan_scenario(seed, 200);
      sc.clock.skew_changes = {{100, dk}};
      const auto r = run_scenario(sc, t, eval);
      if (r.upsets[0].detected_after_s) {
        delays.push_back(*r.upsets[0].detected_after_s);
      } else {
        ++row.missed;
      }
    }
    tick();
  }
  for (double d : delays) row.mean_delay_s += d, row.worst_delay_s = std::max(row.worst_delay_s, d);
  if (!delays.empty()) row.mean_delay_s /= static_cast<double>(delays.size());
  return row;
}

}  // namespace

std::string ScenarioStudyOptions::validate() const {
  for (const auto& n : estimators) {
    if (!make_estimator(n)) {
      return "estimators: unknown estimator '" + n + "' (known: " + estimator_name_list() + ")";
    }
  }
  if (seeds == 0) return "seeds must be at least 1";
  return "";  // hours: checked by run_threshold_ablation, the one use
}

std::vector<ScenarioStudyRow> run_scenario_study(const ScenarioStudyOptions& a,
                                                 const MonteCarloProgress& progress) {
  if (auto m = a.validate(); !m.empty()) throw std::invalid_argument("ScenarioStudyOptions." + m);
  const auto scenarios = standard_scenarios();
  const std::size_t total = scenarios.size() * a.seeds * a.estimators.size();
  std::size_t done = 0;
  const std::function<void()> tick = [&] {
    if (progress) progress(++done, total);
  };
  std::vector<ScenarioStudyRow> rows;
  for (const auto& sc : scenarios) {
    for (const auto& name : a.estimators) rows.push_back(study_one(sc, name, a, tick));
  }
  return rows;
}

std::vector<AblationRow> run_threshold_ablation(const ScenarioStudyOptions& a,
                                                const MonteCarloProgress& progress) {
  if (a.seeds == 0) throw std::invalid_argument("ScenarioStudyOptions.seeds must be at least 1");
  if (!(a.hours > 0)) throw std::invalid_argument("ScenarioStudyOptions.hours must be > 0");
  const Variant variants[] = {
      {"table-8.1 (N) form, c=0.99", true, 0.99, false},
      {"table-8.1 (N) form, c=0.9999", true, 0.9999, false},
      {"eq-7.52 (N-1) form, c=0.99", false, 0.99, false},
      {"eq-7.52, c=0.99, window delay scaling (default)", false, 0.99, true}};
  const std::size_t total = std::size(variants) * a.seeds;
  std::size_t done = 0;
  const std::function<void()> tick = [&] {
    if (progress) progress(++done, total);
  };
  std::vector<AblationRow> rows;
  for (const auto& v : variants) rows.push_back(ablate_one(v, a, tick));
  return rows;
}

}  // namespace chronoscan::sync
