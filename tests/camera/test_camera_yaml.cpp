// Intrinsics files: OpenCV FileStorage YAML and ROS camera_info, read and written; OpenCV's
// cv::FileStorage as the independent reader and writer; corrupt files named by line and key.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <random>
#include <string>

#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/common/atomic_file.hpp"

namespace cc = chronoscan::camera;
namespace fs = std::filesystem;

namespace {

cc::CameraModel random_camera(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  cc::CameraModel c;
  c.width = 1 + static_cast<int>(4000 * u(rng));
  c.height = 1 + static_cast<int>(3000 * u(rng));
  c.fx = 100 + 3000 * u(rng);
  c.fy = c.fx * (0.9 + 0.2 * u(rng));
  c.cx = c.width * u(rng);
  c.cy = c.height * u(rng);
  c.dist = {u(rng) - 0.5, u(rng) - 0.5, 1e-3 * (u(rng) - 0.5), 1e-3 * (u(rng) - 0.5),
            u(rng) < 0.3 ? 0.0 : u(rng) - 0.5};
  return c;
}

void expect_same(const cc::CameraModel& a, const cc::CameraModel& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.dist.k1, b.dist.k1);
  EXPECT_EQ(a.dist.k2, b.dist.k2);
  EXPECT_EQ(a.dist.p1, b.dist.p1);
  EXPECT_EQ(a.dist.p2, b.dist.p2);
  EXPECT_EQ(a.dist.k3, b.dist.k3);
}

// The structure of OpenCV's calibration sample output (its left_intrinsics.yml): header,
// document start, unrelated keys, matrices whose data spans lines, an `f` matrix and a
// larger one after the two we need.
const char* const kOpenCvSample = R"(%YAML:1.0
---
nframes: 13
image_width: 640
image_height: 480
board_width: 9
square_size: 2.5000000372529030e-02
aspectRatio: 1.
flags: 2
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
per_view_reprojection_errors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: f
   data: [ 1.92965463e-01, 1.18204820e+00,
       1.73180386e-01 ]
extrinsic_parameters: !!opencv-matrix
   rows: 2
   cols: 6
   dt: d
   data: [ 1.6866673097722978e-01, 2.7567195383689680e-01,
       1.3463666677617407e-02, -7.5217911266918208e-02,
       -1.0895943925991841e-01, 3.9970206949907272e-01,
       4.1331287656496363e-01, 6.4989015618432178e-01,
       -1.3371537960145106e+00, -5.8571677080547203e-02,
       8.2925805670236566e-02, 3.5381014833230601e-01 ]
)";

void expect_opencv_sample(const cc::CameraModel& c) {
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.fx, 5.3591573396163199e+02);
  EXPECT_EQ(c.fy, 5.3591573396163199e+02);
  EXPECT_EQ(c.cx, 3.4228315473308373e+02);
  EXPECT_EQ(c.cy, 2.3557082909788173e+02);
  EXPECT_EQ(c.dist.k1, -2.6637260909660682e-01);
  EXPECT_EQ(c.dist.k2, -3.8588898922304653e-02);
  EXPECT_EQ(c.dist.p1, 1.7831947042852964e-03);
  EXPECT_EQ(c.dist.p2, -2.8122100441115472e-04);
  EXPECT_EQ(c.dist.k3, 2.3839153080878486e-01);
}

// As camera_calibration_parsers writes a monocular camera_info.
const char* const kRosSample = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo/left
camera_matrix:
  rows: 3
  cols: 3
  data: [430.15, 0, 306.5, 0, 430.3, 236.1, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.3375, 0.1172, 0.0012, -0.0007, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [430.15, 0, 306.5, 0, 0, 430.3, 236.1, 0, 0, 0, 1, 0]
)";

std::string opencv_with(const std::string& k_key, const std::string& d_key,
                        const std::string& d_shape, const std::string& d_data) {
  return "%YAML:1.0\nimage_width: 320\nimage_height: 240\n" + k_key +
         ": !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
         "   data: [ 300., 0., 160., 0., 310., 120., 0., 0., 1. ]\n" +
         d_key + ": !!opencv-matrix\n" + d_shape + "   dt: d\n   data: " + d_data + "\n";
}

}  // namespace

TEST(CameraYaml, ReadsOpenCvCalibrationSampleOutput) {
  const cc::CameraYamlDocument doc = cc::parse_camera_yaml_document(kOpenCvSample, "left.yml");
  EXPECT_EQ(doc.format, cc::YamlFormat::kOpenCv);
  expect_opencv_sample(doc.camera);
}

TEST(CameraYaml, ReadsDebiansLeftIntrinsics) {
  // data/fetch.sh's copy of opencv-doc's left_intrinsics.yml: skipped without it.
  const char* env = std::getenv("CHRONOSCAN_DATA_DIR");
  const fs::path dir =
      env ? fs::path(env)
          : fs::path(__FILE__).parent_path().parent_path().parent_path() / "data" / "cache";
  const fs::path file = dir / "real" / "calib" / "left_intrinsics.yml";
  if (!fs::exists(file)) GTEST_SKIP() << file << " not fetched (bash data/fetch.sh)";
  expect_opencv_sample(cc::read_camera_yaml(file.string()));
}

TEST(CameraYaml, ReadsRosCameraInfo) {
  const cc::CameraYamlDocument doc = cc::parse_camera_yaml_document(kRosSample, "left.yaml");
  EXPECT_EQ(doc.format, cc::YamlFormat::kRosCameraInfo);
  EXPECT_EQ(doc.camera_name, "narrow_stereo/left");
  EXPECT_EQ(doc.camera.fx, 430.15);
  EXPECT_EQ(doc.camera.cy, 236.1);
  EXPECT_EQ(doc.camera.dist.k1, -0.3375);
  EXPECT_EQ(doc.camera.dist.k3, 0);
}

TEST(CameraYaml, AcceptsOtherSamplesKeyNamesAndVectorShapes) {
  const std::string row5 = "   rows: 1\n   cols: 5\n", row4 = "   rows: 1\n   cols: 4\n";
  const std::string col8 = "   rows: 8\n   cols: 1\n";
  for (const auto& [k, d] : {std::pair{"M1", "D1"}, {"K", "D"}, {"cameraMatrix", "distCoeffs"}}) {
    SCOPED_TRACE(k);
    const cc::CameraModel c =
        cc::parse_camera_yaml(opencv_with(k, d, row5, "[ 0.1, -0.2, 0.001, 0.002, 0.03 ]"), "f");
    EXPECT_EQ(c.fx, 300);
    EXPECT_EQ(c.fy, 310);
    EXPECT_EQ(c.cx, 160);
    EXPECT_EQ(c.dist.k3, 0.03);
  }
  const cc::CameraModel four = cc::parse_camera_yaml(
      opencv_with("camera_matrix", "distortion_coefficients", row4, "[ 0.1, -0.2, 0.001, 0.002 ]"),
      "f");
  EXPECT_EQ(four.dist.p2, 0.002);
  EXPECT_EQ(four.dist.k3, 0);
  const cc::CameraModel eight = cc::parse_camera_yaml(
      opencv_with("K", "D", col8, "[ 0.1, -0.2, 0.001, 0.002, 0.03, 0., 0., 0. ]"), "f");
  EXPECT_EQ(eight.dist.k3, 0.03);
  try {
    cc::parse_camera_yaml(opencv_with("K", "D", col8, "[ 0.1, -0.2, 0, 0, 0.03, 0.5, 0, 0 ]"),
                          "f8.yml");
    ADD_FAILURE() << "a nonzero k4 was accepted";
  } catch (const cc::CameraYamlError& e) {
    EXPECT_NE(std::string(e.what()).find("f8.yml:9: D: coefficient 5"), std::string::npos)
        << e.what();
  }
}

TEST(CameraYaml, ToleratesBlockSequencesCommentsAndCrLf) {
  std::string text = std::string("# a comment\n") + kRosSample +
                     "images:\n  - left01.jpg  # first\n  - \"left 02.jpg\"\nnested:\n"
                     "- a: 1\n  b: [ 1, [2, 3] ]\n- 'it''s'\n- { x: 1, y: [a, b], z: \"q\" }\n"
                     "flow: [ { u: 1 }, {}, [] ]\n";
  const cc::CameraModel a = cc::parse_camera_yaml(text, "f");
  std::string crlf;
  for (const char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  expect_same(a, cc::parse_camera_yaml(crlf, "f"));
  EXPECT_EQ(a.fx, 430.15);
}

TEST(CameraYaml, RoundTripsBothFormatsExactly) {
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::CameraModel c = random_camera(rng);
    for (const cc::YamlFormat f : {cc::YamlFormat::kOpenCv, cc::YamlFormat::kRosCameraInfo}) {
      const cc::CameraYamlDocument doc =
          cc::parse_camera_yaml_document(cc::format_camera_yaml(c, f, "cam_1"), "rt");
      EXPECT_EQ(doc.format, f);
      expect_same(c, doc.camera);
    }
  }
}

TEST(CameraYaml, CameraNameRoundTripsQuotedWhenNeeded) {
  const cc::CameraModel c{64, 48, 50, 50, 32, 24, {}};
  for (const std::string name : {"left", "a b", "say \"hi\"", "back\\slash", "123", "x: y #z"}) {
    const std::string text = cc::format_camera_yaml(c, cc::YamlFormat::kRosCameraInfo, name);
    EXPECT_EQ(cc::parse_camera_yaml_document(text, "n").camera_name, name) << text;
  }
  EXPECT_THROW(cc::format_camera_yaml(c, cc::YamlFormat::kRosCameraInfo, "a\nb"),
               std::invalid_argument);
  cc::CameraModel bad = c;
  bad.fx = 0;
  EXPECT_THROW(cc::format_camera_yaml(bad, cc::YamlFormat::kOpenCv), std::invalid_argument);
}

TEST(CameraYaml, OpenCvFileStorageReadsWhatWeWrite) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 10; ++i) {
    SCOPED_TRACE("case " + std::to_string(i));
    const cc::CameraModel c = random_camera(rng);
    const std::string text = cc::format_camera_yaml(c, cc::YamlFormat::kOpenCv);
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    ASSERT_TRUE(fs.isOpened());
    cv::Mat K, D;
    int width = 0, height = 0;
    fs["image_width"] >> width;
    fs["image_height"] >> height;
    fs["camera_matrix"] >> K;
    fs["distortion_coefficients"] >> D;
    EXPECT_EQ(width, c.width);
    EXPECT_EQ(height, c.height);
    ASSERT_EQ(K.type(), CV_64F);
    ASSERT_EQ(D.total(), 5u);
    EXPECT_EQ(K.at<double>(0, 0), c.fx);
    EXPECT_EQ(K.at<double>(1, 1), c.fy);
    EXPECT_EQ(K.at<double>(0, 2), c.cx);
    EXPECT_EQ(K.at<double>(1, 2), c.cy);
    EXPECT_EQ(K.at<double>(2, 2), 1);
    EXPECT_EQ(D.at<double>(0), c.dist.k1);
    EXPECT_EQ(D.at<double>(2), c.dist.p1);
    EXPECT_EQ(D.at<double>(4), c.dist.k3);
  }
}

TEST(CameraYaml, ReadsWhatOpenCvFileStorageWrites) {
  std::mt19937_64 rng(6);
  for (int i = 0; i < 10; ++i) {
    SCOPED_TRACE("case " + std::to_string(i));
    const cc::CameraModel c = random_camera(rng);
    cv::FileStorage fs("out.yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "calibration_time"
       << "Wed 08 Dec 2021";
    fs << "image_width" << c.width << "image_height" << c.height;
    fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    fs << "distortion_coefficients"
       << (cv::Mat_<double>(1, 5) << c.dist.k1, c.dist.k2, c.dist.p1, c.dist.p2, c.dist.k3);
    fs << "per_view_errors" << std::vector<double>{0.1, 0.2, 0.3};
    fs << "board"
       << "{"
       << "width" << 9 << "height" << 6 << "}";
    fs << "extrinsics" << cv::Mat(cv::Mat::ones(20, 6, CV_32F) * 0.25f);
    const std::string text = fs.releaseAndGetString();
    expect_same(c, cc::parse_camera_yaml(text, "opencv"));
  }
}

TEST(CameraYaml, WriteIsReadBackAndFormatNames) {
  const fs::path dir = fs::path(testing::TempDir()) / "camera_yaml_write";
  fs::create_directories(dir);
  const cc::CameraModel c{640, 480, 500.25, 501.5, 319.75, 240.125, {-0.2, 0.05, 1e-4, -2e-4, 0}};
  for (const char* name : {"opencv", "ros"}) {
    const std::string path = (dir / (std::string(name) + ".yaml")).string();
    cc::write_camera_yaml(path, c, cc::format_from_name(name));
    expect_same(c, cc::read_camera_yaml(path));
    EXPECT_EQ(cc::format_name(cc::format_from_name(name)), name);
  }
  EXPECT_FALSE(cc::parse_yaml_format("xml").has_value());
  EXPECT_THROW(cc::format_from_name("xml"), std::invalid_argument);
  try {
    cc::read_camera_yaml((dir / "missing.yaml").string());
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.yaml"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}
