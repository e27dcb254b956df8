// Locating the target in a camera image (thesis sec. 4.2.4, after Posner et al.): the image
// is rectified with the intrinsics; the coloured front plane and back board are found from
// the user's rough seeds (or, without seeds, by a detector of the model's two colours); the
// edges of the front rectangle and of the base (the inner rim of the back board's colour)
// are located to sub-pixel accuracy, and the 8 corners are the intersections of those lines.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib {

/// Rough pixel positions (rectified image) inside the front plane and inside the back board.
/// File form: two lines "front U V" and "back U V" ('#' comments).
struct RegionSeeds {
  Vec2 front{0, 0};
  Vec2 back{0, 0};
};
/// Throws CalibFileError naming `name` and the line.
RegionSeeds parse_region_seeds(std::string_view text, const std::string& name);
RegionSeeds read_region_seeds(const std::string& path);
/// The file form ("front U V\nback U V\n", numbers that read back exactly).
std::string format_region_seeds(const RegionSeeds& seeds);

struct TargetImageOptions {
  double colour_tolerance = 60;     ///< max RGB distance from the model colour, grey levels
  double edge_band_px = 3;          ///< half-width of the band searched across each edge
  std::size_t min_region_px = 200;  ///< a coloured region smaller than this is not the target
  int edge_samples = 60;            ///< sub-pixel edge points per side

  std::string validate() const;  ///< empty, or names the field
};

struct TargetImageResult {
  bool ok = false;
  std::string message;  ///< why not, when !ok ("no region of the front colour (220,30,30)")
  std::array<Vec2, kTargetCorners> corners_px{};     ///< rectified image, model corner order
  std::array<double, kTargetCorners> line_rms_px{};  ///< fit RMS of the lines meeting at
                                                     ///< each corner (the larger of two)
  std::size_t front_region_px = 0, back_region_px = 0;
};

/// `rectified` is an RGB image already rectified (camera::rectify); seeds are optional.
/// Throws std::invalid_argument for invalid options or a non-RGB image; every data-dependent
/// failure is !ok + message.
TargetImageResult locate_target_in_image(const depth::Image& rectified, const TargetModel& model,
                                         const std::optional<RegionSeeds>& seeds,
                                         const TargetImageOptions& options);

}  // namespace chronoscan::calib
