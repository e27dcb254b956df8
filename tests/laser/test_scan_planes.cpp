// Planes from the lines of successive scans (thesis sec. 4.1.1, fig. 4.3): every wall of the
// simulated room in every half nod; synthetic line sets (the nodding fan on a side wall,
// parallel lines on a front wall, a corner, non-planar sets, one scan's fan plane) clustered
// right; and a seeded property test over random plane orientations.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "chronoscan/laser/moving_capture.hpp"
#include "chronoscan/laser/scan_planes.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kDeg = M_PI / 180;

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

/// A plane n.p = d with n towards the origin (d <= 0), as planes_from_lines reports them.
struct TruePlane {
  std::string name;
  Vec3 n;
  double d;
};

std::vector<TruePlane> room_walls() {
  const double lean = 3 * kDeg;
  return {{"floor", Vec3(0, 0, 1), 0},
          {"ceiling", Vec3(0, 0, -1), -3.2},
          {"front", -Vec3(0, std::cos(lean), -std::sin(lean)), -3 * std::cos(lean)},
          {"right", Vec3(-1, 0, 0), -3.5},
          {"left", Vec3(1, 0, 0), -3.5}};
}

/// Faces of the room's boxes, oriented towards the origin.
std::vector<TruePlane> box_faces(const Scene& s) {
  std::vector<TruePlane> out;
  for (const Box& b : s.boxes) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw_deg * kDeg, Vec3::UnitZ()).toRotationMatrix();
    for (int a = 0; a < 3; ++a)
      for (double sg : {-1.0, 1.0}) {
        Vec3 n = sg * R.col(a);
        double d = n.dot(b.center) + b.half_size(a);
        if (d > 0) n = -n, d = -d;
        out.push_back({"box face", n, d});
      }
  }
  return out;
}

TEST(ScanPlanes, EveryRoomWallInEveryHalfNod) {
  SimulationOptions o;
  o.scene = builtin_scene("room");
  o.seconds = 4;
  o.seed = 31;
  SCOPED_TRACE("seed 31 room");
  const SimulatedCapture cap = simulate_capture(o);
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  ASSERT_GE(in.subclouds.size(), 5u);
  Trajectory still;
  still.times_s = {0};
  still.T_world_vehicle = {Isometry3::Identity()};
  std::vector<TruePlane> known = room_walls();
  for (const TruePlane& f : box_faces(o.scene)) known.push_back(f);
  std::vector<Vec3> pts;
  std::vector<std::size_t> slice_of;
  for (std::size_t k = 0; k < in.subclouds.size(); ++k) {
    SCOPED_TRACE("sub-cloud " + std::to_string(k));
    const SubCloud& sub = in.subclouds[k];
    // The capture's partial first and last half nods need not sweep the whole room.
    if (sub.t_end_s - sub.t_begin_s < 0.45 * o.nodder.period_s) continue;
    subcloud_points(in, sub, still, sub.t_mid_s, pts, &slice_of);
    const std::vector<Line3> lines = subcloud_lines(in, sub, pts, slice_of, {});
    ASSERT_GT(lines.size(), 3 * (sub.end_slice - sub.first_slice));
    for (const Line3& l : lines) {
      ASSERT_NEAR(l.direction.norm(), 1, 1e-9);
      for (std::size_t p : l.points) ASSERT_EQ(slice_of[p], l.slice);
      EXPECT_LT(l.rms_m, 0.05);
    }
    const std::vector<ScanPlane> planes = planes_from_lines(lines, pts, {});
    for (const TruePlane& w : room_walls()) {
      SCOPED_TRACE(w.name);
      const ScanPlane* best = nullptr;
      for (const ScanPlane& p : planes)
        if (!best || p.points > best->points)
          if (angle_deg(p.normal, w.n) < 5 && std::abs(p.offset_m - w.d) < 0.2) best = &p;
      ASSERT_NE(best, nullptr);
      // The ceiling is seen only as a 0.3 m strip above the front wall at the nod's top.
      EXPECT_LT(angle_deg(best->normal, w.n), w.name == "ceiling" ? 3.0 : 1.0);
      EXPECT_NEAR(best->offset_m, w.d, 0.2);
      EXPECT_NEAR(w.n.dot(best->centroid), w.d, 0.03);  // the plane is where the wall is
      EXPECT_LT(best->rms_m, 0.03);
      EXPECT_GT(best->area_m2, 0.5);
    }
    // Every sizeable plane is a wall or a box face.
    for (const ScanPlane& p : planes) {
      if (p.area_m2 < 0.5) continue;
      double best = 1e9;
      for (const TruePlane& w : known)
        if (angle_deg(p.normal, w.n) < 3)
          best = std::min(best, std::abs(w.n.dot(p.centroid) - w.d));
      EXPECT_LT(best, 0.05) << "plane n=" << p.normal.transpose() << " d=" << p.offset_m;
    }
  }
}

TEST(ScanPlanes, StreetFacadesFromAMovingPlatform) {
  // 0.5 m/s along the street (+y): in each sub-cloud's frame (the vehicle at t_mid, from the
  // true trajectory) the building fronts are the planes x = +-7.
  SimulationOptions o;
  o.scene = builtin_scene("street");
  o.seconds = 4;
  o.seed = 32;
  o.trajectory = straight_line_trajectory(0.5, -1, 5);
  SCOPED_TRACE("seed 32 street, 0.5 m/s");
  const SimulatedCapture cap = simulate_capture(o);
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  ASSERT_GE(in.subclouds.size(), 5u);
  std::vector<Vec3> pts;
  std::vector<std::size_t> slice_of;
  for (std::size_t k = 0; k < in.subclouds.size(); ++k) {
    SCOPED_TRACE("sub-cloud " + std::to_string(k));
    const SubCloud& sub = in.subclouds[k];
    subcloud_points(in, sub, *o.trajectory, sub.t_mid_s, pts, &slice_of);
    const std::vector<ScanPlane> planes =
        planes_from_lines(subcloud_lines(in, sub, pts, slice_of, {}), pts, {});
    for (double side : {-1.0, 1.0}) {
      const ScanPlane* best = nullptr;
      for (const ScanPlane& p : planes)
        if (std::abs(p.centroid.x() - 7 * side) < 0.2 && (!best || p.area_m2 > best->area_m2))
          best = &p;
      ASSERT_NE(best, nullptr) << "front at x = " << 7 * side;
      EXPECT_LT(angle_deg(best->normal, Vec3(-side, 0, 0)), 1.0);
      EXPECT_NEAR(best->offset_m, -7, 0.03);
      EXPECT_GT(best->area_m2, 10);
      EXPECT_LT(best->rms_m, 0.03);
    }
  }
}

TEST(SubcloudLines, RefusePointsThatAreNotTheSubClouds) {
  SimulationOptions o;
  o.scene = builtin_scene("room");
  o.seconds = 2;
  o.seed = 33;
  const SimulatedCapture cap = simulate_capture(o);
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  ASSERT_GE(in.subclouds.size(), 2u);
  Trajectory still;
  still.times_s = {0};
  still.T_world_vehicle = {Isometry3::Identity()};
  std::vector<Vec3> pts;
  std::vector<std::size_t> slice_of;
  subcloud_points(in, in.subclouds[0], still, 0, pts, &slice_of);
  EXPECT_FALSE(subcloud_lines(in, in.subclouds[0], pts, slice_of, {}).empty());
  EXPECT_THROW(subcloud_lines(in, in.subclouds[1], pts, slice_of, {}), std::invalid_argument);
  std::vector<std::size_t> short_of(slice_of.begin(), slice_of.end() - 1);
  EXPECT_THROW(subcloud_lines(in, in.subclouds[0], pts, short_of, {}), std::invalid_argument);
  LineOptions bad;
  bad.min_points = 0;
  EXPECT_THROW(subcloud_lines(in, in.subclouds[0], pts, slice_of, bad), std::invalid_argument);
}

// ---- synthetic lines ----------------------------------------------------------------------

/// Lines built from point runs, fitted by PCA here (independently of the library).
struct LineSet {
  std::vector<Vec3> points;
  std::vector<Line3> lines;
  std::vector<int> label;  // the surface each line came from

  void add(std::size_t slice, const Vec3& a, const Vec3& b, double step, double sigma,
           std::mt19937_64& rng, int surface, const Vec3& viewpoint = Vec3::Zero()) {
    std::normal_distribution<double> g(0, sigma);
    Line3 l;
    l.slice = slice;
    l.viewpoint = viewpoint;
    const int n = static_cast<int>((b - a).norm() / step) + 1;
    for (int i = 0; i < n; ++i) {
      l.points.push_back(points.size());
      points.push_back(a + (b - a) * (i / double(n - 1)) + Vec3(g(rng), g(rng), g(rng)));
    }
    Vec3 c = Vec3::Zero();
    for (std::size_t p : l.points) c += points[p];
    c /= double(n);
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (std::size_t p : l.points) S += (points[p] - c) * (points[p] - c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S / n);
    l.centroid = c;
    l.direction = es.eigenvectors().col(2);
    if (l.direction.dot(b - a) < 0) l.direction = -l.direction;
    l.start = c + (points[l.points.front()] - c).dot(l.direction) * l.direction;
    l.end = c + (points[l.points.back()] - c).dot(l.direction) * l.direction;
    l.rms_m = std::sqrt(std::max(0.0, es.eigenvalues()(0) + es.eigenvalues()(1)));
    lines.push_back(l);
    label.push_back(surface);
  }
};

/// Each plane's lines all come from one surface; returns the planes' surfaces.
std::vector<int> plane_surfaces(const std::vector<ScanPlane>& planes, const LineSet& s) {
  std::vector<int> out;
  for (const ScanPlane& p : planes) {
    EXPECT_EQ(p.lines, p.line_index.size());
    for (std::size_t li : p.line_index) EXPECT_EQ(s.label[li], s.label[p.line_index[0]]);
    out.push_back(s.label[p.line_index[0]]);
  }
  return out;
}

TEST(PlanesFromLines, FanOfLinesOnASideWallIsOnePlane) {
  std::mt19937_64 rng(5);
  LineSet s;
  // The nodding fan on the wall x = 3: lines through (3, 0, 0.6), turning with the elevation.
  for (int k = 0; k < 45; ++k) {
    const double g = (-25 + 1.55 * k) * kDeg;
    const Vec3 dir(0, std::cos(g), std::sin(g));
    s.add(static_cast<std::size_t>(k), Vec3(3, 0, 0.6) + 0.5 * dir, Vec3(3, 0, 0.6) + 7 * dir, 0.05,
          0.005, rng, 0, Vec3(0, 0, 0.6));
  }
  const std::vector<ScanPlane> planes = planes_from_lines(s.lines, s.points, {});
  ASSERT_EQ(planes.size(), 1u);
  EXPECT_EQ(planes[0].lines, 45u);
  EXPECT_EQ(planes[0].points, s.points.size());
  EXPECT_LT(angle_deg(planes[0].normal, Vec3(-1, 0, 0)), 0.3);
  EXPECT_NEAR(planes[0].offset_m, -3, 0.01);
  EXPECT_LT(planes[0].rms_m, 0.015);
}

TEST(PlanesFromLines, ParallelLinesOnAFrontWallAndTwoWallsOfACorner) {
  std::mt19937_64 rng(6);
  LineSet s;
  // Front wall y = 4 for x in [-4, 0]; a wall at 45 degrees from (0, 4) to (3, 7); each scan
  // sees both, meeting at the corner.
  for (int k = 0; k < 30; ++k) {
    const double z = 0.1 + 0.09 * k;
    s.add(static_cast<std::size_t>(k), Vec3(-4, 4, z), Vec3(-0.05, 4, z), 0.04, 0.008, rng, 0);
    s.add(static_cast<std::size_t>(k), Vec3(0.05, 4.05, z), Vec3(3, 7, z), 0.04, 0.008, rng, 1);
  }
  const std::vector<ScanPlane> planes = planes_from_lines(s.lines, s.points, {});
  ASSERT_EQ(planes.size(), 2u);
  const std::vector<int> surf = plane_surfaces(planes, s);
  EXPECT_NE(surf[0], surf[1]);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(planes[i].lines, 30u);
    const Vec3 n = surf[i] == 0 ? Vec3(0, -1, 0) : Vec3(1, -1, 0).normalized();
    EXPECT_LT(angle_deg(planes[i].normal, n), 0.5);
  }
  EXPECT_NEAR(planes[surf[0] == 0 ? 0 : 1].offset_m, -4, 0.01);
  // A uniform 4 x 2.6 m rectangle: area 12 sqrt(l1 l2).
  EXPECT_NEAR(planes[surf[0] == 0 ? 0 : 1].area_m2, 3.95 * 2.61, 0.5);
}

TEST(PlanesFromLines, NonPlanarSetsGiveNoPlane) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  LineSet jumps, cylinder, fan;
  for (int k = 0; k < 30; ++k) {
    // Parallel lines at scattered depths: those within max_slice_gap scans of each other
    // are at least 1.1 m apart.
    const double y = 5 + 1.1 * ((2 * k) % 7) + 0.05 * u(rng);
    jumps.add(static_cast<std::size_t>(k), Vec3(-2, y, 0.1 * k), Vec3(2, y, 0.1 * k), 0.05, 0.005,
              rng, k);
    // Vertical lines 30 degrees apart around a pillar of radius 1 m.
    const double a = 0.52 * k;
    cylinder.add(static_cast<std::size_t>(k), Vec3(std::cos(a), 5 + std::sin(a), 0),
                 Vec3(std::cos(a), 5 + std::sin(a), 2), 0.05, 0.003, rng, k);
  }
  // Non-collinear lines of one scan: they share its fan plane, and are no plane.
  for (int k = 0; k < 8; ++k)
    fan.add(0, Vec3(-4 + k, 3 + 0.3 * (k % 3), 0), Vec3(-3.2 + k, 3 + 0.3 * (k % 3), 0), 0.04,
            0.003, rng, k);
  EXPECT_TRUE(planes_from_lines(jumps.lines, jumps.points, {}).empty());
  EXPECT_TRUE(planes_from_lines(cylinder.lines, cylinder.points, {}).empty());
  EXPECT_TRUE(planes_from_lines(fan.lines, fan.points, {}).empty());
}

TEST(PlanesFromLines, SideBySideLinesInOneFanPlaneAreNoPlane) {
  // At a nod extreme successive scans share (nearly) one fan plane, through the sensor:
  // lines of the side walls, a front wall and a box face in front of it there all lie in
  // one plane, side by side or over each other. None is a surface.
  std::mt19937_64 rng(8);
  LineSet s;
  for (int k = 0; k < 6; ++k) {
    const double z = 0.6 + 0.002 * k;
    const Vec3 view(0, 0, 0.6 + 0.001 * k);
    const auto sk = static_cast<std::size_t>(k);
    s.add(sk, Vec3(-3.5, 0.5, z), Vec3(-3.5, 6, z), 0.05, 0.004, rng, 0, view);
    if (k % 2)  // the box hides the wall in alternate scans (each then has one partner)
      s.add(sk, Vec3(-2, 6, z), Vec3(2, 6, z), 0.05, 0.004, rng, 1, view);
    else
      s.add(sk, Vec3(-1, 5.5, z), Vec3(1, 5.5, z), 0.05, 0.004, rng, 2, view);
    s.add(sk, Vec3(3.5, 6, z), Vec3(3.5, 0.5, z), 0.05, 0.004, rng, 3, view);
  }
  EXPECT_TRUE(planes_from_lines(s.lines, s.points, {}).empty());
  // Without the fan-plane test, the box face and the wall behind it make a plane.
  PlaneOptions o;
  o.min_scan_angle_deg = 0;
  EXPECT_FALSE(planes_from_lines(s.lines, s.points, o).empty());
}

TEST(PlanesFromLines, GapsCloseAPlaneAndSmallPlanesAreDropped) {
  std::mt19937_64 rng(9);
  LineSet s;
  for (int k : {0, 1, 2, 3, 4, 5, 20, 21, 22, 23})
    s.add(static_cast<std::size_t>(k), Vec3(-2, 4, 0.1 * k), Vec3(2, 4, 0.1 * k), 0.04, 0.005, rng,
          k < 10 ? 0 : 1);
  PlaneOptions o;
  std::vector<ScanPlane> planes = planes_from_lines(s.lines, s.points, o);
  ASSERT_EQ(planes.size(), 2u);
  const std::vector<int> surf = plane_surfaces(planes, s);
  EXPECT_EQ(surf[0], 0);
  EXPECT_EQ(surf[1], 1);
  o.max_slice_gap = 20;
  EXPECT_EQ(planes_from_lines(s.lines, s.points, o).size(), 1u);
  o = {};
  o.min_lines = 5;
  EXPECT_EQ(planes_from_lines(s.lines, s.points, o).size(), 1u);
  o = {};
  o.min_area_m2 = 2;  // 12 sqrt(l1 l2): 2.4 m^2 for the first (6 lines), 1.5 for the second
  EXPECT_EQ(planes_from_lines(s.lines, s.points, o).size(), 1u);
  o = {};
  o.min_points = 10000;
  EXPECT_TRUE(planes_from_lines(s.lines, s.points, o).empty());
}

TEST(PlanesFromLines, ValidatesOptionsAndInput) {
  PlaneOptions o;
  EXPECT_EQ(o.validate(), "");
  const auto bad = [](auto edit, const std::string& field) {
    PlaneOptions p;
    edit(p);
    EXPECT_NE(p.validate().find(field), std::string::npos) << p.validate();
    EXPECT_THROW(planes_from_lines({}, {}, p), std::invalid_argument);
  };
  bad([](PlaneOptions& p) { p.distance_m = 0; }, "distance_m");
  bad([](PlaneOptions& p) { p.distance_m = NAN; }, "distance_m");
  bad([](PlaneOptions& p) { p.max_line_angle_deg = 90; }, "max_line_angle_deg");
  bad([](PlaneOptions& p) { p.max_slice_gap = 0; }, "max_slice_gap");
  bad([](PlaneOptions& p) { p.max_seed_gap_m = -1; }, "max_seed_gap_m");
  bad([](PlaneOptions& p) { p.min_scan_angle_deg = 90; }, "min_scan_angle_deg");
  bad([](PlaneOptions& p) { p.min_lines = 1; }, "min_lines");
  bad([](PlaneOptions& p) { p.min_points = 2; }, "min_points");
  bad([](PlaneOptions& p) { p.min_area_m2 = -1; }, "min_area_m2");
  std::mt19937_64 rng(1);
  LineSet s;
  s.add(3, Vec3(0, 2, 0), Vec3(1, 2, 0), 0.05, 0, rng, 0);
  s.add(2, Vec3(0, 2, 0.1), Vec3(1, 2, 0.1), 0.05, 0, rng, 0);
  EXPECT_THROW(planes_from_lines(s.lines, s.points, o), std::invalid_argument);  // slice order
  s.lines.pop_back();
  s.lines[0].points.push_back(s.points.size());
  EXPECT_THROW(planes_from_lines(s.lines, s.points, o), std::invalid_argument);  // index
}

/// A nodding fan (elevations -26..44 degrees, through the origin, about x) over a 6 x 6 m
/// patch of the plane n.p = d.
LineSet fan_over_plane(const Vec3& n, double d, std::mt19937_64& rng) {
  LineSet s;
  const Vec3 c0 = d * n;
  const Vec3 u = n.unitOrthogonal(), v = n.cross(u);
  std::size_t slice = 0;
  for (double g = -26; g <= 44; g += 1.55, ++slice) {
    const Vec3 fwd(0, std::cos(g * kDeg), std::sin(g * kDeg));
    const Vec3 m = Vec3::UnitX().cross(fwd);  // the fan plane's normal
    Vec3 dir = n.cross(m);
    if (dir.norm() < 0.2) continue;
    dir.normalize();
    Eigen::Matrix<double, 2, 3> A;
    A.row(0) = n.transpose();
    A.row(1) = m.transpose();
    const Vec3 p0 = A.transpose() * (A * A.transpose()).inverse() * Eigen::Vector2d(d, 0);
    double lo = 1e9, hi = -1e9;  // where the line is on the patch and in front of the fan
    for (double t = -20; t <= 20; t += 0.02) {
      const Vec3 p = p0 + t * dir;
      if (std::abs(u.dot(p - c0)) <= 3 && std::abs(v.dot(p - c0)) <= 3 && p.dot(fwd) > 0.3)
        lo = std::min(lo, t), hi = std::max(hi, t);
    }
    if (hi - lo < 0.5) continue;
    s.add(slice, p0 + lo * dir, p0 + hi * dir, 0.04, 0.006, rng, 0);
  }
  return s;
}

TEST(PlanesFromLines, PropertyRandomPlaneOrientations) {
  int tested = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> off(2, 8);
    Vec3 n = Vec3(g(rng), g(rng), g(rng)).normalized();
    if (n.y() < 0) n = -n;  // the same orientation, on the side the fan sees
    const double d = off(rng);
    const LineSet s = fan_over_plane(n, d, rng);
    if (s.lines.size() < 8) continue;  // the fan misses this patch
    ++tested;
    const std::vector<ScanPlane> planes = planes_from_lines(s.lines, s.points, {});
    ASSERT_FALSE(planes.empty()) << "n=" << n.transpose() << " lines " << s.lines.size();
    const ScanPlane* big = &planes[0];
    for (const ScanPlane& p : planes)
      if (p.lines > big->lines) big = &p;
    EXPECT_GE(big->lines, s.lines.size() * 8 / 10);
    EXPECT_LT(angle_deg(big->normal, -n), 0.5) << "n=" << n.transpose();
    EXPECT_NEAR(big->offset_m, -d, 0.02);
    for (const ScanPlane& p : planes) EXPECT_LT(angle_deg(p.normal, -n), 2);
  }
  EXPECT_GE(tested, 25);
}

}  // namespace
}  // namespace chronoscan::laser
