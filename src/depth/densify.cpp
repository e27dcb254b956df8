#include "chronoscan/depth/densify.hpp"

#include <chrono>
#include <stdexcept>

namespace chronoscan::depth {

std::string method_name(Method m) {
  switch (m) {
    case Method::kBilinear:
      return "bilinear";
    case Method::kNr:
      return "nr";
    case Method::kNrc:
      return "nrc";
    case Method::kMli:
      return "mli";
    case Method::kLic:
      return "lic";
    case Method::kPlic:
      return "plic";
    case Method::kMrf1:
      return "mrf1";
    case Method::kMrf2:
      return "mrf2";
  }
  return "?";
}

std::optional<Method> parse_method(const std::string& name) {
  for (Method m : all_methods())
    if (method_name(m) == name) return m;
  return std::nullopt;
}

std::vector<Method> all_methods() {
  return {Method::kBilinear, Method::kNr,   Method::kNrc,  Method::kMli,
          Method::kLic,      Method::kPlic, Method::kMrf1, Method::kMrf2};
}

std::string DensifyParams::validate() const {
  if (auto m = mrf1.validate(); !m.empty()) return "mrf1." + m;
  if (auto m = mrf2.validate(); !m.empty()) return "mrf2." + m;
  return {};
}

DensifyResult densify(Method method, const Image& image, const MeasuredNodes& nodes,
                      const DensifyParams& p, const PinholeCamera* camera) {
  if (image.width != nodes.width || image.height != nodes.height)
    throw std::invalid_argument("densify: the measurements are for a " +
                                std::to_string(nodes.width) + "x" + std::to_string(nodes.height) +
                                " image, the image is " + std::to_string(image.width) + "x" +
                                std::to_string(image.height));
  if (nodes.empty()) throw std::invalid_argument("densify: no measurement on the image");
  const auto t0 = std::chrono::steady_clock::now();
  DensifyResult r;
  switch (method) {
    case Method::kBilinear:
      r.range = bilinear_range(nodes, p.threads);
      break;
    case Method::kNr:
      r.range = nearest_range(nodes, p.threads);
      break;
    case Method::kNrc:
      r.range = nearest_range_colour(image, nodes, p.nrc, p.threads);
      break;
    case Method::kMli:
      r.range = natural_neighbour_range(nodes, p.threads);
      break;
    case Method::kLic:
      r.range = natural_neighbour_range_colour(image, nodes, p.lic, p.threads);
      break;
    case Method::kPlic:
      r.range = natural_neighbour_range_adaptive(image, nodes, p.plic, p.threads);
      break;
    case Method::kMrf1: {
      MrfOptions o = p.mrf1;
      o.lambda_2nd = 0;
      auto m = solve_mrf(image, nodes, o, camera, p.threads);
      r.range = std::move(m.range);
      r.solver = m.summary;
      break;
    }
    case Method::kMrf2: {
      auto m = solve_mrf(image, nodes, p.mrf2, camera, p.threads);
      r.range = std::move(m.range);
      r.solver = m.summary;
      break;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace chronoscan::depth
