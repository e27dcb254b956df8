// The calibration target's wireframe model (thesis sec. 4.2.3, fig. 4.10): corners on their
// planes, outward normals, faces, and the JSON model file (round trip, a table of bad files).
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>

#include "chronoscan/calib/target_model.hpp"
#include "support/temp_dir.hpp"

namespace chronoscan::calib {
namespace {

/// Which planes each corner lies on (0-3 front, 4-7 base).
constexpr int kCornerPlanes[kTargetCorners][3] = {{0, 2, 4}, {0, 2, 5}, {0, 3, 5}, {0, 3, 4},
                                                  {1, 2, 4}, {1, 2, 5}, {1, 3, 5}, {1, 3, 4}};

TargetModel random_model(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.1, 0.6);
  TargetModel m;
  m.front_width_m = u(rng);
  m.front_height_m = u(rng);
  m.base_width_m = m.front_width_m + u(rng);
  m.base_height_m = m.front_height_m + u(rng);
  m.depth_m = u(rng);
  m.board_width_m = m.base_width_m + u(rng);
  m.board_height_m = m.base_height_m + u(rng);
  m.front_rgb = {static_cast<int>(seed % 256), 1, 2};
  return m;
}

std::string error_of(const std::string& text) {
  try {
    parse_target_model(text, "model.json");
  } catch (const CalibFileError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TargetModel, CornersLieOnExactlyTheirThreePlanes) {
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TargetModel m = seed == 0 ? TargetModel{} : random_model(seed);
    ASSERT_EQ(m.validate(), "");
    const auto corners = target_corners(m);
    const auto planes = target_planes(m);
    for (int c = 0; c < kTargetCorners; ++c) {
      int on = 0;
      for (int p = 0; p < kTargetPlanes; ++p) {
        const double dist = planes[p].normal.dot(corners[c] - planes[p].point);
        const bool expected =
            kCornerPlanes[c][0] == p || kCornerPlanes[c][1] == p || kCornerPlanes[c][2] == p;
        if (std::abs(dist) < 1e-12) ++on;
        EXPECT_EQ(std::abs(dist) < 1e-12, expected) << "corner " << c << " plane " << p;
      }
      EXPECT_EQ(on, 3) << "corner " << c;
    }
    for (const ModelPlane& p : planes) EXPECT_NEAR(p.normal.norm(), 1, 1e-15);
  }
}

TEST(TargetModel, NormalsPointOutwardsAndFacesAreOnTheirPlanes) {
  const TargetModel m;
  const auto planes = target_planes(m);
  const auto faces = target_faces(m);
  const Vec3 inside(0, 0, 0.5 * m.depth_m);  // the pyramid's interior
  EXPECT_EQ(planes[0].normal, Vec3::UnitZ());
  EXPECT_EQ(planes[1].normal, Vec3::UnitZ());
  EXPECT_GT(planes[2].normal.y(), 0);  // top: up and out
  EXPECT_GT(planes[2].normal.z(), 0);
  EXPECT_LT(planes[3].normal.y(), 0);  // bottom: down and out
  EXPECT_LT(planes[4].normal.x(), 0);  // left
  EXPECT_GT(planes[5].normal.x(), 0);  // right
  for (int p = 2; p < kTargetPlanes; ++p) {
    EXPECT_GT(planes[p].normal.z(), 0) << p;
    EXPECT_LT(planes[p].normal.dot(inside - planes[p].point), 0) << p;
  }
  // Top normal of the default model: (0, depth, run) normalised, run = 0.15.
  EXPECT_NEAR(planes[2].normal.y() / planes[2].normal.z(), 0.2 / 0.15, 1e-12);
  for (int p = 0; p < kTargetPlanes; ++p) {
    Vec3 area = Vec3::Zero();
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(planes[p].normal.dot(faces[p][i] - planes[p].point), 0, 1e-12) << p;
      area += faces[p][i].cross(faces[p][(i + 1) % 4]);
    }
    // Clockwise seen from outside, like the corners' order (top-left, top-right, ...).
    EXPECT_LT(area.dot(planes[p].normal), 0) << "face " << p;
  }
  EXPECT_EQ(faces[1][1], Vec3(0.65, 0.5, 0));
  EXPECT_STREQ(target_plane_name(TargetPlane::kFront), "front");
  EXPECT_STREQ(target_plane_name(TargetPlane::kRight), "right");
  EXPECT_STREQ(target_plane_name(TargetPlane::kTop), "top");
}

TEST(TargetModel, FileRoundTripAndDefaults) {
  for (std::uint64_t seed = 1; seed < 10; ++seed) {
    const TargetModel m = random_model(seed);
    const TargetModel b = parse_target_model(format_target_model(m), "again");
    EXPECT_EQ(b.front_width_m, m.front_width_m);
    EXPECT_EQ(b.base_height_m, m.base_height_m);
    EXPECT_EQ(b.depth_m, m.depth_m);
    EXPECT_EQ(b.board_width_m, m.board_width_m);
    EXPECT_EQ(b.front_rgb, m.front_rgb);
  }
  const TargetModel d = parse_target_model("{}", "empty");
  EXPECT_EQ(d.front_width_m, TargetModel{}.front_width_m);
  const TargetModel p = parse_target_model(R"({"target": {"depth_m": 0.25}})", "partial");
  EXPECT_EQ(p.depth_m, 0.25);
  EXPECT_EQ(p.base_width_m, TargetModel{}.base_width_m);
  // The documented example (target_model.hpp).
  const TargetModel doc = parse_target_model(
      R"({"target": {"front_width_m": 0.4, "front_height_m": 0.3, "base_width_m": 0.8,
          "base_height_m": 0.6, "depth_m": 0.2, "board_width_m": 1.3, "board_height_m": 1.0,
          "front_rgb": [220, 30, 30], "back_rgb": [30, 60, 220], "side_rgb": [235, 235, 235]}})",
      "doc");
  EXPECT_EQ(doc.back_rgb, (Rgb{30, 60, 220}));
  chronoscan::testing::TempDir dir("target_model");
  const std::string path = dir.file("model.json");
  std::ofstream(path) << format_target_model(random_model(3));
  EXPECT_EQ(read_target_model(path).depth_m, random_model(3).depth_m);
  try {
    read_target_model(dir.file("missing.json"));
    ADD_FAILURE() << "no exception";
  } catch (const CalibFileError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.json"), std::string::npos) << e.what();
  }
}

TEST(TargetModel, BadFilesAreRefusedNamingTheField) {
  struct Case {
    const char* text;
    const char* expect;
  };
  const Case cases[] = {
      {"", "not valid JSON"},
      {"{", "not valid JSON"},
      {"[1, 2]", "expected a JSON object"},
      {R"({"targte": {}})", "unknown key 'targte'"},
      {R"({"target": 3})", "target must be an object"},
      {R"({"target": {"depth": 0.2}})", "unknown key 'target.depth'"},
      {R"({"target": {"depth_m": "0.2"}})", "target.depth_m must be a number"},
      {R"({"target": {"depth_m": null}})", "target.depth_m must be a number"},
      {R"({"target": {"depth_m": true}})", "target.depth_m must be a number"},
      {R"({"target": {"depth_m": 1e999}})", "number overflow"},
      {R"({"target": {"depth_m": -0.2}})", "TargetModel.depth_m must be finite and > 0"},
      {R"({"target": {"front_width_m": 0.9}})", "TargetModel.front_width_m must be < base_width_m"},
      {R"({"target": {"base_height_m": 1.2}})",
       "TargetModel.base_height_m must be < board_height_m"},
      {R"({"target": {"front_rgb": [1, 2]}})", "target.front_rgb must be an array of 3"},
      {R"({"target": {"side_rgb": [1, 2, 256]}})", "target.side_rgb[2] must be an integer 0-255"},
      {R"({"target": {"back_rgb": [1, 2.5, 3]}})", "target.back_rgb[1] must be an integer"},
      {R"({"target": {"back_rgb": "red"}})", "target.back_rgb must be an array"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind("model.json: ", 0), 0u) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << e;
  }
}

TEST(TargetModel, ValidateNamesTheField) {
  TargetModel m;
  EXPECT_EQ(m.validate(), "");
  m.board_width_m = 0.7;
  EXPECT_EQ(m.validate(), "TargetModel.base_width_m must be < board_width_m");
  m = TargetModel{};
  m.front_height_m = std::nan("");
  EXPECT_EQ(m.validate(), "TargetModel.front_height_m must be finite and > 0");
  m = TargetModel{};
  m.front_rgb[0] = -1;
  EXPECT_EQ(m.validate(), "TargetModel.front_rgb must be in 0-255");
}

}  // namespace chronoscan::calib
