// The camera simulator's image effects after sampling: separable Gaussian optical blur,
// vignetting, Gaussian sensor noise and 8-bit quantisation.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "chronoscan/common/parallel.hpp"
#include "render_internal.hpp"

namespace chronoscan::camera::detail {

namespace {

/// Mirror index into [0, n) ("symmetric": -1 -> 0, n -> n - 1).
int mirror(int i, int n) {
  while (i < 0 || i >= n) i = i < 0 ? -i - 1 : 2 * n - i - 1;
  return i;
}

std::vector<float> gaussian_kernel(double sigma_px) {
  const int radius = std::max(1, static_cast<int>(std::ceil(4 * sigma_px)));
  std::vector<float> k(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i) sum += std::exp(-0.5 * i * i / (sigma_px * sigma_px));
  for (int i = -radius; i <= radius; ++i)
    k[i + radius] = static_cast<float>(std::exp(-0.5 * i * i / (sigma_px * sigma_px)) / sum);
  return k;
}

/// The horizontal pass: each row mirrored into a padded copy, then convolved.
void blur_rows(const depth::Image& in, depth::Image& out, const std::vector<float>& kernel,
               unsigned threads) {
  const int radius = static_cast<int>(kernel.size() / 2);
  const int w = in.width, c = in.channels;
  common::parallel_for(
      static_cast<std::size_t>(in.height),
      [&](std::size_t begin, std::size_t end) {
        std::vector<float> padded(static_cast<std::size_t>(w + 2 * radius) * c);
        for (std::size_t y = begin; y < end; ++y) {
          for (int x = -radius; x < w + radius; ++x)
            for (int ch = 0; ch < c; ++ch)
              padded[(x + radius) * c + ch] = in.at(mirror(x, w), static_cast<int>(y), ch);
          float* row = &out.at(0, static_cast<int>(y), 0);
          for (int i = 0; i < w * c; ++i) {
            float sum = 0;
            for (int k = 0; k <= 2 * radius; ++k) sum += kernel[k] * padded[i + k * c];
            row[i] = sum;
          }
        }
      },
      threads, 8);
}

/// The vertical pass: each output row a weighted sum of (mirrored) input rows.
void blur_columns(const depth::Image& in, depth::Image& out, const std::vector<float>& kernel,
                  unsigned threads) {
  const int radius = static_cast<int>(kernel.size() / 2);
  const std::size_t row_values = static_cast<std::size_t>(in.width) * in.channels;
  common::parallel_for(
      static_cast<std::size_t>(in.height),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t y = begin; y < end; ++y) {
          float* row = out.data.data() + y * row_values;
          std::fill(row, row + row_values, 0.0f);
          for (int k = -radius; k <= radius; ++k) {
            const int ys = mirror(static_cast<int>(y) + k, in.height);
            const float* src = in.data.data() + ys * row_values;
            const float g = kernel[k + radius];
            for (std::size_t i = 0; i < row_values; ++i) row[i] += g * src[i];
          }
        }
      },
      threads, 8);
}

std::uint64_t row_seed(std::uint64_t seed, std::uint64_t row) {
  std::uint64_t x =
      seed * 0x9E3779B97F4A7C15ULL + row * 0xD1B54A32D192ED03ULL + 0x632BE59BD9B4E019ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace

void gaussian_blur(depth::Image& image, double sigma_px, unsigned threads) {
  if (sigma_px <= 0) return;
  const auto kernel = gaussian_kernel(sigma_px);
  depth::Image tmp(image.width, image.height, image.channels);
  blur_rows(image, tmp, kernel, threads);
  blur_columns(tmp, image, kernel, threads);
}

void apply_vignetting(depth::Image& image, const CameraModel& camera, double vignetting) {
  if (vignetting <= 0) return;
  double r2_corner = 0;  // to the farthest corner pixel centre
  for (double x : {0.0, camera.width - 1.0})
    for (double y : {0.0, camera.height - 1.0})
      r2_corner = std::max(r2_corner,
                           (x - camera.cx) * (x - camera.cx) + (y - camera.cy) * (y - camera.cy));
  if (r2_corner <= 0) return;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const double r2 = (x - camera.cx) * (x - camera.cx) + (y - camera.cy) * (y - camera.cy);
      const auto f = static_cast<float>(1 - vignetting * r2 / r2_corner);
      for (int ch = 0; ch < image.channels; ++ch) image.at(x, y, ch) *= f;
    }
}

void add_noise(depth::Image& image, double sigma, std::uint64_t seed, unsigned threads) {
  if (sigma <= 0) return;
  // One generator per row, seeded from (seed, row): the same image for any thread count.
  const std::size_t row_values = static_cast<std::size_t>(image.width) * image.channels;
  common::parallel_for(
      static_cast<std::size_t>(image.height),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t y = begin; y < end; ++y) {
          std::mt19937_64 rng(row_seed(seed, y));
          std::normal_distribution<double> normal(0.0, sigma);
          float* row = image.data.data() + y * row_values;
          for (std::size_t i = 0; i < row_values; ++i) row[i] += static_cast<float>(normal(rng));
        }
      },
      threads, 8);
}

void quantize(depth::Image& image) {
  for (float& v : image.data) v = std::clamp(std::round(v), 0.0f, 255.0f);
}

}  // namespace chronoscan::camera::detail
