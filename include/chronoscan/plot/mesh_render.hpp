// A small software rasteriser: a shaded picture of a triangle mesh as PNG bytes, for
// `chronoscan demo` and `chronoscan cloud mesh --png`. No GPU, no display.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"

namespace chronoscan::plot {

struct RenderOptions {
  int width = 800;                         ///< pixels
  int height = 800;                        ///< pixels
  cloud::Vec3 view_dir{-0.35, -0.45, -1};  ///< camera looks along this direction
  cloud::Vec3 up{0, 1, 0};                 ///< up in the picture
  cloud::Vec3 light_dir{-0.3, -0.6, -1};   ///< light travels along this direction
  double fill = 0.85;                      ///< fraction of the picture the mesh spans
};

/// Orthographic, z-buffered, Lambert-shaded with two-sided lighting (back faces tinted
/// so that inconsistent orientation shows). Returns the PNG file contents.
/// Throws std::invalid_argument for an empty mesh or a non-positive size.
std::string render_mesh_png(const cloud::TriangleMesh& mesh, const RenderOptions& options = {});

/// PNG file contents of an 8-bit RGB raster (row-major, top row first, w * h * 3 bytes).
std::string encode_rgb_png(int w, int h, const std::vector<std::uint8_t>& rgb);

}  // namespace chronoscan::plot
