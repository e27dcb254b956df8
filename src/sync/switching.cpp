#include "chronoscan/sync/switching.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace chronoscan::sync {

std::string SwitchingOptions::validate() const {
  if (!(switch_period_s > 0) || !std::isfinite(switch_period_s))
    return "switch_period_s must be > 0";
  if (!(bound_confidence > 0 && bound_confidence < 1)) return "bound_confidence must lie in (0, 1)";
  if (auto m = delay_fit.validate(); !m.empty()) return "delay_fit: " + m;
  return {};
}

SwitchingEstimator::SwitchingEstimator(const SwitchingOptions& options)
    : opt_(options),
      active_(options.hull_capacity),
      pending_(options.hull_capacity),
      delays_(options.delay_fit) {
  if (auto m = opt_.validate(); !m.empty()) throw std::invalid_argument("SwitchingOptions: " + m);
}

void SwitchingEstimator::reset() {
  frame_.clear();
  active_.clear();
  pending_.clear();
  delays_.reset();
  switches_ = 0;
}

UpdateResult SwitchingEstimator::update(const Exchange& e) {
  const Admission admitted = admit_exchange(frame_, e);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;
  active_.add(*pts);
  pending_.add(*pts);
  if (pending_.solver.has_solution() && pending_.span_s() > opt_.switch_period_s) {
    std::swap(active_, pending_);
    pending_.clear();
    ++switches_;
  }
  const bool kept = delays_.add(e);
  return {UpdateStatus::kAccepted, kept ? SyncEvent::kNone : SyncEvent::kOutlier};
}

std::optional<ClockModel> SwitchingEstimator::model() const {
  if (!active_.solver.has_solution()) return std::nullopt;
  return midline_model(frame_, active_.solver.solution());
}

ErrorBound SwitchingEstimator::error_bound() const {
  return window_error_bound(active_, frame_, delays_, opt_.bound_confidence);
}

}  // namespace chronoscan::sync
