// libFuzzer target: camera intrinsics files (OpenCV FileStorage YAML and ROS camera_info).
// Failures must be CameraYamlError naming the source (anything else escaping is a bug);
// whatever parses must be a valid camera that formats and parses back, in both formats, to
// the same numbers.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/camera/camera_yaml.hpp"

namespace cc = chronoscan::camera;

namespace {

bool same(const cc::CameraModel& a, const cc::CameraModel& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.dist.k1 == b.dist.k1 && a.dist.k2 == b.dist.k2 &&
         a.dist.p1 == b.dist.p1 && a.dist.p2 == b.dist.p2 && a.dist.k3 == b.dist.k3;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cc::CameraYamlDocument doc;
  try {
    doc = cc::parse_camera_yaml_document(text, "fuzz");
  } catch (const cc::CameraYamlError& e) {
    if (std::string_view(e.what()).rfind("fuzz:", 0) != 0) __builtin_trap();
    return 0;
  }
  if (!doc.camera.validate().empty()) __builtin_trap();
  for (const cc::YamlFormat f : {cc::YamlFormat::kOpenCv, cc::YamlFormat::kRosCameraInfo}) {
    std::string name = "camera";
    for (const char c : doc.camera_name)
      if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f) name += c;
    const cc::CameraYamlDocument back =
        cc::parse_camera_yaml_document(cc::format_camera_yaml(doc.camera, f, name), "again");
    if (back.format != f || !same(back.camera, doc.camera)) __builtin_trap();
    if (f == cc::YamlFormat::kRosCameraInfo && back.camera_name != name) __builtin_trap();
  }
  return 0;
}
