// The files of the depth commands: measurements in any of their formats, ground truth, and
// the synthetic scenes written as a data set (image.png, truth.pfm, sparse.csv,
// intrinsics.txt).
#pragma once

#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"
#include "chronoscan/depth/synthetic.hpp"

namespace chronoscan::depth {

/// Measurements for `image` from u,v,range[,confidence] (.csv, .txt; off-image and invalid
/// rows dropped and counted in *snap) or a sparse range image (.pfm, or a 16-bit .png of
/// `png_scale` metres per unit) of the image's size. Throws std::runtime_error naming the file.
MeasuredNodes read_measurements(const std::string& path, const Image& image, double png_scale,
                                SnapSummary* snap = nullptr);

/// Ground truth for `image` (one channel, same size; NaN, inf or <= 0 = unknown). With
/// `depth_camera`, the file holds depth, turned into range through that camera. Throws
/// std::runtime_error naming the file.
Image read_truth(const std::string& path, const Image& image,
                 const PinholeCamera* depth_camera = nullptr);

/// image.png, truth.pfm, sparse.csv (u,v,range) and, with a camera, intrinsics.txt.
void write_scene(const SyntheticScene& s, common::StagedDirectory& dir);

}  // namespace chronoscan::depth
