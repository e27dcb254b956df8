// libFuzzer target: the text readers. The first byte picks XYZ, PWN or OFF (OFF is also
// read as a mesh); accepted clouds are written as XYZ and read back.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/cloud/io.hpp"

namespace cc = chronoscan::cloud;

namespace {
/// TriangleMesh::validate's conditions, checked here so that the target links only the I/O.
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* formats[] = {"xyz", "pwn", "off"};
  const char* format = formats[data[0] % 3];
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  const auto named = [](const cc::CloudIoError& e) {
    if (std::string_view(e.what()).rfind("fuzz: ", 0) != 0) __builtin_trap();
  };
  try {
    const cc::PointCloud c = cc::parse_point_cloud(bytes, format, "fuzz");
    if (!c.validate().empty()) __builtin_trap();
    const cc::PointCloud back =
        cc::parse_point_cloud(cc::encode_point_cloud(c, "xyz"), "xyz", "fuzz");
    if (back.points != c.points || back.normals != c.normals) __builtin_trap();
  } catch (const cc::CloudIoError& e) {
    named(e);
  }
  if (data[0] % 3 == 2) {
    try {
      const cc::TriangleMesh m = cc::parse_mesh(bytes, "off", "fuzz");
      if (!m.validate().empty()) __builtin_trap();
    } catch (const cc::CloudIoError& e) {
      named(e);
    }
  }
  return 0;
}
