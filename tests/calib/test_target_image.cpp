// locate_target_in_image (thesis sec. 4.2.4) on images of the camera simulator: the 8
// corners against the ground truth (camera::project_rectified of the model corners) over
// seeded random poses, with and without seeds; each failure; the options' validation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "chronoscan/calib/target_image.hpp"
#include "chronoscan/camera/render.hpp"

namespace cc = chronoscan::calib;
namespace cam = chronoscan::camera;
using cc::Isometry3;
using cc::Vec2;
using cc::Vec3;

namespace {

constexpr double kDeg = M_PI / 180;

cam::CameraModel test_camera() {
  cam::CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

/// The target turned away from facing the camera by yaw (about its y), pitch (about its x)
/// and rolled about its own z, its centre at `centre_m` in the camera frame.
Isometry3 target_pose(const Vec3& centre_m, double yaw_deg, double pitch_deg, double roll_deg) {
  const Eigen::Matrix3d facing = Eigen::Vector3d(1, -1, -1).asDiagonal();
  Isometry3 T_camera_target = Isometry3::Identity();
  T_camera_target.linear() = facing * (Eigen::AngleAxisd(yaw_deg * kDeg, Vec3::UnitY()) *
                                       Eigen::AngleAxisd(pitch_deg * kDeg, Vec3::UnitX()) *
                                       Eigen::AngleAxisd(roll_deg * kDeg, Vec3::UnitZ()))
                                          .toRotationMatrix();
  T_camera_target.translation() = centre_m;
  return T_camera_target;
}

cam::Polygon solid(const std::array<Vec3, 4>& quad, const cc::Rgb& rgb) {
  cam::Polygon p;
  p.vertices.assign(quad.begin(), quad.end());
  p.texture.colour_a = {float(rgb[0]), float(rgb[1]), float(rgb[2])};
  return p;
}

/// A textured wall 0.6 m behind the board (world frame = target frame).
cam::Polygon wall() {
  cam::Polygon p;
  p.vertices = {Vec3(-8, 8, -0.6), Vec3(8, 8, -0.6), Vec3(8, -8, -0.6), Vec3(-8, -8, -0.6)};
  p.texture.kind = cam::Texture::Kind::kNoise;
  p.texture.colour_a = {150, 140, 120};
  p.texture.colour_b = {60, 65, 70};
  p.texture.square_m = 0.03;
  p.texture.seed = 7;
  return p;
}

/// The target of `model` (its faces in the model colours) in front of the wall.
cam::RenderScene target_scene(const cc::TargetModel& model) {
  cam::RenderScene scene;
  const auto faces = cc::target_faces(model);
  for (int i = 0; i < cc::kTargetPlanes; ++i) {
    const auto plane = static_cast<cc::TargetPlane>(i);
    const cc::Rgb rgb = plane == cc::TargetPlane::kFront  ? model.front_rgb
                        : plane == cc::TargetPlane::kBack ? model.back_rgb
                                                          : model.side_rgb;
    scene.polygons.push_back(solid(faces[i], rgb));
  }
  scene.polygons.push_back(wall());
  return scene;
}

cam::ImagingOptions imaging(std::uint64_t seed) {
  cam::ImagingOptions o;
  o.supersample = 4;
  o.blur_sigma_px = 1.0;
  o.noise_sigma = 2.0;
  o.distort = false;
  o.seed = seed;
  return o;
}

struct Shot {
  chronoscan::depth::Image image;
  std::array<Vec2, cc::kTargetCorners> truth_px{};
  cc::RegionSeeds seeds;  ///< the front's centre and a point of the board's ring
  bool in_view = true;    ///< every corner 12 px inside the image
};

Shot shoot(const cc::TargetModel& model, const cam::RenderScene& scene, const Isometry3& T,
           std::uint64_t seed) {
  const cam::CameraModel camera = test_camera();
  Shot shot;
  const auto corners = cc::target_corners(model);
  for (int i = 0; i < cc::kTargetCorners; ++i) {
    const auto p = cam::project_rectified(camera, T * corners[i]);
    shot.truth_px[i] = p.value_or(Vec2(-1e9, -1e9));
    shot.in_view = shot.in_view && p && p->x() > 12 && p->y() > 12 && p->x() < camera.width - 13 &&
                   p->y() < camera.height - 13;
  }
  const Vec3 ring(-0.25 * (model.base_width_m + model.board_width_m), 0, 0);
  shot.seeds.front = cam::project_rectified(camera, T * Vec3(0, 0, model.depth_m)).value();
  shot.seeds.back = cam::project_rectified(camera, T * ring).value();
  shot.image = cam::render(scene, camera, T, imaging(seed)).image;
  return shot;
}

/// A random pose of the accuracy study: 2-4 m, yaw and pitch within +-30 deg, roll within
/// +-10 deg, the centre off the optical axis, every corner in view.
Isometry3 random_pose(const cc::TargetModel& model, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), dist(2, 4);
  for (;;) {
    const double z = dist(rng);
    const Isometry3 T = target_pose(Vec3(0.15 * z * u(rng), 0.1 * z * u(rng), z), 30 * u(rng),
                                    30 * u(rng), 10 * u(rng));
    // Every side seen at >= 5 deg from its plane (a side beyond the target's slope hides).
    const Vec3 camera_in_target = T.inverse().translation();
    bool in_view = true;
    for (const cc::ModelPlane& side : cc::target_planes(model)) {
      const Vec3 to_camera = (camera_in_target - side.point).normalized();
      in_view = in_view && side.normal.dot(to_camera) > std::sin(5 * kDeg);
    }
    for (const Vec3& c : cc::target_corners(model)) {
      const auto p = cam::project_rectified(test_camera(), T * c);
      in_view = in_view && p && p->x() > 15 && p->y() > 15 && p->x() < 624 && p->y() < 464;
    }
    if (in_view) return T;
  }
}

struct ErrorStats {
  double sum_sq = 0, max = 0;
  Vec2 sum{0, 0};
  int n = 0;
  void add(const Vec2& e) {
    sum_sq += e.squaredNorm();
    max = std::max(max, e.norm());
    sum += e;
    ++n;
  }
  double rms() const { return std::sqrt(sum_sq / n); }
  Vec2 mean() const { return sum / n; }
};

/// Locates the target in `poses` random shots, with and without the seeds, and collects the
/// corner errors of each.
std::array<ErrorStats, 2> accuracy(std::uint64_t seed, int poses) {
  const cc::TargetModel model;
  const cam::RenderScene scene = target_scene(model);
  std::mt19937_64 rng(seed);
  std::array<ErrorStats, 2> stats;
  for (int k = 0; k < poses; ++k) {
    const Shot shot = shoot(model, scene, random_pose(model, rng), seed * 1000 + k);
    for (int seeded = 0; seeded < 2; ++seeded) {
      SCOPED_TRACE("seed " + std::to_string(seed) + ", pose " + std::to_string(k) +
                   (seeded ? ", with seeds" : ", without seeds"));
      const cc::TargetImageResult r = cc::locate_target_in_image(
          shot.image, model, seeded ? std::optional(shot.seeds) : std::nullopt, {});
      EXPECT_TRUE(r.ok) << r.message;
      if (!r.ok) continue;
      EXPECT_GT(r.front_region_px, 500u);
      EXPECT_GT(r.back_region_px, r.front_region_px);
      for (int i = 0; i < cc::kTargetCorners; ++i) {
        stats[seeded].add(r.corners_px[i] - shot.truth_px[i]);
        EXPECT_LT(r.line_rms_px[i], 0.3) << "corner " << i;
      }
    }
  }
  return stats;
}

// Measured over 100 such poses (seed 31): RMS 0.039 px, max 0.38 px, mean (-0.000, -0.000) px.
TEST(TargetImage, CornersOfSeededRandomPosesWithAndWithoutSeeds) {
  for (const ErrorStats& s : accuracy(11, 3)) {
    ASSERT_EQ(s.n, 3 * cc::kTargetCorners);
    EXPECT_LT(s.rms(), 0.3);
    EXPECT_LT(s.max, 1.0);
    EXPECT_LT(s.mean().norm(), 0.1) << s.mean().transpose();
  }
}

// Rolled by up to 30 deg either way, the corners keep the model order (TL, TR, BR, BL as seen
// from the front), base corner i behind front corner i.
TEST(TargetImage, ModelOrderUnderRoll) {
  const cc::TargetModel model;
  const cam::RenderScene scene = target_scene(model);
  for (double roll : {-30.0, 30.0}) {
    SCOPED_TRACE("roll " + std::to_string(roll));
    const Shot shot = shoot(model, scene, target_pose(Vec3(0, 0, 2.5), 10, -8, roll), 5);
    const cc::TargetImageResult r = cc::locate_target_in_image(shot.image, model, {}, {});
    ASSERT_TRUE(r.ok) << r.message;
    for (int i = 0; i < cc::kTargetCorners; ++i)
      EXPECT_LT((r.corners_px[i] - shot.truth_px[i]).norm(), 1.0) << "corner " << i;
  }
}

// A bigger red rectangle on the wall, with no blue board around it, is not the target.
TEST(TargetImage, DefaultDetectorIgnoresAFrontColouredDistractor) {
  const cc::TargetModel model;
  cam::RenderScene scene = target_scene(model);
  scene.polygons.insert(scene.polygons.begin(), solid({Vec3(0.7, 0.7, -0.5), Vec3(1.4, 0.7, -0.5),
                                                       Vec3(1.4, 0.2, -0.5), Vec3(0.7, 0.2, -0.5)},
                                                      model.front_rgb));
  const Shot shot = shoot(model, scene, target_pose(Vec3(-0.3, 0, 2.4), 0, 0, 0), 3);
  const cc::TargetImageResult r = cc::locate_target_in_image(shot.image, model, {}, {});
  ASSERT_TRUE(r.ok) << r.message;
  for (int i = 0; i < cc::kTargetCorners; ++i)
    EXPECT_LT((r.corners_px[i] - shot.truth_px[i]).norm(), 0.5) << "corner " << i;
}

cc::TargetImageResult locate_in(const cam::RenderScene& scene, const Isometry3& T,
                                const std::optional<cc::RegionSeeds>& seeds = std::nullopt) {
  const cc::TargetModel model;
  const Shot shot = shoot(model, scene, T, 9);
  return cc::locate_target_in_image(shot.image, model, seeds, {});
}

void expect_failure(const cc::TargetImageResult& r, const std::string& part) {
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find(part), std::string::npos) << r.message;
}

TEST(TargetImage, FailsWithoutTheFrontColour) {
  cc::TargetModel painted;
  painted.front_rgb = painted.side_rgb;
  expect_failure(locate_in(target_scene(painted), target_pose(Vec3(0, 0, 3), 0, 0, 0)),
                 "no region of the front colour (220,30,30)");
}

TEST(TargetImage, FailsWithoutTheBackColourAroundTheFront) {
  cc::TargetModel painted;
  painted.back_rgb = {120, 120, 120};
  expect_failure(locate_in(target_scene(painted), target_pose(Vec3(0, 0, 3), 0, 0, 0)),
                 "no region of the back colour (30,60,220) around the front region");
}

TEST(TargetImage, FailsForATargetSeenEdgeOn) {
  const cam::RenderScene scene = target_scene({});
  expect_failure(locate_in(scene, target_pose(Vec3(0, 0, 3), 82, 0, 0)), "edge-on");
  expect_failure(locate_in(scene, target_pose(Vec3(0, 0, 4), 0, 84, 0)), "edge-on");
}

// A disc on the base instead of a rectangle.
TEST(TargetImage, FailsForAFrontRegionThatIsNoQuadrilateral) {
  const cc::TargetModel model;
  cam::RenderScene scene = target_scene(model);
  cam::Polygon disc;
  for (int i = 0; i < 48; ++i)
    disc.vertices.push_back(Vec3(0.25 * std::cos(i * M_PI / 24), 0.25 * std::sin(i * M_PI / 24),
                                 model.depth_m + 0.001));
  disc.texture.colour_a = {220, 30, 30};
  scene.polygons.erase(scene.polygons.begin());  // the front rectangle
  scene.polygons.insert(scene.polygons.begin(), disc);
  expect_failure(locate_in(scene, target_pose(Vec3(0, 0, 2.5), 0, 0, 0)),
                 "the front region is not a quadrilateral");
}

TEST(TargetImage, FailsWhenCornersAreOutsideTheImage) {
  const cam::RenderScene scene = target_scene({});
  // The front rectangle cut by the image border; the base cut, the front still inside.
  expect_failure(locate_in(scene, target_pose(Vec3(1.25, 0, 2.5), 0, 0, 0)),
                 "the front region touches the image border: corners are outside the image");
  expect_failure(locate_in(scene, target_pose(Vec3(1.16, 0, 2.5), 0, 0, 0)),
                 "open at the image border: corners are outside the image");
}

TEST(TargetImage, FailsForSeedsOffTheRegions) {
  const cc::TargetModel model;
  const cam::RenderScene scene = target_scene(model);
  const Isometry3 T = target_pose(Vec3(0, 0, 3), 5, 5, 0);
  const Shot shot = shoot(model, scene, T, 4);
  cc::RegionSeeds swapped{shot.seeds.back, shot.seeds.front};
  expect_failure(cc::locate_target_in_image(shot.image, model, swapped, {}),
                 "no region of the front colour (220,30,30) at the front seed");
  cc::RegionSeeds bad_back{shot.seeds.front, shot.seeds.front};
  expect_failure(cc::locate_target_in_image(shot.image, model, bad_back, {}),
                 "no region of the back colour (30,60,220) at the back seed");
  cc::RegionSeeds outside{Vec2(700, 10), shot.seeds.back};
  expect_failure(cc::locate_target_in_image(shot.image, model, outside, {}),
                 "front seed (700.0, 10.0) is outside the image");
  // Seeds a few pixels off still work.
  cc::RegionSeeds rough{shot.seeds.front + Vec2(6, -4), shot.seeds.back + Vec2(-5, 5)};
  EXPECT_TRUE(cc::locate_target_in_image(shot.image, model, rough, {}).ok);
}

TEST(TargetImage, InvalidOptionsThrowNamingTheField) {
  const chronoscan::depth::Image image(64, 48, 3, 100.0f);
  const cc::TargetModel model;
  struct Case {
    const char* field;
    void (*set)(cc::TargetImageOptions&);
  };
  const Case cases[] = {
      {"colour_tolerance", [](cc::TargetImageOptions& o) { o.colour_tolerance = 0; }},
      {"colour_tolerance", [](cc::TargetImageOptions& o) { o.colour_tolerance = NAN; }},
      {"edge_band_px", [](cc::TargetImageOptions& o) { o.edge_band_px = 0.5; }},
      {"edge_band_px", [](cc::TargetImageOptions& o) { o.edge_band_px = INFINITY; }},
      {"min_region_px", [](cc::TargetImageOptions& o) { o.min_region_px = 0; }},
      {"edge_samples", [](cc::TargetImageOptions& o) { o.edge_samples = 3; }},
  };
  for (const Case& c : cases) {
    cc::TargetImageOptions o;
    c.set(o);
    EXPECT_NE(o.validate().find(std::string("TargetImageOptions.") + c.field), std::string::npos)
        << o.validate();
    try {
      cc::locate_target_in_image(image, model, std::nullopt, o);
      ADD_FAILURE() << c.field << ": no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(cc::TargetImageOptions{}.validate(), "");
  // A grey image, an invalid model.
  EXPECT_THROW(cc::locate_target_in_image(chronoscan::depth::Image(64, 48, 1), model, {}, {}),
               std::invalid_argument);
  cc::TargetModel bad;
  bad.front_width_m = 2;
  EXPECT_THROW(cc::locate_target_in_image(image, bad, {}, {}), std::invalid_argument);
}

// A blank image: no front colour, the sizes of the regions are zero.
TEST(TargetImage, BlankImage) {
  const chronoscan::depth::Image image(64, 48, 3, 100.0f);
  const cc::TargetImageResult r = cc::locate_target_in_image(image, {}, {}, {});
  expect_failure(r, "no region of the front colour");
  EXPECT_EQ(r.front_region_px, 0u);
}

}  // namespace
