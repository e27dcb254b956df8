// All densification methods behind one interface (thesis ch. 5): the greedy interpolators of
// sec. 5.3.1 and the MRFs of secs. 5.3.2-5.5, chosen by name, each with its own parameters.
// Implemented: bilinear (sec. 5.8's baseline), nr, nrc, mli, lic, plic (sec. 5.3.1), mrf1
// (Diebel and Thrun, eqs. 5.8-5.11), mrf2 (eqs. 5.12-5.35, with the projective iteration of
// sec. 5.5.1 when a camera is given). Parameter names, files and flags: params.hpp.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/interpolation.hpp"
#include "chronoscan/depth/mrf.hpp"
#include "chronoscan/depth/natural_neighbours.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

enum class Method { kBilinear, kNr, kNrc, kMli, kLic, kPlic, kMrf1, kMrf2 };

/// "bilinear", "nr", "nrc", "mli", "lic", "plic", "mrf1", "mrf2".
std::string method_name(Method m);
/// The method of a name; std::nullopt for an unknown one.
std::optional<Method> parse_method(const std::string& name);
/// Every implemented method, in the thesis's table order.
std::vector<Method> all_methods();

struct DensifyParams {
  NrcOptions nrc;
  LicOptions lic;    ///< Fig. 5.21: sigma_c 0.306 (colour standard deviations)
  PlicOptions plic;  ///< fallbacks for small stolen areas (eq. 5.7 itself has no parameter)
  MrfOptions mrf1 = default_mrf1();  ///< lambda_2nd is forced to 0
  MrfOptions mrf2;                   ///< the thesis's Fig. 5.21 values by default
  unsigned threads = 0;  ///< the one thread setting of every method (MRF solver included);
                         ///< 0 = all cores
  /// Empty when usable; otherwise a message naming the first bad field ("mrf2.sigma_c ...").
  std::string validate() const;
  static MrfOptions default_mrf1() {
    MrfOptions o;
    o.lambda_1st = 0.3;  // Fig. 5.21: lambda_dat 0.7, lambda_1st 0.3
    o.lambda_2nd = 0;
    return o;
  }
};

struct DensifyResult {
  Image range;                       ///< one channel, metres
  double seconds = 0;                ///< wall time of the method
  std::optional<MrfSummary> solver;  ///< for the MRFs
};

/// Runs a method. `camera` is used by the MRFs (projective model) and ignored by the rest.
/// Throws std::invalid_argument for mismatched sizes, no measurement or bad parameters.
DensifyResult densify(Method method, const Image& image, const MeasuredNodes& nodes,
                      const DensifyParams& params, const PinholeCamera* camera = nullptr);

}  // namespace chronoscan::depth
