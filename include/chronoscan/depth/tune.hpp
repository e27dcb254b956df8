// Sec. 5.8's training: "a grid search over the parameter space for each method", minimising
// the MSE against the ground truth on a training image at one density; the winners become a
// parameter file (params.hpp) that eval, densify and the demo then apply unchanged.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "chronoscan/common/log.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/methods.hpp"

namespace chronoscan::depth {

/// Axes of one method's grid: parameter-file key -> values, searched as a full product.
using TuneGrid = std::vector<std::pair<std::string, std::vector<double>>>;

/// The built-in grids, per method (ours and the peers').
std::map<std::string, TuneGrid> default_tune_grids();
/// Replaces or adds one axis from "method.param=v1,v2,..."; throws std::invalid_argument
/// naming the spec when it is malformed.
void set_grid_axis(std::map<std::string, TuneGrid>& grids, const std::string& spec);

struct TuneRun {
  std::map<std::string, double> params;  ///< the grid point
  double mse = 0, rmse = 0;              ///< m^2, m
  double seconds = 0;
  bool converged = false;  ///< an MRF's solve converged (always true for the others)
  std::string error;       ///< non-empty: the method refused the setting (no scores)
};

struct TuneResult {
  std::string method;
  double best_mse = 0;                        ///< m^2, over converged runs
  std::map<std::string, double> best_params;  ///< only what the grid varied
  std::vector<TuneRun> runs;                  ///< every grid point, in grid order
};

/// Runs `method` at every point of `grid` on the runner's inputs and scores it against
/// `truth` (range_errors). Notes each run on `log`. Throws std::invalid_argument for a
/// parameter our method does not have (before any run), std::runtime_error when no setting
/// worked.
TuneResult tune_method(MethodRunner& runner, const std::string& method, const TuneGrid& grid,
                       const Image& truth, common::LogSink* log = nullptr);

}  // namespace chronoscan::depth
