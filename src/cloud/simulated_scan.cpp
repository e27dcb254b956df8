#include "chronoscan/cloud/simulated_scan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace chronoscan::cloud {

namespace {

struct Camera {
  Vec3 eye, f, r, u;
  double scale = 1;  // pixels per unit of tangent
  int res = 0;
  bool project(const Vec3& p, double* px, double* py, double* z) const {
    const Vec3 d = p - eye;
    *z = d.dot(f);
    if (!(*z > 0)) return false;
    *px = 0.5 * res + scale * d.dot(r) / *z;
    *py = 0.5 * res + scale * d.dot(u) / *z;
    return true;
  }
};

// Depth of the nearest surface per pixel (perspective-correct: 1/z is affine on screen).
std::vector<double> depth_buffer(const TriangleMesh& mesh, const Camera& cam) {
  const std::size_t n = static_cast<std::size_t>(cam.res) * cam.res;
  std::vector<double> inv_z(n, 0.0);  // 0 = nothing (infinitely far)
  for (const auto& t : mesh.triangles) {
    double px[3], py[3], z[3];
    bool ok = true;
    for (int i = 0; i < 3; ++i) ok = ok && cam.project(mesh.vertices[t[i]], &px[i], &py[i], &z[i]);
    if (!ok) continue;
    const double area = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
    if (std::fabs(area) < 1e-18) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({px[0], px[1], px[2]}))));
    const int x1 =
        std::min(cam.res - 1, static_cast<int>(std::ceil(std::max({px[0], px[1], px[2]}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({py[0], py[1], py[2]}))));
    const int y1 =
        std::min(cam.res - 1, static_cast<int>(std::ceil(std::max({py[0], py[1], py[2]}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double sx = x + 0.5, sy = y + 0.5;
        const double w0 = ((px[1] - sx) * (py[2] - sy) - (px[2] - sx) * (py[1] - sy)) / area;
        const double w1 = ((px[2] - sx) * (py[0] - sy) - (px[0] - sx) * (py[2] - sy)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double iz = w0 / z[0] + w1 / z[1] + w2 / z[2];
        auto& cell = inv_z[static_cast<std::size_t>(y) * cam.res + x];
        cell = std::max(cell, iz);
      }
    }
  }
  return inv_z;
}

}  // namespace

std::vector<Vec3> axis_viewpoints(const TriangleMesh& mesh, double distance) {
  const BoundingBox b = bounding_box(mesh.vertices);
  if (b.empty()) throw std::invalid_argument("axis_viewpoints: empty mesh");
  const Vec3 c = 0.5 * (b.min + b.max);
  const double d = distance * b.diagonal();
  std::vector<Vec3> v;
  for (int axis = 0; axis < 3; ++axis) {
    for (double s : {1.0, -1.0}) {
      Vec3 p = c;
      p[axis] += s * d;
      v.push_back(p);
    }
  }
  return v;
}

SimulatedScan simulate_vertex_scan(const TriangleMesh& mesh, const std::vector<Vec3>& viewpoints,
                                   const ScanSimulationOptions& o) {
  if (auto m = mesh.validate(); !m.empty()) throw std::invalid_argument("simulate: " + m);
  if (viewpoints.empty()) throw std::invalid_argument("simulate: no viewpoints");
  if (!(o.noise_sigma >= 0) || o.depth_resolution < 16)
    throw std::invalid_argument("simulate: bad options");
  const BoundingBox box = bounding_box(mesh.vertices);
  const Vec3 centre = 0.5 * (box.min + box.max);
  const double tol = o.depth_tolerance > 0 ? o.depth_tolerance : 0.005 * box.diagonal();
  const std::vector<Vec3> normals = compute_vertex_normals(mesh);
  const std::size_t n = mesh.vertices.size();
  std::vector<int> best(n, -1);
  std::vector<double> best_cos(n, 0.0);
  for (std::size_t vi = 0; vi < viewpoints.size(); ++vi) {
    Camera cam;
    cam.eye = viewpoints[vi];
    cam.f = (centre - cam.eye).normalized();
    const Vec3 helper = std::fabs(cam.f.z()) < 0.9 ? Vec3(0, 0, 1) : Vec3(1, 0, 0);
    cam.r = cam.f.cross(helper).normalized();
    cam.u = cam.r.cross(cam.f);
    cam.res = o.depth_resolution;
    double extent = 1e-12;
    for (const auto& p : mesh.vertices) {
      const Vec3 d = p - cam.eye;
      const double z = d.dot(cam.f);
      if (z > 0)
        extent = std::max({extent, std::fabs(d.dot(cam.r) / z), std::fabs(d.dot(cam.u) / z)});
    }
    cam.scale = 0.48 * cam.res / extent;
    const auto inv_z = depth_buffer(mesh, cam);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 to_eye = cam.eye - mesh.vertices[i];
      const double c = normals[i].dot(to_eye.normalized());
      if (!(c > 0)) continue;  // back-facing
      double px, py, z;
      if (!cam.project(mesh.vertices[i], &px, &py, &z)) continue;
      const int x = static_cast<int>(px), y = static_cast<int>(py);
      if (x < 0 || y < 0 || x >= cam.res || y >= cam.res) continue;
      const double front = inv_z[static_cast<std::size_t>(y) * cam.res + x];
      if (front > 0 && z > 1.0 / front + tol) continue;  // occluded
      if (c > best_cos[i]) {
        best_cos[i] = c;
        best[i] = static_cast<int>(vi);
      }
    }
  }
  SimulatedScan s;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (best[i] < 0 || normals[i].squaredNorm() == 0) {
      ++s.unseen;
      continue;
    }
    const Vec3 e(g(rng), g(rng), g(rng));
    s.cloud.points.push_back(mesh.vertices[i] + o.noise_sigma * e);
    s.cloud.viewpoints.push_back(viewpoints[static_cast<std::size_t>(best[i])]);
    s.true_points.push_back(mesh.vertices[i]);
    s.true_normals.push_back(normals[i]);
    s.view.push_back(best[i]);
  }
  return s;
}

}  // namespace chronoscan::cloud
