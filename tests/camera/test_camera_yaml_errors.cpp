// Corrupt intrinsics files: each must throw CameraYamlError naming the file, the line and
// the key (or the missing key), never anything else and never a camera.
#include <gtest/gtest.h>

#include <string>

#include "chronoscan/camera/camera_yaml.hpp"

namespace cc = chronoscan::camera;

namespace {

const char* const kOpenCv =
    "%YAML:1.0\n"                                 // 1
    "---\n"                                       // 2
    "image_width: 640\n"                          // 3
    "image_height: 480\n"                         // 4
    "camera_matrix: !!opencv-matrix\n"            // 5
    "   rows: 3\n"                                // 6
    "   cols: 3\n"                                // 7
    "   dt: d\n"                                  // 8
    "   data: [ 500., 0., 320., 0.,\n"            // 9
    "       500., 240., 0., 0., 1. ]\n"           // 10
    "distortion_coefficients: !!opencv-matrix\n"  // 11
    "   rows: 1\n"                                // 12
    "   cols: 5\n"                                // 13
    "   dt: d\n"                                  // 14
    "   data: [ -0.1, 0.01, 0., 0., 0. ]\n";      // 15

const char* const kRos =
    "image_width: 640\n"                                       // 1
    "image_height: 480\n"                                      // 2
    "camera_name: cam\n"                                       // 3
    "camera_matrix:\n"                                         // 4
    "  rows: 3\n"                                              // 5
    "  cols: 3\n"                                              // 6
    "  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"            // 7
    "distortion_model: plumb_bob\n"                            // 8
    "distortion_coefficients:\n"                               // 9
    "  rows: 1\n"                                              // 10
    "  cols: 5\n"                                              // 11
    "  data: [-0.1, 0.01, 0, 0, 0]\n"                          // 12
    "projection_matrix:\n"                                     // 13
    "  rows: 3\n"                                              // 14
    "  cols: 4\n"                                              // 15
    "  data: [500, 0, 320, 0, 0, 500, 240, 0, 0, 0, 1, 0]\n";  // 16

struct Case {
  const char* what;
  std::string base;
  std::string find;  ///< replaced (first occurrence) by `replace`; "" appends
  std::string replace;
  std::string expected;  ///< a part of the message
};

std::string edit(const Case& c) {
  std::string s = c.base;
  if (c.find.empty()) return s + c.replace;
  const std::size_t at = s.find(c.find);
  if (at == std::string::npos) ADD_FAILURE() << c.what << ": " << c.find << " not in the base";
  return s.replace(at, c.find.size(), c.replace);
}

/// The base text up to (and including) `through`.
std::string repeat(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

std::string cut_after(const char* base, const std::string& through) {
  const std::string s = base;
  return s.substr(0, s.find(through) + through.size());
}

}  // namespace

TEST(CameraYamlErrors, TheBasesParse) {
  EXPECT_EQ(cc::parse_camera_yaml(kOpenCv, "f.yml").fx, 500);
  EXPECT_EQ(cc::parse_camera_yaml(kRos, "f.yml").cy, 240);
}

TEST(CameraYamlErrors, EachCorruptFileIsNamedByLineAndKey) {
  const Case cases[] = {
      {"missing K", kOpenCv, "camera_matrix", "camera_matrx", "f.yml: missing key 'camera_matrix'"},
      {"missing height", kOpenCv, "image_height: 480\n", "", "f.yml: missing key 'image_height'"},
      {"not a number", kOpenCv, "320., 0.,", "320., x0.,",
       "f.yml:9: camera_matrix.data[3]: 'x0.' is not a number"},
      {"not a number, second line", kOpenCv, "500., 240.,", "500., abc,",
       "f.yml:10: camera_matrix.data[5]: 'abc' is not a number"},
      {"element count", kOpenCv, "0., 0., 1. ]", "0., 1. ]",
       "f.yml:9: camera_matrix.data: 8 elements, but rows x cols = 3 x 3 needs 9"},
      {"nan", kOpenCv, "-0.1", "nan",
       "f.yml:15: distortion_coefficients.data[0]: 'nan' is not finite"},
      {"inf", kOpenCv, "500., 0., 320.", "inf, 0., 320.",
       "f.yml:9: camera_matrix.data[0]: 'inf' is not finite"},
      {"negative width", kOpenCv, "image_width: 640", "image_width: -640",
       "f.yml:3: image_width: -640 is out of range"},
      {"zero height", kOpenCv, "image_height: 480", "image_height: 0",
       "f.yml:4: image_height: 0 is out of range"},
      {"fractional width", kOpenCv, "640", "640.5",
       "f.yml:3: image_width: '640.5' is not an integer"},
      {"huge width", kOpenCv, "640", "99999999999999999999", "f.yml:3: image_width: '9999"},
      {"duplicate key", kOpenCv, "image_height: 480\n", "image_height: 480\nimage_width: 641\n",
       "f.yml:5: duplicate key 'image_width' (first on line 3)"},
      {"truncated in data", cut_after(kOpenCv, "320., 0.,\n"), "", "",
       "f.yml:9: truncated: '[' or '{' is never closed"},
      {"6 coefficients", kOpenCv, "   cols: 5\n   dt: d\n   data: [ -0.1, 0.01, 0., 0., 0. ]",
       "   cols: 6\n   dt: d\n   data: [ -0.1, 0.01, 0., 0., 0., 0. ]",
       "f.yml:11: distortion_coefficients: 6 coefficients; expected 4, 5, 8, 12 or 14"},
      {"truncated in a matrix", cut_after(kOpenCv, "   rows: 3\n"), "", "",
       "f.yml:5: camera_matrix: missing key 'cols'"},
      {"truncated after a key", cut_after(kOpenCv, "!!opencv-matrix\n"), "", "",
       "f.yml:5: camera_matrix: expected a matrix (rows, cols, data)"},
      {"skew", kOpenCv, "500., 0., 320.", "500., 3., 320.",
       "f.yml:5: camera_matrix: is not of the form [fx 0 cx; 0 fy cy; 0 0 1]"},
      {"negative fx", kOpenCv, "[ 500.,", "[ -500.,",
       "f.yml:5: camera_matrix: fx and fy must be > 0"},
      {"dt", kOpenCv, "dt: d", "dt: 3d", "f.yml:8: camera_matrix.dt: '3d'"},
      {"indentation", kOpenCv, "   cols: 3", "    cols: 3", "f.yml:7: unexpected indentation"},
      {"tab", kOpenCv, "   dt: d", "\tdt: d", "f.yml:8: tab in indentation"},
      {"control character", kOpenCv, "dt: d", "dt: \x01", "f.yml:8: control character 0x01"},
      {"unclosed quote", kOpenCv, "", "camera_name: \"abc\n", "f.yml:16: unclosed quote"},
      {"not key: value", kOpenCv, "", "garbage here\n",
       "f.yml:16: expected 'key: value', got 'garbage here'"},
      {"text after ]", kOpenCv, "1. ]", "1. ] x",
       "f.yml:10: unexpected text after the closing bracket"},
      {"empty item", kOpenCv, "0., 0., 1.", "0., , 1.",
       "f.yml:10: empty item in a flow collection"},
      {"second document", kOpenCv, "", "---\nimage_width: 3\n", "f.yml:16: a second document"},
      {"scalar for a matrix", kOpenCv, "camera_matrix: !!opencv-matrix", "camera_matrix: 5",
       "f.yml:6: unexpected indentation"},
      {"data not a list", kOpenCv, "data: [ -0.1, 0.01, 0., 0., 0. ]", "data: 0.1",
       "f.yml:15: distortion_coefficients.data: expected [ ... ]"},
      {"anchor", kOpenCv, "dt: d", "dt: &a d", "f.yml:8: anchors and aliases are not supported"},
      {"block scalar", kOpenCv, "dt: d", "dt: |",
       "f.yml:8: block scalars ('|', '>') are not supported"},
      {"flow map for data", kOpenCv, "data: [ -0.1", "data: {a: 1} #[ -0.1",
       "f.yml:15: distortion_coefficients.data: expected [ ... ]"},
      {"flow duplicate key", kOpenCv, "", "x: {a: 1,\n  a: 2}\n", "f.yml:17: duplicate key 'a'"},
      {"ros model", kRos, "plumb_bob", "equidistant",
       "f.yml:8: distortion_model: 'equidistant' is not supported"},
      {"ros projection shape", kRos,
       "cols: 4\n  data: [500, 0, 320, 0, 0, 500, 240, 0, 0, 0, 1, 0]",
       "cols: 3\n  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]",
       "f.yml:13: projection_matrix: is 3x3, not 3x4"},
      {"ros missing D", kRos,
       "distortion_coefficients:", "distortion:", "f.yml: missing key 'distortion_coefficients'"},
      {"ros matrix without rows", kRos, "  rows: 3\n  cols: 3\n", "  cols: 3\n",
       "f.yml:4: camera_matrix: missing key 'rows'"},
      {"empty", "", "", "", "f.yml: empty file"},
      {"only comments", "# nothing\n\n   # here\n", "", "", "f.yml: empty file"},
      {"a scalar document", "hello\n", "", "", "f.yml:1: expected 'key: value' lines"},
      {"deep block nesting", "a:\n", "", repeat("- ", 100) + "x\n", "f.yml:2: nesting too deep"},
      {"deep flow nesting", "a: ", "", std::string(100, '['), "f.yml:1: nesting too deep"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string text = edit(c);
    try {
      cc::parse_camera_yaml(text, "f.yml");
      ADD_FAILURE() << "accepted:\n" << text;
    } catch (const cc::CameraYamlError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos)
          << "message: " << e.what() << "\nexpected: " << c.expected;
    }
  }
}

TEST(CameraYamlErrors, TruncatedAtEveryByteNeverCrashesOrAccepts) {
  // Every prefix of a valid file either parses to the full camera (cut in trailing
  // whitespace) or throws CameraYamlError naming the file; nothing else escapes.
  const std::string full = kOpenCv;
  const cc::CameraModel whole = cc::parse_camera_yaml(full, "f.yml");
  for (std::size_t n = 0; n < full.size(); ++n) {
    try {
      const cc::CameraModel c = cc::parse_camera_yaml(full.substr(0, n), "cut.yml");
      EXPECT_EQ(c.fx, whole.fx) << n;
      EXPECT_EQ(c.dist.k1, whole.dist.k1) << n;
    } catch (const cc::CameraYamlError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("cut.yml:", 0), 0u) << e.what();
    }
  }
}
