// The Sirdey-Maurice MaxSep linear programme (6.24), solved from scratch by a revised
// simplex method on every update: the O(N)-per-update batch reference that the
// incremental hull algorithm (sec. 8.0.1) improves on, and an independent check of it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// Optimum of (6.24): the lines alpha t + beta_upper (under every upper-bound point) and
/// alpha t + beta_lower (over every lower-bound point) of maximum separation.
struct LpSolution {
  bool bounded = false;      ///< false when (6.24) is unbounded: a set is empty or the
                             ///< two sets' time ranges do not overlap
  double slope = 0;          ///< alpha, dimensionless
  double beta_upper_ns = 0;  ///< beta_1: upper line at t = 0 (the reference), ns
  double beta_lower_ns = 0;  ///< beta_2: lower line at t = 0 (the reference), ns
  double separation_ns = 0;  ///< beta_1 - beta_2, the optimum (< 0 if the sets cross)
  int iterations = 0;        ///< simplex pivots, phase I and phase II together
};

/// Solves (6.24) for upper-bound points (t_i, d_i) and lower-bound points (t'_j, q_j),
/// integer ns relative to any reference, in any order, repeats allowed. Throws
/// std::invalid_argument when a coordinate's magnitude is not below kMaxHullCoordinate.
///
/// Method: the LP dual, in standard form with three equality rows,
///   min  sum_i y_i d_i - sum_j z_j q_j
///   s.t. sum_i y_i = 1,  sum_j z_j = 1,  sum_i y_i t_i - sum_j z_j t'_j = 0,  y, z >= 0,
/// by a two-phase revised simplex (artificial variables for phase I) with a 3x3 basis,
/// pricing all N + M columns per pivot: Dantzig's rule, switching to Bland's rule after
/// a run of degenerate pivots so that the (very common) ties cannot cycle. Every column
/// has one time entry and 0/1 elsewhere, so with |coordinates| < 2^61 the basis inverse
/// (adjugate over determinant), the basic solution, the multipliers and each reduced
/// cost numerator fit in 128-bit integers: all pricing and ratio tests are exact. The
/// primal solution (alpha, beta_1, beta_2) is read off the optimal basis's simplex
/// multipliers pi = c_B B^-1 as (pi_0, pi_1, -pi_2); only the final division rounds.
/// When every point of both sets has the same time, alpha is not determined (one row
/// is redundant) and 0 is returned for it.
LpSolution solve_maxsep_lp(const std::vector<HullPoint>& upper,
                           const std::vector<HullPoint>& lower);

/// Batch MaxSep estimator: stores every exchange's bound points (relative to the first
/// exchange: server_recv and lower bound) and re-solves (6.24) from scratch on each
/// update, O(N) per pivot. The model is skew alpha with the offset line midway between
/// the two lines of maximum separation, alpha t + (beta_1 + beta_2) / 2, anchored at the
/// latest server_send. With a single exchange (server_recv < server_send) the LP is
/// unbounded and there is no model (a lone exchange with zero turnaround is bounded: the
/// model then has skew 0). No error bound is offered.
///
/// Exchanges are out of order (rejected) when their server_recv or server_send is
/// earlier than that of the previous accepted exchange.
class BatchLpEstimator final : public ClockEstimator {
 public:
  BatchLpEstimator() = default;

  std::string_view name() const override { return "batch-lp"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  /// Exchanges stored.
  std::size_t samples() const override { return upper_.size(); }

  /// The latest solve (not bounded before the first exchange).
  const LpSolution& solution() const { return solution_; }
  /// Upper-bound points (server_send, upper bound) relative to reference().
  const std::vector<HullPoint>& upper_points() const { return upper_; }
  /// Lower-bound points (server_recv, lower bound) relative to reference().
  const std::vector<HullPoint>& lower_points() const { return lower_; }
  /// The reference reading: (first server_recv, first lower bound), or nullopt.
  std::optional<std::pair<ServerTime, Duration>> reference() const;

 private:
  std::vector<HullPoint> upper_;
  std::vector<HullPoint> lower_;
  LpSolution solution_;
  // Exact multipliers of the latest bounded solve: alpha = p0 / den, beta_1 = p1 / den,
  // beta_2 = -p2 / den.
  int128 p0_ = 0, p1_ = 0, p2_ = 0, den_ = 1;

  ReferenceFrame frame_;  ///< (server_recv, lower bound) of the first exchange
  ServerOrder order_;     ///< server readings of the last exchange used
};

}  // namespace chronoscan::sync
