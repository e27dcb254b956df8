// No library default is written twice: the defaults `chronoscan ... --help` shows are those
// of the libraries' Options structs (every flag of depth::param_table(); a few of the others).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

#include "chronoscan/cloud/evaluation.hpp"
#include "chronoscan/depth/params.hpp"
#include "chronoscan/laser/calibration_evaluation.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/sync/monte_carlo.hpp"

namespace {

std::string run_help(const std::string& args) {
  std::string out;
  FILE* p = ::popen((std::string(CHRONOSCAN_CLI) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  ::pclose(p);
  return out;
}

/// The default `--help` shows for `flag` ("  --runs UINT=3000  ..." -> "3000"), or "" if none.
/// (By hand: GCC 12's std::regex trips -Wmaybe-uninitialized under the sanitizer build.)
std::string shown_default(const std::string& help, const std::string& flag) {
  for (std::size_t at = help.find(flag + " "); at != std::string::npos;
       at = help.find(flag + " ", at + 1)) {
    if (at > 0 && help[at - 1] != ' ' && help[at - 1] != ',') continue;  // "--k" in "--k-max"
    std::size_t i = at + flag.size() + 1;
    while (i < help.size() &&
           (std::isupper(static_cast<unsigned char>(help[i])) || help[i] == ' ' || help[i] == '.'))
      ++i;  // the type ("FLOAT", "FLOAT ...")
    if (i >= help.size() || help[i] != '=') continue;
    const std::size_t end = help.find_first_of(" \n", i + 1);
    return help.substr(i + 1, end == std::string::npos ? std::string::npos : end - i - 1);
  }
  return {};
}

}  // namespace

TEST(CliDefaults, DepthDensifyHelpShowsDensifyParamsDefaults) {
  const std::string help = run_help("depth densify --help");
  chronoscan::depth::DensifyParams defaults;
  int checked = 0;
  for (const auto& info : chronoscan::depth::param_table()) {
    if (!info.flag) continue;
    const std::string text = shown_default(help, info.flag);
    ASSERT_FALSE(text.empty()) << info.flag << "\n" << help;
    const double shown = std::stod(text), field = info.field(defaults);
    EXPECT_NEAR(shown, field, 1e-12 * std::fabs(field)) << info.flag;
    ++checked;
  }
  EXPECT_GE(checked, 15);
}

// ---- the other modules: a few flags each, compared with their Options structs ----

namespace {

void expect_number(const std::string& help, const std::string& flag, double expected) {
  const std::string shown = shown_default(help, flag);
  ASSERT_FALSE(shown.empty()) << flag << " shows no default in\n" << help;
  EXPECT_NEAR(std::stod(shown), expected, 1e-9 * std::max(1.0, std::fabs(expected))) << flag;
}

}  // namespace

TEST(CliDefaults, SyncSimulateHelpShowsMonteCarloOptions) {
  const std::string help = run_help("sync simulate --help");
  const chronoscan::sync::MonteCarloOptions o;
  expect_number(help, "--runs", static_cast<double>(o.runs));
  expect_number(help, "--seconds", o.seconds);
  expect_number(help, "--rate", o.rate_hz);
  expect_number(help, "--min-delay", o.min_delay_s);
  expect_number(help, "--seed", static_cast<double>(o.seed));
  expect_number(help, "--max-skew-ppm", o.max_skew_ppm);
  expect_number(help, "--max-offset-ms", o.max_offset_ms);
}

TEST(CliDefaults, LaserHelpShowsCaptureSpecAndEvaluationOptions) {
  const std::string sim = run_help("laser simulate --help");
  const chronoscan::laser::CaptureSpec c;
  expect_number(sim, "--seconds", c.seconds);
  expect_number(sim, "--timing-offset-ms", c.timing_offset_s * 1e3);
  expect_number(sim, "--range-sigma-mm", c.range_sigma_m * 1e3);
  expect_number(sim, "--laser-jitter-ms", c.laser_jitter_s * 1e3);
  expect_number(sim, "--drop-probability", c.drop_probability);
  expect_number(sim, "--mount-height", c.mount_height_m);
  const std::string ev = run_help("laser evaluate --help");
  const chronoscan::laser::CalibrationEvaluationOptions e;
  expect_number(ev, "--trials", e.trials);
  expect_number(ev, "--calibration-seconds", e.calibration_seconds);
  expect_number(ev, "--max-offset-ms", e.max_offset_s * 1e3);
  expect_number(ev, "--jitter-max-ms", e.jitter_max_s * 1e3);
}

TEST(CliDefaults, CloudEvaluateHelpShowsReconstructionEvalOptions) {
  const std::string help = run_help("cloud evaluate --help");
  const chronoscan::cloud::ReconstructionEvalOptions o;
  expect_number(help, "--k", static_cast<double>(o.k));
  expect_number(help, "--k-max", static_cast<double>(o.k_max));
  expect_number(help, "--patience", static_cast<double>(o.patience));
  expect_number(help, "--min-sight-cos", o.min_sight_cos);
  expect_number(help, "--samples", static_cast<double>(o.samples));
}
