// libFuzzer target: the PCD reader (ascii, binary, binary_compressed with LZF), and the PCD
// and PLY writers on whatever it accepts.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/cloud/io.hpp"

namespace cc = chronoscan::cloud;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    cc::ReadStats st;
    const cc::PointCloud c = cc::parse_point_cloud(bytes, "pcd", "fuzz", &st);
    if (!c.validate().empty()) __builtin_trap();
    if (c.size() + st.nan_points_dropped != st.declared_points) __builtin_trap();
    for (const char* format : {"pcd", "ply"}) {
      std::string out;
      try {
        out = cc::encode_point_cloud(c, format);
      } catch (const cc::CloudIoError&) {
        continue;  // e.g. a field name the writer reserves
      }
      const cc::PointCloud back = cc::parse_point_cloud(out, format, "fuzz");
      if (back.points != c.points || back.colors != c.colors || back.extra.size() != c.extra.size())
        __builtin_trap();
    }
  } catch (const cc::CloudIoError& e) {
    if (std::string_view(e.what()).rfind("fuzz: ", 0) != 0) __builtin_trap();
  }
  return 0;
}
