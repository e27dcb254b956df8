// The Moon estimator (6.23): the line hard up under the one-way upper-bound offsets that
// minimises the summed gap, found as the hull segment spanning t_mid (sec. 7.1.1,
// after Zhang et al.). Its offset is biased by the minimum network delay (sec. 7.6);
// it is here as the thesis's point of comparison for MaxSep.
#pragma once

#include <cstddef>
#include <optional>

#include "chronoscan/sync/convex_hull.hpp"
#include "chronoscan/sync/estimator.hpp"
#include "chronoscan/sync/maxsep.hpp"

namespace chronoscan::sync {

class MoonEstimator final : public ClockEstimator {
 public:
  explicit MoonEstimator(std::size_t hull_capacity = 64);

  std::string_view name() const override { return "moon"; }
  UpdateResult update(const Exchange& e) override;
  void reset() override;
  std::optional<ClockModel> model() const override;
  std::size_t samples() const override { return n_; }

  const LowerHull& hull() const { return hull_; }
  /// Index of the hull segment spanning t_mid (the later one on a tie), if any.
  std::optional<std::size_t> segment() const;

 private:
  ReferenceFrame frame_;
  LowerHull hull_;
  std::size_t n_ = 0;
  int128 sum_t_ = 0;     // sum of the relative upper-bound times
  std::size_t seg_ = 0;  // segment hint: hull_[seg_].t <= t_mid
};

}  // namespace chronoscan::sync
