// libFuzzer target: the region seeds file of `calib target-image` (parse_region_seeds).
// Whatever the parser accepts must hold finite seeds and format and parse back to the same
// values; a failure must be the documented CalibFileError naming the source.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/calib/target_image.hpp"

namespace cc = chronoscan::calib;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cc::RegionSeeds seeds;
  try {
    seeds = cc::parse_region_seeds(text, "fuzz");
  } catch (const cc::CalibFileError& e) {
    if (std::string_view(e.what()).rfind("fuzz:", 0) != 0) __builtin_trap();
    return 0;
  }
  if (!seeds.front.allFinite() || !seeds.back.allFinite()) __builtin_trap();
  const cc::RegionSeeds again = cc::parse_region_seeds(cc::format_region_seeds(seeds), "again");
  if (again.front != seeds.front || again.back != seeds.back) __builtin_trap();
  return 0;
}
