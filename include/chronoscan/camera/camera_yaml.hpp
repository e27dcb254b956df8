// Camera intrinsics files, read and written: OpenCV's FileStorage YAML (what OpenCV's
// calibration samples and cv::FileStorage write: `%YAML:1.0`, `camera_matrix: !!opencv-matrix`
// with rows, cols, dt, data; also the key names M1/D1, K/D and cameraMatrix/distCoeffs of
// other samples) and ROS camera_info YAML (camera_calibration_parsers: camera_matrix,
// distortion_model plumb_bob, distortion_coefficients, rectification_matrix,
// projection_matrix).
//
// The reader is this library's own, for the subset of YAML these files use (block mappings
// and sequences, flow sequences `[ ... ]` over several lines, plain and quoted scalars, tags,
// comments); anything outside it, and any file that does not describe a usable camera,
// throws CameraYamlError naming the file, the line and the key.
//
// Distortion vectors of 4 (k1 k2 p1 p2), 5, 8, 12 or 14 coefficients are read in OpenCV's
// order; terms beyond k3 (rational, thin prism, tilt) must be zero, as the model has none.
// An empty vector means no distortion. ROS's rectification and projection matrices are
// checked for shape but not used (a monocular camera_info has R = I, P = [K | 0]).
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "chronoscan/camera/camera_model.hpp"

namespace chronoscan::camera {

/// A corrupt or unusable intrinsics file: "<file>:<line>: <key>: <what>".
class CameraYamlError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class YamlFormat { kOpenCv, kRosCameraInfo };

/// "opencv" / "ros".
std::string format_name(YamlFormat format);
std::optional<YamlFormat> parse_yaml_format(std::string_view name);
/// parse_yaml_format, throwing std::invalid_argument naming the known formats.
YamlFormat format_from_name(std::string_view name);

/// What an intrinsics file holds besides the camera.
struct CameraYamlDocument {
  CameraModel camera;
  YamlFormat format = YamlFormat::kOpenCv;
  std::string camera_name;  ///< ROS camera_name; empty when the file has none
};

/// Parses either format (detected: a `%YAML:1.0` header or an `!!opencv-matrix` tag means
/// OpenCV, else ROS camera_info). `name` (the file name) starts every error message.
CameraYamlDocument parse_camera_yaml_document(std::string_view text, const std::string& name);
CameraModel parse_camera_yaml(std::string_view text, const std::string& name);
/// Reads `path` (std::runtime_error if it cannot be read) and parses it.
CameraModel read_camera_yaml(const std::string& path);

/// The file text; doubles with 17 significant digits, so that they read back exactly.
/// Throws std::invalid_argument for an invalid camera, or a camera_name with control
/// characters.
std::string format_camera_yaml(const CameraModel& camera, YamlFormat format,
                               const std::string& camera_name = "camera");
/// format_camera_yaml written atomically (common::write_file_atomically).
void write_camera_yaml(const std::string& path, const CameraModel& camera, YamlFormat format,
                       const std::string& camera_name = "camera");

}  // namespace chronoscan::camera
