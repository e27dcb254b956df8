// Derivative-free minimisation by the Nelder-Mead simplex (what Matlab's fminsearch, which
// the thesis uses in sec. 4.1.1, implements): standard reflection 1, expansion 2,
// contraction 1/2, shrink 1/2.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace chronoscan::common {

struct NelderMeadOptions {
  std::size_t max_iterations = 400;
  double initial_step = 0.05;  ///< the initial simplex: x0 + step e_i (in x's units)
  double x_tolerance = 1e-9;   ///< stop when the simplex is this small (max |x_i - x_best|) ...
  double f_tolerance = 1e-14;  ///< ... and its values differ by at most this
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct NelderMeadResult {
  std::vector<double> x;
  double value = 0;
  std::size_t iterations = 0;
  std::size_t evaluations = 0;
  bool converged = false;  ///< the tolerances were met before max_iterations (at a finite value)
};

/// Minimises f from x0 (non-empty). Throws std::invalid_argument for bad options or an
/// empty (or non-finite) x0. A non-finite f value counts as +infinity. Deterministic: the
/// same f, x0 and options give the same result.
NelderMeadResult nelder_mead(const std::function<double(const std::vector<double>&)>& f,
                             std::vector<double> x0, const NelderMeadOptions& options = {});

}  // namespace chronoscan::common
