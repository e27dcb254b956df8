// The reference reading every estimator measures its exchanges from, so that hull
// geometry works on small exact integers whatever the clocks' epochs.
#pragma once

#include <cstdint>
#include <optional>

#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// Maps exchanges into a solver's relative integer coordinates: times relative to the
/// reference server reading, offsets relative to the reference offset.
class ReferenceFrame {
 public:
  bool is_set() const { return set_; }
  void set(const Exchange& first);
  void clear() { set_ = false; }
  ServerTime time_origin() const { return ServerTime::from_ns(t_ref_); }
  Duration offset_origin() const { return Duration(v_ref_); }

  struct Points {
    HullPoint lower;  ///< (t1, Cc(t0) - Cs(t1)), Eq. (6.4)
    HullPoint upper;  ///< (t2, Cc(t3) - Cs(t2)), Eq. (6.7)
  };
  /// The exchange's bound points, or nullopt if a coordinate would leave the hull range
  /// (|x| >= 2^61 ns) or overflow.
  std::optional<Points> points(const Exchange& e) const;
  /// As points(), but the first exchange whose points fit becomes the reference.
  std::optional<Points> locate(const Exchange& e);
  /// A relative time (ns) for server reading s, if in range.
  std::optional<std::int64_t> relative_time(ServerTime s) const;

  /// The line tau(origin + anchor_rel) = offset origin + offset_rel_ns with slope
  /// `skew`, as an absolute ClockModel (saturating for absurd inputs).
  ClockModel model_at(std::int64_t anchor_rel, double offset_rel_ns, double skew) const;

 private:
  bool set_ = false;
  std::int64_t t_ref_ = 0;
  std::int64_t v_ref_ = 0;
};

}  // namespace chronoscan::sync
