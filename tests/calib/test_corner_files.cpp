// Corner files of the two locators: seeded round trips (exact), minimal hand-made files, and
// corrupt files naming the file and the field.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "chronoscan/calib/corner_files.hpp"
#include "chronoscan/calib/session.hpp"

namespace cc = chronoscan::calib;

namespace {

cc::TargetLaserResult random_laser(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-3, 3);
  cc::TargetLaserResult r;
  r.ok = true;
  for (auto& c : r.corners_laser) c = cc::Vec3(u(rng), u(rng), u(rng));
  cc::PoseXyzRpy p;
  p.xyz_m = cc::Vec3(u(rng), u(rng), u(rng));
  p.rpy_deg = cc::Vec3(u(rng) * 50, u(rng) * 20, u(rng) * 50);
  r.T_laser_target = cc::to_isometry(p);
  Eigen::Matrix<double, 6, 6> A;
  for (int i = 0; i < 36; ++i) A(i / 6, i % 6) = u(rng) * 1e-3;
  r.covariance = A * A.transpose();
  for (std::size_t i = 0; i < r.plane_points.size(); ++i) r.plane_points[i] = 100 + 7 * i;
  r.rms_m = 0.0113;
  r.iterations = 9;
  r.cropped_points = 5000;
  r.ransac_planes = 5;
  r.gated_out = 321;
  return r;
}

cc::TargetImageResult random_image(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 640);
  cc::TargetImageResult r;
  r.ok = true;
  for (auto& c : r.corners_px) c = cc::Vec2(u(rng), u(rng));
  for (auto& v : r.line_rms_px) v = u(rng) / 1000;
  r.front_region_px = 1234;
  r.back_region_px = 56789;
  return r;
}

template <typename F>
std::string error_of(F&& parse) {
  try {
    parse();
  } catch (const cc::CalibFileError& e) {
    return e.what();
  }
  return "";
}

const std::string kEightPx = "[[1,2],[3,4],[5,6],[7,8],[9,10],[11,12],[13,14],[15,16]]";
const std::string kImageHeader = R"({"format": "chronoscan-target-image-corners", "version": 1, )";
const std::string kLaserHeader = R"({"format": "chronoscan-target-laser-corners", "version": 1, )";

}  // namespace

TEST(CornerFiles, LaserRoundTripIsExact) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::TargetLaserResult r = random_laser(rng);
    const std::string text = cc::format_laser_corners(r, "pose00/target.ply");
    const cc::TargetLaserResult g = cc::parse_laser_corners(text, "c.json");
    EXPECT_TRUE(g.ok);
    for (int i = 0; i < cc::kTargetCorners; ++i) EXPECT_EQ(g.corners_laser[i], r.corners_laser[i]);
    EXPECT_EQ(g.T_laser_target.matrix(), r.T_laser_target.matrix());
    EXPECT_EQ(g.covariance, r.covariance);
    EXPECT_EQ(g.plane_points, r.plane_points);
    EXPECT_EQ(g.rms_m, r.rms_m);
    EXPECT_EQ(g.iterations, r.iterations);
    EXPECT_EQ(g.gated_out, r.gated_out);
    EXPECT_EQ(cc::format_laser_corners(g, "pose00/target.ply"), text);
    EXPECT_NE(text.find("\"front\": 100"), std::string::npos);
  }
}

TEST(CornerFiles, ImageRoundTripIsExact) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const cc::TargetImageResult r = random_image(rng);
    const std::string text = cc::format_image_corners(r, "pose00/target.png");
    const cc::TargetImageResult g = cc::parse_image_corners(text, "c.json");
    EXPECT_TRUE(g.ok);
    for (int i = 0; i < cc::kTargetCorners; ++i) {
      EXPECT_EQ(g.corners_px[i], r.corners_px[i]);
      EXPECT_EQ(g.line_rms_px[i], r.line_rms_px[i]);
    }
    EXPECT_EQ(g.front_region_px, r.front_region_px);
    EXPECT_EQ(cc::format_image_corners(g, "pose00/target.png"), text);
  }
}

TEST(CornerFiles, MinimalHandMadeFiles) {
  const cc::TargetImageResult im =
      cc::parse_image_corners(kImageHeader + R"("corners_px": )" + kEightPx + "}", "i.json");
  EXPECT_TRUE(im.ok);
  EXPECT_EQ(im.corners_px[7], cc::Vec2(15, 16));
  const cc::TargetLaserResult la = cc::parse_laser_corners(
      kLaserHeader +
          R"("corners_laser": [[0,0,1],[1,0,1],[1,1,1],[0,1,1],[0,0,2],[2,0,2],[2,2,2],[0,2,2]]})",
      "l.json");
  EXPECT_TRUE(la.ok);
  EXPECT_EQ(la.corners_laser[6], cc::Vec3(2, 2, 2));
  EXPECT_EQ(la.covariance, cc::Matrix6::Zero());
}

TEST(CornerFiles, CorruptFilesNameTheField) {
  const auto image = [](const std::string& text) {
    return error_of([&] { cc::parse_image_corners(text, "i.json"); });
  };
  const auto laser = [](const std::string& text) {
    return error_of([&] { cc::parse_laser_corners(text, "l.json"); });
  };
  EXPECT_NE(image("").find("i.json: invalid JSON"), std::string::npos);
  EXPECT_NE(image(kImageHeader + R"("x": 1})").find("i.json: corners_px: missing"),
            std::string::npos);
  EXPECT_NE(image(kImageHeader + R"("corners_px": [[1,2]]})").find("corners_px: expected 8 rows"),
            std::string::npos);
  EXPECT_NE(image(kImageHeader + R"("corners_px": [[1,2],[3,4],[5,6],[7,8],[9,10],[11,"a"],)"
                                 R"([13,14],[15,16]]})")
                .find("corners_px[5][1]: expected a number"),
            std::string::npos);
  EXPECT_NE(image(kImageHeader + R"("corners_px": )" + kEightPx + R"(, "line_rms_px": [1]})")
                .find("line_rms_px: expected a list of 8"),
            std::string::npos);
  // A laser file is not an image file.
  EXPECT_NE(image(kLaserHeader + R"("corners_px": )" + kEightPx + "}").find("format: expected"),
            std::string::npos);
  EXPECT_NE(laser(kLaserHeader + R"("corners_laser": )" + kEightPx + "}")
                .find("corners_laser[0]: expected a list of 3"),
            std::string::npos);
  const std::string corners3 =
      R"("corners_laser": [[0,0,1],[1,0,1],[1,1,1],[0,1,1],[0,0,2],[2,0,2],[2,2,2],[0,2,2]])";
  EXPECT_NE(laser(kLaserHeader + corners3 + R"(, "plane_points": {"middle": 3}})")
                .find("plane_points: unknown plane 'middle'"),
            std::string::npos);
  EXPECT_NE(laser(kLaserHeader + corners3 + R"(, "plane_points": {"front": -3}})")
                .find("plane_points.front: -3 out of range"),
            std::string::npos);
  EXPECT_NE(laser(kLaserHeader + corners3 + R"(, "gated_out": 1.5})")
                .find("gated_out: expected an integer"),
            std::string::npos);
  EXPECT_THROW(cc::read_laser_corners("/nonexistent/c.json"), cc::CalibFileError);
}

TEST(CornerFiles, RefusesResultsThatAreNotOk) {
  cc::TargetLaserResult l;
  EXPECT_THROW(cc::format_laser_corners(l, "x"), std::invalid_argument);
  cc::TargetImageResult i;
  EXPECT_THROW(cc::format_image_corners(i, "x"), std::invalid_argument);
  i.ok = true;
  i.corners_px[3].x() = NAN;
  EXPECT_THROW(cc::format_image_corners(i, "x"), std::invalid_argument);
}
