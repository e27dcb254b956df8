// The session simulator's scenes and sensors (simulate_internal.hpp): a floor and a textured
// wall behind the target, the target and the chessboard as laser-simulator and renderer
// geometry, one laser capture (ch. 3's simulator, points made with its true calibration) and
// one camera image per pose.
#include <algorithm>
#include <cmath>

#include "chronoscan/calib/target_scene.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "simulate_internal.hpp"

namespace chronoscan::calib::detail {

namespace {

constexpr double kSceneHalfWidthM = 15;  ///< of the floor and the wall
constexpr double kWallHeightM = 6;       ///< above the floor

camera::Texture solid(const Rgb& rgb, double shade) {
  camera::Texture t;
  for (int c = 0; c < 3; ++c)
    t.colour_a[c] = static_cast<float>(std::clamp(rgb[c] * shade, 0.0, 255.0));
  return t;
}

camera::Texture noise(camera::Colour a, camera::Colour b, const Vec3& origin, const Vec3& u,
                      const Vec3& v, double cell_m, std::uint64_t seed) {
  camera::Texture t;
  t.kind = camera::Texture::Kind::kNoise;
  t.colour_a = a;
  t.colour_b = b;
  t.origin = origin;
  t.u_axis = u;
  t.v_axis = v;
  t.square_m = cell_m;
  t.seed = seed;
  return t;
}

camera::Polygon polygon(const std::vector<Vec3>& vertices, const camera::Texture& texture) {
  return {vertices, texture};
}

/// Lambertian factor of a face under a light from above, behind the rig: 0.8 .. 1.
double shade(const Vec3& normal_world) {
  const Vec3 light = Vec3(0.3, -1.0, 0.8).normalized();
  return 0.8 + 0.2 * std::max(0.0, normal_world.normalized().dot(light));
}

}  // namespace

std::uint64_t derived_seed(std::uint64_t seed, std::uint64_t index, std::uint64_t stream) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ULL + index * 0xBF58476D1CE4E5B9ULL +
                    stream * 0x94D049BB133111EBULL + 0x2545F4914F6CDD1DULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double wall_distance_m(const SessionSpec& spec) { return spec.max_distance_m + 2.5; }

laser::Scene laser_background(const SessionSpec& spec) {
  laser::Scene s;
  s.name = "calibration session";
  s.planes.push_back({Vec3(0, 0, 1), -spec.laser_height_m});   // the floor
  s.planes.push_back({Vec3(0, 1, 0), wall_distance_m(spec)});  // the wall behind
  return s;
}

camera::RenderScene render_background(const SessionSpec& spec) {
  camera::RenderScene s;
  const double h = spec.laser_height_m, wy = wall_distance_m(spec), x = kSceneHalfWidthM;
  const std::uint64_t seed = derived_seed(spec.seed, 0, 7);
  s.polygons.push_back(
      polygon({Vec3(-x, 0.3, -h), Vec3(x, 0.3, -h), Vec3(x, wy, -h), Vec3(-x, wy, -h)},
              noise({95, 90, 85}, {150, 145, 135}, Vec3(0, 0, -h), Vec3::UnitX(), Vec3::UnitY(),
                    0.04, seed)));
  s.polygons.push_back(polygon({Vec3(-x, wy, -h), Vec3(x, wy, -h), Vec3(x, wy, kWallHeightM - h),
                                Vec3(-x, wy, kWallHeightM - h)},
                               noise({175, 170, 160}, {70, 75, 80}, Vec3(0, wy, 0), Vec3::UnitX(),
                                     Vec3::UnitZ(), 0.07, seed + 1)));
  s.background = {120, 130, 140};
  return s;
}

void add_target_to_render_scene(camera::RenderScene& scene, const TargetModel& model,
                                const Isometry3& T_world_target) {
  const auto faces = target_faces(model);
  const auto planes = target_planes(model);
  for (int f = 0; f < kTargetPlanes; ++f) {
    const auto plane = static_cast<TargetPlane>(f);
    const Rgb& rgb = plane == TargetPlane::kFront  ? model.front_rgb
                     : plane == TargetPlane::kBack ? model.back_rgb
                                                   : model.side_rgb;
    std::vector<Vec3> v;
    for (const Vec3& p : faces[f]) v.push_back(T_world_target * p);
    scene.polygons.push_back(
        polygon(v, solid(rgb, shade(T_world_target.linear() * planes[f].normal))));
  }
}

void add_board_to_render_scene(camera::RenderScene& scene, const ChessboardSpec& board,
                               const Isometry3& T_world_board) {
  const double s = board.square_m, m = board.margin_squares * s;
  const double x0 = -s, y0 = -s, x1 = board.cols * s, y1 = board.rows * s;  // the squares
  const double X0 = x0 - m, Y0 = y0 - m, X1 = x1 + m, Y1 = y1 + m;          // with margin
  auto P = [&](double x, double y) { return Vec3(T_world_board * Vec3(x, y, 0)); };
  camera::Texture checker;
  checker.kind = camera::Texture::Kind::kChecker;
  checker.colour_a = {25, 25, 25};
  checker.colour_b = {230, 230, 230};
  checker.origin = P(x0, y0);
  checker.u_axis = T_world_board.linear() * Vec3::UnitX();
  checker.v_axis = T_world_board.linear() * Vec3::UnitY();
  checker.square_m = s;
  scene.polygons.push_back(polygon({P(x0, y0), P(x1, y0), P(x1, y1), P(x0, y1)}, checker));
  const camera::Texture white = solid({230, 230, 230}, 1.0);
  scene.polygons.push_back(polygon({P(X0, Y0), P(X1, Y0), P(X1, y0), P(X0, y0)}, white));
  scene.polygons.push_back(polygon({P(X0, y1), P(X1, y1), P(X1, Y1), P(X0, Y1)}, white));
  scene.polygons.push_back(polygon({P(X0, y0), P(x0, y0), P(x0, y1), P(X0, y1)}, white));
  scene.polygons.push_back(polygon({P(x1, y0), P(X1, y0), P(X1, y1), P(x1, y1)}, white));
}

void add_board_to_laser_scene(laser::Scene& scene, const ChessboardSpec& board,
                              const Isometry3& T_world_board) {
  const auto outline = board_outline(board);  // TL, TR, BR, BL
  laser::Rectangle r;
  r.corner = T_world_board * outline[0];
  r.edge_u = T_world_board * outline[1] - r.corner;
  r.edge_v = T_world_board * outline[3] - r.corner;
  scene.rectangles.push_back(r);
}

cloud::PointCloud laser_capture(const laser::Scene& scene, const SessionSpec& spec,
                                std::uint64_t seed, std::size_t* mixed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0, 1), pm1(-1, 1);
  laser::SimulationOptions o;
  o.scene = scene;
  o.seconds = spec.laser_seconds;
  o.seed = seed;
  o.scanner.range_sigma_m = spec.range_sigma_m;
  o.T_vehicle_nodder = Isometry3::Identity();       // the laser frame is the nodder's
  o.nodder.period_s = 1.2 * (1 + 0.02 * pm1(rng));  // a free motor (laser simulate's model)
  o.nodder.phase = u01(rng);
  const laser::SimulatedCapture cap = laser::simulate_capture(o);
  if (mixed) *mixed = cap.truth.mixed_returns;
  // The calibration the simulator used: the laser is calibrated (ch. 3) before the camera.
  laser::LaserCalibration cal;
  laser::TimingCalibration t;
  t.pairing_offset_scans = cap.truth.pairing_offset_scans;
  t.first_scan_id = cap.truth.first_scan_id;
  t.offset_s = cap.truth.timing_offset_s;
  t.offset_timestamps_s = cap.truth.timing_offset_s;
  t.encoder_latency_s = cap.truth.encoder_latency_s;
  cal.timing = t;
  cal.mechanics = laser::NodderMechanics{o.nodder.gamma_min_deg, o.nodder.gamma_max_deg,
                                         o.nodder.encoder_v_min, o.nodder.encoder_v_max};
  laser::PointOptions po;
  po.per_point_ids = false;
  po.threads = 1;
  cloud::PointCloud points = laser::generate_points(cap.log, cal, po);
  cloud::PointCloud out;
  out.points = std::move(points.points);  // positions only, as a user's export
  return out;
}

depth::Image camera_image(const camera::RenderScene& scene, const SessionSpec& spec,
                          const Isometry3& T_camera_laser, std::uint64_t seed) {
  camera::ImagingOptions io;
  io.supersample = spec.supersample;
  io.blur_sigma_px = spec.blur_sigma_px;
  io.noise_sigma = spec.image_noise_sigma;
  io.vignetting = spec.vignetting;
  io.seed = seed;
  return camera::render(scene, spec.camera, T_camera_laser, io).image;
}

}  // namespace chronoscan::calib::detail
