// libFuzzer target: the PLY reader (as a cloud and as a mesh), and the writer on whatever it
// accepts: every encoding must read back to the same cloud.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/cloud/io.hpp"

namespace cc = chronoscan::cloud;

namespace {
void check_error(const cc::CloudIoError& e) {
  if (std::string_view(e.what()).rfind("fuzz: ", 0) != 0) __builtin_trap();  // must name the source
}

/// TriangleMesh::validate's conditions, checked here so that the target links only the I/O.
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const cc::PointCloud c = cc::parse_point_cloud(bytes, "ply", "fuzz");
    if (!c.validate().empty()) __builtin_trap();
    for (auto enc : {cc::PlyEncoding::kAscii, cc::PlyEncoding::kBinaryLittleEndian,
                     cc::PlyEncoding::kBinaryBigEndian}) {
      std::string out;
      try {
        out = cc::encode_ply(c, enc);
      } catch (const cc::CloudIoError&) {
        continue;  // e.g. an extra property whose name the writer reserves
      }
      const cc::PointCloud back = cc::parse_point_cloud(out, "ply", "fuzz");
      if (back.size() != c.size() || back.extra.size() != c.extra.size()) __builtin_trap();
      if (back.points != c.points || back.colors != c.colors) __builtin_trap();
    }
  } catch (const cc::CloudIoError& e) {
    check_error(e);
  }
  try {
    const cc::TriangleMesh m = cc::parse_mesh(bytes, "ply", "fuzz");
    if (!m.validate().empty()) __builtin_trap();
    const cc::TriangleMesh back =
        cc::parse_mesh(cc::encode_mesh_ply(m, cc::PlyEncoding::kBinaryBigEndian), "ply", "fuzz");
    if (back.vertices != m.vertices || back.triangles != m.triangles) __builtin_trap();
  } catch (const cc::CloudIoError& e) {
    check_error(e);
  }
  return 0;
}
