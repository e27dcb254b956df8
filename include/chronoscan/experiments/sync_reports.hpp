// The reports of the sync experiments the CLI runs (`sync simulate`, `sync scenarios`,
// `sync bounds`): the table
// it prints and the JSON it writes, built from the sync library's typed results.
#pragma once

#include "chronoscan/experiments/stage.hpp"
#include "chronoscan/sync/monte_carlo.hpp"
#include "chronoscan/sync/scenario_study.hpp"
#include "chronoscan/sync/skew_bounds.hpp"

namespace chronoscan::experiments {

/// `.text`: the configuration line and the error table at 1, 2, 5, ... s (Figure 7.17's
/// points); `.summary`: the curves as `sync simulate --json` writes them (time_s,
/// estimators.<name>.{skew_abs_error_mean, offset_abs_error_mean, runs_with_estimate},
/// predicted.{maxsep,moon}.skew_error_expected, config).
StageReport monte_carlo_report(const sync::MonteCarloOptions& options,
                               const sync::MonteCarloResult& result);

/// `.text`: the table of `sync scenarios`; `.summary`: {"results": [rows]}.
StageReport scenario_study_report(const std::vector<sync::ScenarioStudyRow>& rows);

/// `.text`: the header line and the table of `sync scenarios --ablation`; `.summary`:
/// {"ablation": [rows], "seeds", "hours"}.
StageReport ablation_report(const sync::ScenarioStudyOptions& options,
                            const std::vector<sync::AblationRow>& rows);

/// `.text`: Table 8.1 as `sync bounds` prints it (and the samples needed for the target);
/// `.summary`: the same as JSON (weibull_k, weibull_lambda_s, rate_hz, confidence, rows,
/// required_samples).
StageReport skew_bounds_report(const sync::SkewBoundsOptions& options,
                               const sync::SkewBoundsTable& table);

}  // namespace chronoscan::experiments
