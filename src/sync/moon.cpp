#include "chronoscan/sync/moon.hpp"

namespace chronoscan::sync {

MoonEstimator::MoonEstimator(std::size_t hull_capacity) : hull_(hull_capacity) {}

void MoonEstimator::reset() {
  frame_.clear();
  hull_.clear();
  n_ = 0;
  sum_t_ = 0;
  seg_ = 0;
}

UpdateResult MoonEstimator::update(const Exchange& e) {
  const Admission admitted = admit_exchange(frame_, e);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;
  const bool late = !hull_.empty() && pts->upper.t < hull_.back().t;
  hull_.insert(pts->upper);
  ++n_;
  sum_t_ += pts->upper.t;
  if (late) seg_ = 0;  // the hull may have changed anywhere: find the segment afresh
  // t_mid only moves right and the hull only changes at its end: clamp the hint to the
  // surviving vertices and walk it right (O(1) amortised).
  if (hull_.size() >= 2) {
    if (seg_ > hull_.size() - 2) seg_ = hull_.size() - 2;
    const auto at_or_before_mid = [&](std::size_t i) {
      return static_cast<int128>(hull_[i].t) * static_cast<int128>(n_) <= sum_t_;
    };
    while (seg_ > 0 && !at_or_before_mid(seg_)) --seg_;
    while (seg_ + 2 < hull_.size() && at_or_before_mid(seg_ + 1)) ++seg_;
  }
  return {};
}

std::optional<std::size_t> MoonEstimator::segment() const {
  if (hull_.size() < 2) return std::nullopt;
  return seg_;
}

std::optional<ClockModel> MoonEstimator::model() const {
  const auto s = segment();
  if (!s) return std::nullopt;
  const HullPoint a = hull_[*s];
  const double slope = hull_.segment_slope(*s).value();
  return frame_.model_at(a.t, static_cast<double>(a.v), slope);
}

}  // namespace chronoscan::sync
