#include "chronoscan/depth/interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::depth {

namespace {

std::vector<cloud::Vec3> node_positions(const MeasuredNodes& nodes) {
  std::vector<cloud::Vec3> p;
  p.reserve(nodes.size());
  for (auto px : nodes.pixel) p.emplace_back(px % nodes.width, px / nodes.width, 0.0);
  return p;
}

void check(const MeasuredNodes& nodes, const char* what) {
  if (nodes.empty()) throw std::invalid_argument(std::string(what) + ": no measured node");
  if (nodes.width <= 0 || nodes.height <= 0)
    throw std::invalid_argument(std::string(what) + ": empty image");
}

}  // namespace

Image nearest_range(const MeasuredNodes& nodes, unsigned threads) {
  check(nodes, "nearest_range");
  const auto pos = node_positions(nodes);
  const cloud::KdTree tree(pos);
  Image out(nodes.width, nodes.height, 1);
  cloud::parallel_for(
      static_cast<std::size_t>(nodes.height),
      [&](std::size_t y0, std::size_t y1) {
        for (std::size_t y = y0; y < y1; ++y)
          for (int x = 0; x < nodes.width; ++x) {
            const std::uint32_t k = tree.nearest(cloud::Vec3(x, static_cast<double>(y), 0));
            out.data[y * nodes.width + x] = static_cast<float>(nodes.range[k]);
          }
      },
      threads, 8);
  return out;
}

Image nearest_range_colour(const Image& image, const MeasuredNodes& nodes, const NrcOptions& o,
                           unsigned threads) {
  check(nodes, "nearest_range_colour");
  if (image.width != nodes.width || image.height != nodes.height)
    throw std::invalid_argument("nearest_range_colour: image and measurements differ in size");
  if (!(o.sigma_d > 0) || !(o.sigma_c > 0))
    throw std::invalid_argument("nearest_range_colour: sigma_d and sigma_c must be > 0");
  const int ch = image.channels;
  // Scales: sigma_d in node spacings, sigma_c in colour standard deviations.
  const double spacing = std::sqrt(static_cast<double>(image.pixels()) / nodes.size());
  double mean[3] = {0, 0, 0}, var = 0;
  for (std::size_t i = 0; i < image.pixels(); ++i)
    for (int c = 0; c < ch; ++c) mean[c] += image.data[i * ch + c];
  for (int c = 0; c < ch; ++c) mean[c] /= static_cast<double>(image.pixels());
  for (std::size_t i = 0; i < image.pixels(); ++i)
    for (int c = 0; c < ch; ++c) {
      const double d = image.data[i * ch + c] - mean[c];
      var += d * d;
    }
  var /= static_cast<double>(image.pixels());
  const double sd = o.sigma_d * spacing;
  const double sc = o.sigma_c * std::sqrt(std::max(var, 1e-12));
  const double inv_d2 = 1.0 / (sd * sd), inv_c2 = 1.0 / (sc * sc);
  const auto pos = node_positions(nodes);
  const cloud::KdTree tree(pos);
  Image out(nodes.width, nodes.height, 1);
  cloud::parallel_for(
      static_cast<std::size_t>(nodes.height),
      [&](std::size_t y0, std::size_t y1) {
        std::vector<std::uint32_t> idx;
        std::vector<double> d2;
        for (std::size_t y = y0; y < y1; ++y)
          for (int x = 0; x < nodes.width; ++x) {
            const std::size_t j = y * nodes.width + x;
            const float* cj = &image.data[j * ch];
            double best = std::numeric_limits<double>::infinity();
            std::uint32_t arg = 0;
            for (std::size_t k = 16;; k *= 4) {
              tree.knn(cloud::Vec3(x, static_cast<double>(y), 0), k, &idx, &d2);
              for (std::size_t c = 0; c < idx.size(); ++c) {
                const float* ci = &image.data[static_cast<std::size_t>(nodes.pixel[idx[c]]) * ch];
                double dc = 0;
                for (int q = 0; q < ch; ++q) dc += (ci[q] - cj[q]) * (ci[q] - cj[q]);
                const double cost = d2[c] * inv_d2 + dc * inv_c2;  // -log of eq. (5.2)
                if (cost < best || (cost == best && idx[c] < arg)) {
                  best = cost;
                  arg = idx[c];
                }
              }
              // Done when every node beyond the k-th costs more on distance alone.
              if (idx.size() < k || d2.back() * inv_d2 > best) break;
            }
            out.data[j] = static_cast<float>(nodes.range[arg]);
          }
      },
      threads, 4);
  return out;
}

}  // namespace chronoscan::depth
