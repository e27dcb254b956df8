// The camera simulator's image effects and input checks: sensor noise (its level and its
// seed), blur (keeps the mean), vignetting (its stated fraction at the corners), noise
// textures, thread-count independence, and invalid inputs that name their field.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "camera/render_test_util.hpp"

namespace chronoscan::camera {
namespace {

using testing::barrel;
using testing::exact_options;
using testing::image_mean;
using testing::regular_polygon;
using testing::test_camera;

RenderScene flat_scene(float grey) {
  RenderScene scene;
  scene.background = {grey, grey, grey};
  return scene;
}

/// A scene with a bright hexagon and a checker board in the middle, dark around.
RenderScene busy_scene() {
  RenderScene scene;
  scene.background = {30, 30, 30};
  scene.polygons.push_back(
      regular_polygon(Vec3(-0.1, 0, 1), Vec3::UnitX(), Vec3::UnitY(), 0.12, 6, {240, 200, 90}));
  Polygon board = regular_polygon(Vec3(0.15, 0.02, 1.1), Vec3(0.8, 0, 0.6), Vec3::UnitY(), 0.1, 4,
                                  {250, 250, 250});
  board.texture.kind = Texture::Kind::kChecker;
  board.texture.u_axis = Vec3(0.8, 0, 0.6);
  board.texture.square_m = 0.03;
  scene.polygons.push_back(board);
  return scene;
}

TEST(RenderNoise, FlatRegionHasTheStatedDeviationAndTheSeedDecides) {
  const CameraModel camera = test_camera(160, 120, 150);
  ImagingOptions options = exact_options(1);
  options.noise_sigma = 2.0;
  options.quantize = true;  // as the evaluation renders: adds 1/12 grey level^2
  options.seed = 11;
  const RenderResult a = render(flat_scene(128), camera, Isometry3::Identity(), options);
  const double mean = image_mean(a.image);
  double var = 0;
  for (float v : a.image.data) var += (v - mean) * (v - mean);
  const double sd = std::sqrt(var / static_cast<double>(a.image.data.size()));
  EXPECT_NEAR(mean, 128, 0.05);
  EXPECT_NEAR(sd, 2.0, 0.2);
  const RenderResult same = render(flat_scene(128), camera, Isometry3::Identity(), options);
  EXPECT_EQ(a.image.data, same.image.data);
  options.seed = 12;
  const RenderResult other = render(flat_scene(128), camera, Isometry3::Identity(), options);
  int differ = 0;
  for (std::size_t i = 0; i < a.image.data.size(); ++i)
    differ += a.image.data[i] != other.image.data[i];
  EXPECT_GT(differ, static_cast<int>(a.image.data.size() / 2));
}

TEST(RenderThreads, TheImageDoesNotDependOnTheThreadCount) {
  const CameraModel camera = test_camera(96, 72, 90, barrel());
  ImagingOptions options;  // the defaults: blur, noise, vignetting, quantisation
  options.threads = 1;
  const RenderResult one = render(busy_scene(), camera, Isometry3::Identity(), options);
  options.threads = 3;
  const RenderResult three = render(busy_scene(), camera, Isometry3::Identity(), options);
  EXPECT_EQ(one.image.data, three.image.data);
  ASSERT_EQ(one.depth.data.size(), three.depth.data.size());
  for (std::size_t i = 0; i < one.depth.data.size(); ++i)
    ASSERT_TRUE(one.depth.data[i] == three.depth.data[i] ||
                (std::isnan(one.depth.data[i]) && std::isnan(three.depth.data[i])));
}

TEST(RenderBlur, BlurKeepsTheMeanAndSoftensEdges) {
  const CameraModel camera = test_camera(120, 90, 110);
  ImagingOptions options = exact_options(4);
  const RenderResult sharp = render(busy_scene(), camera, Isometry3::Identity(), options);
  options.blur_sigma_px = 1.5;
  const RenderResult blurred = render(busy_scene(), camera, Isometry3::Identity(), options);
  EXPECT_NEAR(image_mean(blurred.image), image_mean(sharp.image), 1e-4 * image_mean(sharp.image));
  // The steepest step between neighbours drops well below the sharp image's.
  const auto max_step = [](const depth::Image& im) {
    double m = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 1; x < im.width; ++x)
        m = std::max<double>(m, std::abs(im.at(x, y, 1) - im.at(x - 1, y, 1)));
    return m;
  };
  EXPECT_GT(max_step(sharp.image), 150);
  EXPECT_LT(max_step(blurred.image), 0.5 * max_step(sharp.image));
}

TEST(RenderVignetting, CornersDarkenByTheStatedFraction) {
  CameraModel camera = test_camera(101, 81, 100);
  camera.cx = 50;  // on a pixel centre: that pixel keeps its value
  camera.cy = 40;
  ImagingOptions options = exact_options(1);
  options.vignetting = 0.3;
  const RenderResult r = render(flat_scene(200), camera, Isometry3::Identity(), options);
  for (const auto& [u, v] : {std::pair{0, 0}, {100, 0}, {0, 80}, {100, 80}})
    EXPECT_NEAR(r.image.at(u, v, 0), 200 * (1 - 0.3), 1e-3) << u << "," << v;
  EXPECT_NEAR(r.image.at(50, 40, 2), 200, 1e-4);
  const double r2 = 25.0 * 25 + 20.0 * 20, r2_corner = 50.0 * 50 + 40.0 * 40;
  EXPECT_NEAR(r.image.at(75, 60, 1), 200 * (1 - 0.3 * r2 / r2_corner), 1e-3);
}

TEST(RenderTexture, NoiseTextureStaysBetweenItsColoursAndVaries) {
  const CameraModel camera = test_camera(80, 60, 70);
  RenderScene scene;
  Polygon wall = regular_polygon(Vec3(0, 0, 2), Vec3::UnitX(), Vec3::UnitY(), 5, 4, {40, 60, 80});
  wall.texture.kind = Texture::Kind::kNoise;
  wall.texture.colour_b = {200, 180, 160};
  wall.texture.square_m = 0.1;
  scene.polygons = {wall};
  const RenderResult r = render(scene, camera, Isometry3::Identity(), exact_options(2));
  float lo = 1e9f, hi = -1e9f;
  for (int y = 0; y < r.image.height; ++y)
    for (int x = 0; x < r.image.width; ++x) {
      const float g = r.image.at(x, y, 0);
      lo = std::min(lo, g);
      hi = std::max(hi, g);
      ASSERT_GE(r.image.at(x, y, 2), 80 - 1e-3);
      ASSERT_LE(r.image.at(x, y, 2), 160 + 1e-3);
    }
  EXPECT_GE(lo, 40 - 1e-3);
  EXPECT_LE(hi, 200 + 1e-3);
  EXPECT_GT(hi - lo, 60);  // it is a texture, not a flat grey
}

/// The message of the std::invalid_argument `f` throws ("" when it throws none).
template <class F>
std::string invalid_message(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(RenderValidation, InvalidInputsThrowNamingTheField) {
  EXPECT_EQ(ImagingOptions().validate(), "");
  const CameraModel camera = test_camera(32, 24, 30);
  const auto bad_option = [&](auto change) {
    ImagingOptions o;
    change(o);
    return invalid_message([&] { render(RenderScene(), camera, Isometry3::Identity(), o); });
  };
  EXPECT_NE(
      bad_option([](ImagingOptions& o) { o.supersample = 0; }).find("ImagingOptions.supersample"),
      std::string::npos);
  EXPECT_NE(
      bad_option([](ImagingOptions& o) { o.supersample = 17; }).find("ImagingOptions.supersample"),
      std::string::npos);
  EXPECT_NE(bad_option([](ImagingOptions& o) {
              o.blur_sigma_px = -1;
            }).find("ImagingOptions.blur_sigma_px"),
            std::string::npos);
  EXPECT_NE(bad_option([](ImagingOptions& o) {
              o.blur_sigma_px = NAN;
            }).find("ImagingOptions.blur_sigma_px"),
            std::string::npos);
  EXPECT_NE(bad_option([](ImagingOptions& o) {
              o.noise_sigma = -0.1;
            }).find("ImagingOptions.noise_sigma"),
            std::string::npos);
  EXPECT_NE(
      bad_option([](ImagingOptions& o) { o.vignetting = 0.95; }).find("ImagingOptions.vignetting"),
      std::string::npos);
  EXPECT_NE(
      bad_option([](ImagingOptions& o) { o.vignetting = -0.01; }).find("ImagingOptions.vignetting"),
      std::string::npos);

  CameraModel no_focal = camera;
  no_focal.fx = 0;
  EXPECT_NE(invalid_message([&] {
              render(RenderScene(), no_focal, Isometry3::Identity(), ImagingOptions());
            }).find("CameraModel.fx"),
            std::string::npos);

  const auto bad_polygon = [&](const Polygon& p) {
    RenderScene scene;
    scene.polygons = {
        regular_polygon(Vec3(0, 0, 1), Vec3::UnitX(), Vec3::UnitY(), 0.1, 3, {1, 1, 1}), p};
    return invalid_message([&] { render(scene, camera, Isometry3::Identity(), ImagingOptions()); });
  };
  Polygon two;
  two.vertices = {Vec3(0, 0, 1), Vec3(1, 0, 1)};
  EXPECT_NE(bad_polygon(two).find("RenderScene.polygons[1] has 2 vertices"), std::string::npos);
  Polygon bent = regular_polygon(Vec3(0, 0, 1), Vec3::UnitX(), Vec3::UnitY(), 0.1, 4, {1, 1, 1});
  bent.vertices[2].z() += 1e-5;  // 10 um off: more than the 1 um allowed
  EXPECT_NE(bad_polygon(bent).find("polygons[1] is not planar"), std::string::npos);
  Polygon slightly =
      regular_polygon(Vec3(0, 0, 1), Vec3::UnitX(), Vec3::UnitY(), 0.1, 4, {1, 1, 1});
  slightly.vertices[2].z() += 5e-7;  // within 1e-6 m: accepted
  EXPECT_EQ(bad_polygon(slightly), "");
  Polygon dart;
  dart.vertices = {Vec3(0, 0, 1), Vec3(0.2, 0.1, 1), Vec3(0.05, 0.05, 1), Vec3(0.1, 0.2, 1)};
  EXPECT_NE(bad_polygon(dart).find("polygons[1] is not convex"), std::string::npos);
  Polygon checker = regular_polygon(Vec3(0, 0, 1), Vec3::UnitX(), Vec3::UnitY(), 0.1, 4, {1, 1, 1});
  checker.texture.kind = Texture::Kind::kChecker;
  checker.texture.square_m = 0;
  EXPECT_NE(bad_polygon(checker).find("polygons[1].texture.square_m"), std::string::npos);

  ImagingOptions o;
  const SampleRays rays = make_sample_rays(camera, o);
  o.supersample = 2;
  EXPECT_NE(invalid_message([&] {
              render(RenderScene(), camera, Isometry3::Identity(), o, rays);
            }).find("SampleRays"),
            std::string::npos);
}

}  // namespace
}  // namespace chronoscan::camera
