// Sparse laser ranges projected into the image: the "measured nodes" of sec. 5.2. A
// measurement falls on the pixel nearest its (u, v); several on one pixel are averaged.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

struct RangeMeasurement {
  double u = 0, v = 0;      ///< image position, pixels ((0, 0) = centre of the top-left pixel)
  double range = 0;         ///< metres, > 0
  double confidence = 1.0;  ///< sigma_i of eq. (5.21), in (0, 1]; the sensor model sets it
};

/// Measurements snapped to pixels: one per measured pixel, in row-major pixel order.
struct MeasuredNodes {
  int width = 0, height = 0;
  std::vector<std::uint32_t> pixel;  ///< y * width + x
  std::vector<double> range;         ///< metres
  std::vector<double> confidence;    ///< in (0, 1]
  std::size_t size() const { return pixel.size(); }
  bool empty() const { return pixel.empty(); }
};

struct SnapSummary {
  std::size_t used = 0;     ///< measurements on a pixel
  std::size_t outside = 0;  ///< dropped: off the image
  std::size_t invalid = 0;  ///< dropped: range not finite or <= 0, confidence not in (0, 1]
  std::size_t merged = 0;   ///< measurements that shared a pixel with an earlier one
};

/// Snaps measurements onto a width x height grid (rounding u, v); drops and counts those off
/// the image or invalid; averages those sharing a pixel (confidence-weighted).
MeasuredNodes snap_to_pixels(const std::vector<RangeMeasurement>& m, int width, int height,
                             SnapSummary* summary = nullptr);

/// The known pixels of a sparse range image (a pixel is measured when known_range()).
MeasuredNodes measured_from_range_image(const Image& sparse);

/// Parses "u,v,range[,confidence]" lines (commas or whitespace; '#' comments; an optional
/// header line starting with a letter). Throws std::runtime_error naming `name` and the line.
std::vector<RangeMeasurement> parse_range_csv(std::string_view text,
                                              const std::string& name = "input");
std::vector<RangeMeasurement> read_range_csv(const std::string& path);

/// Sec. 5.8's protocol: a random subset of the known pixels of a ground-truth range image,
/// each kept with probability `density` (measurements per pixel, over all pixels), i.e.
/// round(density * pixels) known pixels drawn without replacement (fewer if fewer are known).
MeasuredNodes sample_measurements(const Image& truth, double density, std::uint64_t seed);

/// A sparse range image (NaN where nothing was measured) of the nodes.
Image to_range_image(const MeasuredNodes& nodes);

}  // namespace chronoscan::depth
