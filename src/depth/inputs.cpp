#include "chronoscan/depth/inputs.hpp"

#include <fmt/core.h>

#include <stdexcept>

#include "chronoscan/common/text.hpp"
#include "chronoscan/depth/image_io.hpp"

namespace chronoscan::depth {

using common::ends_with_ci;

MeasuredNodes read_measurements(const std::string& path, const Image& image, double png_scale,
                                SnapSummary* snap) {
  if (ends_with_ci(path, ".csv") || ends_with_ci(path, ".txt"))
    return snap_to_pixels(read_range_csv(path), image.width, image.height, snap);
  Image r;
  if (ends_with_ci(path, ".pfm"))
    r = read_pfm(path);
  else if (ends_with_ci(path, ".png"))
    r = read_range_png(path, png_scale);
  else
    throw std::runtime_error(path + ": sparse input must be .csv, .pfm or a 16-bit .png");
  if (r.channels != 1)
    throw std::runtime_error(path + ": a sparse range image must have one channel");
  if (r.width != image.width || r.height != image.height)
    throw std::runtime_error(fmt::format("{} is {}x{} but the image is {}x{}", path, r.width,
                                         r.height, image.width, image.height));
  return measured_from_range_image(r);
}

Image read_truth(const std::string& path, const Image& image, const PinholeCamera* depth_camera) {
  Image truth = read_image(path);
  if (truth.channels != 1) throw std::runtime_error(path + ": ground truth must have one channel");
  if (truth.width != image.width || truth.height != image.height)
    throw std::runtime_error(fmt::format("{} is {}x{} but the image is {}x{}", path, truth.width,
                                         truth.height, image.width, image.height));
  if (depth_camera)
    for (int y = 0; y < truth.height; ++y)
      for (int x = 0; x < truth.width; ++x)
        if (known_range(truth.at(x, y)))
          truth.at(x, y) = static_cast<float>(depth_camera->range_from_depth(x, y, truth.at(x, y)));
  return truth;
}

void write_scene(const SyntheticScene& s, common::StagedDirectory& dir) {
  write_png(dir.path("image.png"), s.image);
  write_pfm(dir.path("truth.pfm"), s.truth);
  std::string csv = "u,v,range\n";
  for (std::size_t k = 0; k < s.nodes.size(); ++k)
    csv += fmt::format("{},{},{:.9g}\n", s.nodes.pixel[k] % s.nodes.width,
                       s.nodes.pixel[k] / s.nodes.width, s.nodes.range[k]);
  common::write_file_atomically(dir.path("sparse.csv"), csv);
  if (s.has_camera)
    common::write_file_atomically(
        dir.path("intrinsics.txt"),
        fmt::format("{} {} {} {}\n", s.camera.fx, s.camera.fy, s.camera.cx, s.camera.cy));
}

}  // namespace chronoscan::depth
