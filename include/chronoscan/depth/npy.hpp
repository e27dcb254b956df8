// NumPy arrays from .npy files and .npz archives (ZIP, stored or deflate members), as the
// Middlebury disparity shipped by Debian's python3-skimage (motorcycle_disp.npz). Only what
// such files use is supported: little-endian float32/float64, C or Fortran order, any
// number of dimensions; ZIP without ZIP64, encryption or multiple disks.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/image_io.hpp"

namespace chronoscan::depth {

struct NpyArray {
  std::vector<std::size_t> shape;  ///< C order (rows first)
  std::vector<float> data;         ///< row-major (converted from Fortran order if needed)
  std::string dtype;               ///< as in the header, e.g. "<f4"
};

/// Throws DepthIoError naming `name` and what is wrong.
NpyArray parse_npy(std::string_view bytes, const std::string& name = "npy");

/// The member of a ZIP archive (e.g. "arr_0.npy"); "" = the first member. Throws
/// DepthIoError naming `name`.
std::string zip_member(std::string_view zip, const std::string& member,
                       const std::string& name = "zip");

/// A .npy file, or member `member` ("" = the first) of a .npz file, chosen by extension.
NpyArray read_npy(const std::string& path, const std::string& member = "");

/// A 2-D array as a one-channel image (shape = height, width). Throws DepthIoError if the
/// array is not 2-D.
Image npy_to_image(const NpyArray& a, const std::string& name = "npy");

}  // namespace chronoscan::depth
