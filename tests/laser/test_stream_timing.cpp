// The two streams' jitter-free time axes (stream_timing.hpp): the lower envelope of arrival
// time against sample number, against a brute-force LP oracle, its invariants on random
// data, its errors, and the axes of simulated captures against the simulator's timing model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/stream_timing.hpp"

namespace chronoscan::laser {
namespace {

struct Line {
  double intercept = 0, period = 0, gaps = 0;
};

/// The LP min sum(t_i - a - b n_i) s.t. t_i >= a + b n_i, solved by enumeration: an optimum
/// of a bounded 2-variable LP lies on a vertex, i.e. a line through two of the points. Also
/// returns the runner-up objective of a *different* feasible line, to tell whether the
/// optimum is unique.
Line brute_force_envelope(const std::vector<double>& n, const std::vector<double>& t,
                          double* runner_up) {
  Line best;
  best.gaps = std::numeric_limits<double>::infinity();
  double second = std::numeric_limits<double>::infinity();
  const double scale = 1 + std::abs(t.back() - t.front());
  for (std::size_t i = 0; i < n.size(); ++i) {
    for (std::size_t j = i + 1; j < n.size(); ++j) {
      const double b = (t[j] - t[i]) / (n[j] - n[i]);
      const double a = t[i] - b * n[i];
      bool under = true;
      double gaps = 0;
      for (std::size_t k = 0; k < n.size() && under; ++k) {
        const double g = t[k] - (a + b * n[k]);
        if (g < -1e-12 * scale) under = false;
        gaps += g;
      }
      if (!under) continue;
      const bool same = std::abs(b - best.period) < 1e-12 && std::abs(a - best.intercept) < 1e-9;
      if (gaps < best.gaps) {
        if (!same) second = best.gaps;
        best = {a, b, gaps};
      } else if (!same) {
        second = std::min(second, gaps);
      }
    }
  }
  if (runner_up) *runner_up = second;
  return best;
}

/// Strictly increasing, non-integer abscissae (no ties between the mean and a sample).
std::vector<double> random_abscissae(std::mt19937_64& rng, std::size_t count) {
  std::uniform_real_distribution<double> gap(0.1, 3.0);
  std::vector<double> n(count);
  double x = std::uniform_real_distribution<double>(-50, 50)(rng);
  for (auto& v : n) {
    v = x;
    x += gap(rng);
  }
  return n;
}

TEST(FitLowerEnvelope, MatchesBruteForceLp) {
  std::size_t unique_cases = 0;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 2 + seed % 23;
    const std::vector<double> n = random_abscissae(rng, count);
    const double a = std::uniform_real_distribution<double>(-5, 5)(rng);
    const double b = std::uniform_real_distribution<double>(-0.5, 0.5)(rng);
    // Jitter of several kinds: exponential, uniform, and a few big outliers.
    std::exponential_distribution<double> expo(1.0 / 0.01);
    std::uniform_real_distribution<double> uni(0, 0.02);
    std::vector<double> t(count);
    for (std::size_t i = 0; i < count; ++i) {
      double j = seed % 3 == 0 ? expo(rng) : seed % 3 == 1 ? uni(rng) : expo(rng) * 0.1;
      if (seed % 3 == 2 && i % 7 == 3) j += 0.5;
      t[i] = a + b * n[i] + j;
    }
    const StreamAxis axis = fit_lower_envelope(n, t);
    double runner_up = 0;
    const Line oracle = brute_force_envelope(n, t, &runner_up);
    ASSERT_TRUE(std::isfinite(oracle.gaps));
    // The objective always agrees (the LP's optimal value is unique even if the line is not).
    double gaps = 0;
    for (std::size_t i = 0; i < count; ++i) gaps += t[i] - axis.at(n[i]);
    EXPECT_NEAR(gaps, oracle.gaps, 1e-9);
    EXPECT_NEAR(axis.jitter_mean_s, oracle.gaps / static_cast<double>(count), 1e-9);
    if (runner_up - oracle.gaps > 1e-7) {
      ++unique_cases;
      EXPECT_NEAR(axis.intercept_s, oracle.intercept, 1e-9);
      EXPECT_NEAR(axis.period_s, oracle.period, 1e-9);
    }
  }
  // The comparison of the lines themselves must have happened in nearly every case.
  EXPECT_GT(unique_cases, 280u);
}

// Integer abscissae with an odd count put the mean on a sample: if that sample is a hull
// vertex, both adjacent edges are optimal. Whichever is returned must be optimal.
TEST(FitLowerEnvelope, TiedOptimumIsStillOptimal) {
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 3 + 2 * (seed % 6);
    std::vector<double> n(count), t(count);
    std::exponential_distribution<double> expo(100);
    for (std::size_t i = 0; i < count; ++i) {
      n[i] = static_cast<double>(i);
      t[i] = 0.0133 * n[i] + expo(rng);
    }
    t[count / 2] = 0.0133 * n[count / 2] - 0.05;  // the middle sample is a hull vertex
    const StreamAxis axis = fit_lower_envelope(n, t);
    const Line oracle = brute_force_envelope(n, t, nullptr);
    double gaps = 0;
    for (std::size_t i = 0; i < count; ++i) {
      ASSERT_GE(t[i] - axis.at(n[i]), -1e-12);
      gaps += t[i] - axis.at(n[i]);
    }
    EXPECT_NEAR(gaps, oracle.gaps, 1e-9);
    EXPECT_NEAR(axis.at(n[count / 2]), t[count / 2], 1e-12);  // both optima touch it
  }
}

TEST(FitLowerEnvelope, InvariantsOnRandomStreams) {
  for (std::uint64_t seed = 1000; seed < 1200; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 2 + static_cast<std::size_t>(rng() % 2000);
    // Scan-number-like abscissae: integers with random gaps (lost scans).
    std::vector<double> n(count), t(count);
    double k = static_cast<double>(rng() % 100);
    const double period = std::uniform_real_distribution<double>(0.005, 0.05)(rng);
    const double start = std::uniform_real_distribution<double>(0, 1000)(rng);
    std::exponential_distribution<double> expo(1.0 / 0.003);
    for (std::size_t i = 0; i < count; ++i) {
      n[i] = k;
      t[i] = start + period * k + expo(rng);
      k += 1 + (rng() % 50 == 0 ? static_cast<double>(rng() % 5) : 0);
    }
    const StreamAxis axis = fit_lower_envelope(n, t);
    EXPECT_EQ(axis.samples, count);
    double sum = 0, mx = 0, min_gap = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < count; ++i) {
      const double gap = t[i] - axis.at(n[i]);
      ASSERT_GE(gap, -1e-9) << "sample " << i << " lies below the envelope";
      sum += std::max(0.0, gap);
      mx = std::max(mx, gap);
      min_gap = std::min(min_gap, gap);
    }
    EXPECT_GE(axis.jitter_mean_s, 0);
    EXPECT_GE(axis.jitter_max_s, axis.jitter_mean_s);
    EXPECT_NEAR(axis.jitter_mean_s, sum / static_cast<double>(count), 1e-9);
    EXPECT_NEAR(axis.jitter_max_s, mx, 1e-9);
    EXPECT_NEAR(min_gap, 0, 1e-9);  // the envelope touches the data
    // Any feasible line does no better than the envelope: try the truth lowered below all.
    double true_gaps = 0, lowest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < count; ++i) lowest = std::min(lowest, t[i] - start - period * n[i]);
    for (std::size_t i = 0; i < count; ++i) true_gaps += t[i] - start - period * n[i] - lowest;
    EXPECT_LE(sum, true_gaps + 1e-9);
  }
}

TEST(FitLowerEnvelope, ExactRecoveryWithTwoJitterFreeSamples) {
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 4 + static_cast<std::size_t>(rng() % 500);
    const std::vector<double> n = random_abscissae(rng, count);
    const double a = std::uniform_real_distribution<double>(-100, 100)(rng);
    const double b = std::uniform_real_distribution<double>(0.001, 0.1)(rng);
    std::exponential_distribution<double> expo(1.0 / 0.004);
    std::vector<double> t(count);
    for (std::size_t i = 0; i < count; ++i) t[i] = a + b * n[i] + 1e-6 + expo(rng);
    // Two samples without jitter, one either side of the mean abscissa (the line through
    // them is then the hull edge that spans the mean).
    double mean = 0;
    for (double v : n) mean += v;
    mean /= static_cast<double>(count);
    std::size_t lo = static_cast<std::size_t>(rng() % (count / 4 + 1));
    std::size_t hi = count - 1 - static_cast<std::size_t>(rng() % (count / 4 + 1));
    if (!(n[lo] <= mean && n[hi] >= mean)) {
      lo = 0;
      hi = count - 1;
    }
    t[lo] = a + b * n[lo];
    t[hi] = a + b * n[hi];
    const StreamAxis axis = fit_lower_envelope(n, t);
    EXPECT_NEAR(axis.period_s, b, 1e-12);
    EXPECT_NEAR(axis.intercept_s, a, 1e-9);
    EXPECT_NEAR(axis.at(n[lo]), t[lo], 1e-9);
    EXPECT_GT(axis.jitter_mean_s, 0);
  }
  // Two samples: the line through them.
  const StreamAxis two = fit_lower_envelope({3, 5}, {10, 11});
  EXPECT_DOUBLE_EQ(two.period_s, 0.5);
  EXPECT_DOUBLE_EQ(two.intercept_s, 8.5);
  EXPECT_EQ(two.jitter_mean_s, 0);
  EXPECT_EQ(two.jitter_max_s, 0);
  EXPECT_EQ(two.samples, 2u);
  // Collinear samples: no jitter at all.
  std::vector<double> n(50), t(50);
  for (int i = 0; i < 50; ++i) {
    n[i] = i;
    t[i] = 1.25 + 0.0125 * i;
  }
  const StreamAxis line = fit_lower_envelope(n, t);
  EXPECT_NEAR(line.period_s, 0.0125, 1e-15);
  EXPECT_NEAR(line.intercept_s, 1.25, 1e-13);
  EXPECT_NEAR(line.jitter_max_s, 0, 1e-13);
}

// Host times of a day's uptime: the fit works relative to the first sample.
TEST(FitLowerEnvelope, LargeHostTimesKeepPrecision) {
  std::mt19937_64 rng(77);
  std::exponential_distribution<double> expo(1.0 / 0.002);
  const double start = 86400.0 * 3;
  std::vector<double> n(750), t(750);
  for (std::size_t i = 0; i < n.size(); ++i) {
    n[i] = static_cast<double>(i);
    t[i] = start + static_cast<double>(i) / 75 + (i == 100 || i == 600 ? 0 : expo(rng));
  }
  const StreamAxis axis = fit_lower_envelope(n, t);
  EXPECT_NEAR(axis.period_s * 75, 1, 1e-9);
  EXPECT_NEAR(axis.intercept_s - start, 0, 1e-8);
}

TEST(FitLowerEnvelope, RejectsBadInput) {
  EXPECT_THROW(fit_lower_envelope({0, 1, 2}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({0, 1}, {0, 1, 2}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({}, {}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({1}, {1}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({0, 1, 1, 2}, {0, 1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({0, 2, 1}, {0, 1, 2}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({3, 2}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(fit_lower_envelope({0, std::nan(""), 2}, {0, 1, 2}), std::invalid_argument);
  EXPECT_NO_THROW(fit_lower_envelope({0, 1}, {5, 4}));  // a negative period is a line too
}

// The simulator (simulator.hpp): revolution k starts at t_0 + k / mirror_hz; the encoder
// sample of revolution k arrives at t_k + encoder_latency + J_e, scan k at t_k +
// encoder_latency + timing_offset + J_l. So on the jitter-free axes, scan number 0 (the first
// logged scan) is revolution pairing_offset_scans of the encoder's numbering.
TEST(StreamAxes, SimulatedCaptureMatchesTimingModel) {
  struct Case {
    std::uint64_t seed;
    double offset, lead, drop;
    double mirror_hz;
  };
  const Case cases[] = {
      {1, 0.027, 0.05, 0.002, 75}, {2, -0.03, 0.05, 0.01, 75}, {3, 0.0, -0.08, 0.02, 75},
      {4, 0.039, -0.02, 0.0, 75},  {5, -0.04, 0.2, 0.05, 75},  {6, 0.012, 0.05, 0.002, 37.5},
      {7, 0.02, -0.3, 0.002, 75},  {8, -0.015, 0.0, 0.01, 75},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE("seed " + std::to_string(c.seed) + " offset " + std::to_string(c.offset) +
                 " lead " + std::to_string(c.lead));
    SimulationOptions o;
    o.scene.name = "empty";  // timing only: nothing to ray cast
    o.seconds = 10;
    o.seed = c.seed;
    o.timing.timing_offset_s = c.offset;
    o.timing.encoder_lead_s = c.lead;
    o.scanner.drop_probability = c.drop;
    o.scanner.mirror_hz = c.mirror_hz;
    o.first_scan_id = 500 + static_cast<std::uint32_t>(c.seed) * 1000;
    const SimulatedCapture cap = simulate_capture(o);
    const StreamAxis enc = encoder_axis(cap.log);
    const StreamAxis las = scan_axis(cap.log);
    EXPECT_EQ(enc.samples, cap.log.encoder.size());
    EXPECT_EQ(las.samples, cap.log.scans.size());
    // Within 1 us of the revolution (the jitter's smallest values, a few us over a
    // stretch of the hull, bound it: up to ~1e-7 s seen).
    EXPECT_NEAR(enc.period_s, 1 / c.mirror_hz, 1e-6);
    EXPECT_NEAR(las.period_s, 1 / c.mirror_hz, 1e-6);
    const double implied =
        las.intercept_s - enc.intercept_s - cap.truth.pairing_offset_scans * enc.period_s;
    EXPECT_NEAR(implied, c.offset, 2e-4);
    // The jitter left above the axes is the streams' jitter (less its small minimum).
    EXPECT_NEAR(enc.jitter_mean_s, o.timing.encoder_jitter_mean_s, 0.0005);
    EXPECT_NEAR(las.jitter_mean_s, o.timing.laser_jitter_mean_s, 0.0007);
    // Against the revolution starts: the encoder axis is t_k + encoder latency.
    const long k_first_scan = static_cast<long>(cap.truth.first_scan_id - o.first_scan_id);
    const double t_first_enc = cap.poses.times_s.at(
        static_cast<std::size_t>(k_first_scan - cap.truth.pairing_offset_scans));
    EXPECT_NEAR(enc.intercept_s, t_first_enc + o.timing.encoder_latency_s, 2e-4);
    const double t_first_scan = cap.poses.times_s.at(static_cast<std::size_t>(k_first_scan));
    EXPECT_NEAR(las.intercept_s, t_first_scan + o.timing.encoder_latency_s + c.offset, 2e-4);
  }
}

}  // namespace
}  // namespace chronoscan::laser
