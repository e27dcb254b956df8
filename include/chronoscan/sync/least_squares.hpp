// Ordinary least squares of the midpoint offset on server time (the regression
// baseline of sec. 6.8.2: Elson et al.'s RBS, Aweya et al.).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

struct LeastSquaresOptions {
  std::size_t window = 0;  ///< exchanges in the sliding window; 0 = every exchange (else >= 2)

  /// Empty when the options are usable, otherwise the reason they are not.
  std::string validate() const;
};

/// Two-sided Student t quantile t_{0.975}(df) used by the prediction bound (df >= 1):
/// exact table values for df <= 30, interpolated in 1/df beyond, 1.96 in the limit.
double student_t_975(std::size_t df);

/// Least-squares line tau(s) = a + alpha * s through the midpoint offsets
/// ((lower + upper bound) / 2 at server time (server_recv + server_send) / 2).
///
/// Incremental and O(1) per update: running means and centred co-moments (Welford),
/// updated on add and, for a sliding window, downdated on removal; the window's sums are
/// recomputed from its ring buffer (two-pass) once every `window` removals so rounding
/// cannot accumulate (O(1) amortised; the buffer is allocated once, at construction).
/// All sums are of doubles relative to the first exchange, so absolute epochs lose
/// nothing.
///
/// One exchange gives a model with skew 0 (so do exchanges that all share one midpoint
/// time). The error bound is available from n >= 3: a 95 % prediction bound for a
/// midpoint offset, q * s * sqrt(1 + 1/n + (t - mean)^2 / Sxx) with s the residual
/// standard error and q = t_{0.975}(n - 2), relaxed (by sqrt(a + b) <= sqrt(a) + sqrt(b))
/// to the ErrorBound form: offset_ns = q s sqrt(1 + 1/n), slope = q s / sqrt(Sxx), over
/// the window's midpoint times. It assumes independent, identically distributed midpoint
/// errors; it knows nothing of delay asymmetry, which biases every midpoint alike.
///
/// Exchanges are out of order (rejected) when their server_recv or server_send is
/// earlier than that of the previous accepted exchange.
class LeastSquaresEstimator final : public ClockEstimator {
 public:
  /// Throws std::invalid_argument when options.validate() is not empty.
  explicit LeastSquaresEstimator(LeastSquaresOptions options = {});

  std::string_view name() const override { return "least-squares"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  ErrorBound error_bound() const override;
  /// Exchanges in the fit (all of them, or those in the window).
  std::size_t samples() const override { return n_; }

  const LeastSquaresOptions& options() const { return options_; }
  /// Residual standard error of the midpoint offsets about the line, ns (n >= 3).
  std::optional<double> residual_std_ns() const;

 private:
  struct Sample {
    std::int64_t t2 = 0;  ///< server_recv + server_send - 2 * ref_t, ns: twice the time
    std::int64_t v2 = 0;  ///< lower + upper bound - 2 * ref_v, ns: twice the offset
  };
  void add(double x, double y);
  void remove(double x, double y);
  void recompute();
  bool slope_defined() const { return n_ >= 2 && sxx_ > 0; }

  LeastSquaresOptions options_;
  std::vector<Sample> ring_;   // sliding window only
  std::size_t ring_head_ = 0;  // oldest sample
  std::size_t removals_ = 0;   // since the last recompute

  std::size_t n_ = 0;
  double mean_x_ = 0;  ///< mean midpoint time, ns relative to frame_'s time origin
  double mean_y_ = 0;  ///< mean midpoint offset, ns relative to frame_'s offset origin
  double sxx_ = 0;
  double syy_ = 0;
  double sxy_ = 0;
  std::int64_t first_t2_ = 0;  ///< earliest midpoint time in the fit (twice, relative)
  std::int64_t last_t2_ = 0;   ///< latest midpoint time in the fit (twice, relative)

  ReferenceFrame frame_;  ///< (server_recv, lower bound) of the first exchange
  ServerOrder order_;     ///< server readings of the last exchange used
};

}  // namespace chronoscan::sync
