#include "chronoscan/sync/estimators.hpp"

#include "chronoscan/sync/batch_lp.hpp"
#include "chronoscan/sync/kalman.hpp"
#include "chronoscan/sync/least_squares.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/midpoint.hpp"
#include "chronoscan/sync/moon.hpp"
#include "chronoscan/sync/switching.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::sync {

const std::vector<std::string>& estimator_names() {
  static const std::vector<std::string> names = {
      "ticsync+", "maxsep", "moon", "midpoint", "least-squares", "kalman", "switching", "batch-lp"};
  return names;
}

std::unique_ptr<ClockEstimator> make_estimator(std::string_view name) {
  if (name == "ticsync+") return std::make_unique<TicSyncPlus>();
  if (name == "maxsep") return std::make_unique<MaxSepEstimator>();
  if (name == "moon") return std::make_unique<MoonEstimator>();
  if (name == "midpoint") return std::make_unique<MinRttMidpointEstimator>();
  if (name == "least-squares") return std::make_unique<LeastSquaresEstimator>();
  if (name == "kalman") return std::make_unique<KalmanEstimator>();
  if (name == "switching") return std::make_unique<SwitchingEstimator>();
  if (name == "batch-lp") return std::make_unique<BatchLpEstimator>();
  return nullptr;
}

std::string estimator_name_list() {
  std::string out;
  for (const auto& n : estimator_names()) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

}  // namespace chronoscan::sync
