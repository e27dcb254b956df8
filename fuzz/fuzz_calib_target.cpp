// libFuzzer target: the calibration target's JSON model file (calib::parse_target_model).
// Whatever it accepts must be a valid model that formats and parses back to the same values;
// the only failure allowed is CalibFileError naming the source.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/calib/target_model.hpp"

namespace cc = chronoscan::calib;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cc::TargetModel m;
  try {
    m = cc::parse_target_model(text, "fuzz");
  } catch (const cc::CalibFileError& e) {
    if (std::string_view(e.what()).rfind("fuzz:", 0) != 0) __builtin_trap();
    return 0;
  }
  if (!m.validate().empty()) __builtin_trap();
  const cc::TargetModel b = cc::parse_target_model(cc::format_target_model(m), "again");
  if (b.front_width_m != m.front_width_m || b.front_height_m != m.front_height_m ||
      b.base_width_m != m.base_width_m || b.base_height_m != m.base_height_m ||
      b.depth_m != m.depth_m || b.board_width_m != m.board_width_m ||
      b.board_height_m != m.board_height_m || b.front_rgb != m.front_rgb ||
      b.back_rgb != m.back_rgb || b.side_rgb != m.side_rgb)
    __builtin_trap();
  // The geometry of an accepted model is finite.
  for (const auto& c : cc::target_corners(m))
    if (!c.allFinite()) __builtin_trap();
  for (const auto& p : cc::target_planes(m))
    if (!p.normal.allFinite()) __builtin_trap();
  return 0;
}
