// The Monte Carlo of sec. 7.6 as a library call: option validation, independence from the
// order the blocks run in, and the figures of the former CLI implementation.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/sync/monte_carlo.hpp"

namespace cs = chronoscan::sync;

namespace {

cs::MonteCarloOptions small(std::uint64_t seed) {
  cs::MonteCarloOptions o;
  o.runs = 120;  // three blocks, the last one partial
  o.seconds = 5;
  o.seed = seed;
  o.estimators = {"maxsep", "moon", "ticsync+"};
  return o;
}

// Runs the blocks last to first, two threads at a time.
void reversed_pairs(std::size_t n, const std::function<void(std::size_t)>& body) {
  for (std::size_t i = n; i > 0; i -= std::min<std::size_t>(2, i)) {
    std::thread t([&] { body(i - 1); });
    if (i >= 2) body(i - 2);
    t.join();
  }
}

}  // namespace

TEST(MonteCarlo, ValidateNamesTheField) {
  auto o = small(1);
  EXPECT_EQ(o.validate(), "");
  o.runs = 0;
  EXPECT_NE(o.validate().find("runs"), std::string::npos);
  o = small(1);
  o.estimators = {"maxsep", "nope"};
  EXPECT_NE(o.validate().find("estimators"), std::string::npos);
  o = small(1);
  o.rate_hz = 0;
  EXPECT_NE(o.validate().find("rate_hz"), std::string::npos);
  o = small(1);
  o.delay.shape = -1;
  EXPECT_NE(o.validate().find("delay"), std::string::npos);
  try {
    cs::run_monte_carlo(o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("MonteCarloOptions.delay"), std::string::npos) << e.what();
  }
}

TEST(MonteCarlo, SameSeedSameNumbersWhateverTheOrder) {
  for (std::uint64_t seed : {1u, 9u}) {
    const auto o = small(seed);
    std::vector<std::size_t> seen;
    const auto a = cs::run_monte_carlo(
        o, cs::serial_for, [&](std::size_t done, std::size_t) { seen.push_back(done); });
    const auto b = cs::run_monte_carlo(o, reversed_pairs);
    ASSERT_EQ(a.curves.size(), 3u) << "seed " << seed;
    EXPECT_EQ(seen, (std::vector<std::size_t>{50, 100, 120})) << "seed " << seed;
    ASSERT_EQ(a.time_s.size(), 50u);
    EXPECT_DOUBLE_EQ(a.time_s[10], 1.0);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(a.curves[k].estimator, o.estimators[k]);
      EXPECT_EQ(a.curves[k].runs_with_estimate, b.curves[k].runs_with_estimate);
      EXPECT_TRUE(std::isnan(a.curves[k].skew_abs_error_mean[0])) << "one exchange: no line";
      for (std::size_t i = 1; i < 50; ++i) {
        EXPECT_EQ(a.curves[k].skew_abs_error_mean[i], b.curves[k].skew_abs_error_mean[i])
            << "seed " << seed << " k " << k << " i " << i;
        EXPECT_EQ(a.curves[k].offset_abs_error_mean[i], b.curves[k].offset_abs_error_mean[i]);
      }
    }
    EXPECT_TRUE(std::isnan(a.maxsep_expected_skew[0]));
    EXPECT_GT(a.maxsep_expected_skew[20], 0);
    EXPECT_GT(a.moon_expected_skew[20], a.maxsep_expected_skew[20]);  // Eq. (7.58)
  }
}

// `chronoscan sync simulate --runs 50 --seconds 30` before the move into the library.
TEST(MonteCarlo, ReproducesTheFormerCliFigures) {
  cs::MonteCarloOptions o;
  o.runs = 50;
  o.seconds = 30;
  const auto r = cs::run_monte_carlo(o);
  ASSERT_EQ(r.curves.size(), 2u);
  const auto& moon = r.curves[0];
  const auto& maxsep = r.curves[1];
  EXPECT_EQ(maxsep.runs_with_estimate[1], 50u);
  EXPECT_EQ(maxsep.runs_with_estimate[0], 0u);
  EXPECT_DOUBLE_EQ(maxsep.skew_abs_error_mean[100], 5.175419360648489e-08);
  EXPECT_DOUBLE_EQ(maxsep.offset_abs_error_mean[299], 6.144000000000001e-08);
  EXPECT_DOUBLE_EQ(moon.skew_abs_error_mean[100], 5.299552433741521e-08);
  EXPECT_DOUBLE_EQ(moon.offset_abs_error_mean[299], 0.004999941120000001);
}
