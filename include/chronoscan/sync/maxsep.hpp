// The MaxSep objective (6.24) solved incrementally on a pair of convex hulls: the
// TICSync estimator of sec. 8.0.1.
//
// Upper-bound offsets D = {(t2, Cc(t3) - Cs(t2))} are kept in a hull convex from below,
// lower-bound offsets Q = {(t1, Cc(t0) - Cs(t1))} in a hull concave from above. By
// Theorem 7.3.7 the lines of maximum separation touch the hulls where their vertical
// distance d(t) = D(t) - Q(t) is smallest, and that point only ever moves right as data
// arrive (proved in docs/ticsync.md), so each update resumes the sweep where the last
// one stopped and runs it only when the new point lies between (or beyond) the lines of
// maximum separation: O(1) amortised per update. All decisions are exact (integer hull
// coordinates, 128-bit products); the solution equals the LP optimum on every prefix.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/reference_frame.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// The lines of maximum separation, alpha t + beta1 (upper) and alpha t + beta2 (lower),
/// in the solver's relative coordinates.
struct MaxSepSolution {
  HullPoint upper_contact;        ///< a D vertex on the upper line
  HullPoint lower_contact;        ///< a Q vertex on the lower line
  std::int64_t contact_time = 0;  ///< t*, where the hulls are closest (a vertex time)
  Slope slope_lo;                 ///< optimal slopes form [slope_lo, slope_hi], exactly; the
  Slope slope_hi;                 ///< range is one slope unless `flat` (either end may be inf)
  double slope = 0;               ///< alpha: the unique optimum, or mid-range on a flat spot
  bool flat = false;              ///< a whole range of slopes is optimal (sec. 8.0.1)
  /// beta1 - beta2 = d(t*), exactly sep_num / sep_den ns. Negative when the hulls
  /// intersect: the data are inconsistent with one line (a clock reset, sec. 8.2.1).
  int128 separation_num = 0;
  std::int64_t separation_den = 1;

  double separation() const {
    return static_cast<double>(static_cast<long double>(separation_num) /
                               static_cast<long double>(separation_den));
  }
  bool intersecting() const { return separation_num < 0; }
  /// The upper and lower lines at relative time t (ns).
  double upper_at(std::int64_t t) const {
    return static_cast<double>(upper_contact.v) + slope * static_cast<double>(t - upper_contact.t);
  }
  double lower_at(std::int64_t t) const {
    return static_cast<double>(lower_contact.v) + slope * static_cast<double>(t - lower_contact.t);
  }
  /// The offset estimate, midway between the lines (sec. 6.8.4), at relative time t.
  double midline_at(std::int64_t t) const { return 0.5 * (upper_at(t) + lower_at(t)); }
};

/// Work counters, for the benchmarks.
struct MaxSepStats {
  std::size_t searches = 0;     ///< FIND-CLOSEST-HULL-VERTICES calls
  std::size_t sweep_steps = 0;  ///< breakpoints visited by those calls
  std::size_t late_points = 0;  ///< late points that changed a hull
};

/// Incremental MaxSep on relative integer coordinates. Points normally come in time order
/// (per kind; the kinds interleave freely) and cost O(1) amortised; a late point (earlier
/// than the hull's last vertex, e.g. a reordered packet) is inserted in O(h) and the
/// closest point searched again from the left.
class MaxSepSolver {
 public:
  explicit MaxSepSolver(std::size_t hull_capacity = 64);

  /// Adds an upper-bound measurement (a point of D).
  HullPush add_upper(HullPoint p);
  /// Adds a lower-bound measurement (a point of Q).
  HullPush add_lower(HullPoint p);
  /// Forgets all points (keeps capacity: no allocation on reuse).
  void clear();

  /// True once the LP (6.24) is bounded: the two hulls' time ranges overlap.
  bool has_solution() const { return has_solution_; }
  /// The current solution; requires has_solution().
  const MaxSepSolution& solution() const { return solution_; }

  const LowerHull& upper_bounds() const { return d_; }  ///< hull of D
  const UpperHull& lower_bounds() const { return q_; }  ///< hull of Q
  const MaxSepStats& stats() const { return stats_; }

 private:
  void resolve();
  template <class Hull>
  HullPush insert_late(Hull& hull, HullPoint p);
  void search_from(std::int64_t t_start);

  LowerHull d_;
  UpperHull q_;
  bool has_solution_ = false;
  MaxSepSolution solution_;
  std::size_t hint_d_ = 0;  // D vertex at or left of the contact time
  std::size_t hint_q_ = 0;  // Q vertex at or left of the contact time
  MaxSepStats stats_;
};

/// The midline of `sol` (in `frame`'s coordinates) as a ClockModel anchored at the
/// contact time.
ClockModel midline_model(const ReferenceFrame& frame, const MaxSepSolution& sol);

/// A MaxSep solver over a run of exchanges, with the bookkeeping the error model needs.
struct MaxSepWindow {
  MaxSepSolver solver;
  std::size_t n = 0;         ///< exchanges in the window
  std::int64_t first_t = 0;  ///< earliest relative server time in the window (a t1)
  std::int64_t last_t = 0;   ///< latest relative server time in the window (a t2)
  std::size_t scored = 0;    ///< exchanges whose delay was scored (see add)
  std::size_t fast = 0;      ///< scored exchanges whose delay was below the reference
  double delay_sum_s = 0;    ///< sum of the (capped) scored delays, seconds

  explicit MaxSepWindow(std::size_t hull_capacity = 64) : solver(hull_capacity) {}
  /// Adds an exchange's bound points; `fast` says its delay was at or below a reference
  /// level of the delay model (TICSync+ uses location + scale: a fraction 1 - 1/e of the
  /// delays of a network that behaves as modelled). A NaN `delay_s` means the exchange
  /// could not be scored (no delay model yet): it then counts in neither the mean delay
  /// nor the fast fraction.
  void add(const ReferenceFrame::Points& p, bool fast = true, double delay_s = 0);
  void clear();
  /// Server time covered, seconds.
  double span_s() const { return 1e-9 * static_cast<double>(last_t - first_t); }
  /// Mean of the scored delays, seconds (0 if none).
  double mean_delay_s() const { return scored ? delay_sum_s / static_cast<double>(scored) : 0.0; }
  /// The fraction of fast exchanges among the scored, with a continuity correction:
  /// (fast + 1/2) / (scored + 1).
  double fast_fraction() const {
    return (static_cast<double>(fast) + 0.5) / (static_cast<double>(scored) + 1.0);
  }
};

}  // namespace chronoscan::sync
