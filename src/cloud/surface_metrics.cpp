#include "chronoscan/cloud/surface_metrics.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

namespace {

double unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double segment_distance2(const Vec3& q, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((q - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - q).squaredNorm();
}

double median(std::vector<double>& v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  const double hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m));
  return 0.5 * (lo + hi);
}

constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct Directed {
  std::vector<double> dist;
  std::vector<double> angle, angle_unsigned;  // NaN where a normal is missing
};

Directed directed(const std::vector<Vec3>& from, const std::vector<Vec3>& from_n,
                  const KdTree& to_tree, const std::vector<Vec3>& to_n, unsigned threads) {
  Directed d;
  d.dist.assign(from.size(), 0.0);
  const bool normals = !from_n.empty() && !to_n.empty();
  if (normals) {
    d.angle.assign(from.size(), 0.0);
    d.angle_unsigned.assign(from.size(), 0.0);
  }
  parallel_for(
      from.size(),
      [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          double d2 = 0;
          const std::uint32_t j = to_tree.nearest(from[i], &d2);
          d.dist[i] = std::sqrt(d2);
          if (!normals) continue;
          const double c = from_n[i].normalized().dot(to_n[j].normalized());
          d.angle[i] = std::acos(std::clamp(c, -1.0, 1.0)) * kDeg;
          d.angle_unsigned[i] = std::acos(std::clamp(std::abs(c), 0.0, 1.0)) * kDeg;
        }
      },
      threads, 1024);
  return d;
}

}  // namespace

double point_to_triangle_distance(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (n2 > 0) {
    // Barycentric coordinates of the projection of q onto the plane.
    const Vec3 p = q - n * ((q - a).dot(n) / n2);
    const double wa = (c - b).cross(p - b).dot(n), wb = (a - c).cross(p - c).dot(n),
                 wc = (b - a).cross(p - a).dot(n);
    if (wa >= 0 && wb >= 0 && wc >= 0) return std::abs((q - a).dot(n)) / std::sqrt(n2);
  }
  return std::sqrt(std::min(
      {segment_distance2(q, a, b), segment_distance2(q, b, c), segment_distance2(q, c, a)}));
}

double point_to_mesh_distance(const Vec3& q, const TriangleMesh& mesh) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles)
    best = std::min(best, point_to_triangle_distance(q, mesh.vertices[t[0]], mesh.vertices[t[1]],
                                                     mesh.vertices[t[2]]));
  return best;
}

std::vector<Vec3> sample_surface(const TriangleMesh& mesh, std::size_t n, std::uint64_t seed,
                                 std::vector<Vec3>* normals) {
  if (const auto msg = mesh.validate(); !msg.empty())
    throw std::invalid_argument("sample_surface: " + msg);
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    total += 0.5 * (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                       .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]])
                       .norm();
    cumulative[t] = total;
  }
  std::vector<Vec3> out;
  if (normals) normals->clear();
  if (n == 0) return out;
  if (!(total > 0)) throw std::invalid_argument("sample_surface: the mesh has no area");
  out.reserve(n);
  if (normals) normals->reserve(n);
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = unit(rng) * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), r);
    if (it == cumulative.end()) --it;
    // upper_bound never lands on a zero-area triangle (its cumulative equals the previous).
    const auto t = static_cast<std::size_t>(it - cumulative.begin());
    const auto& f = mesh.triangles[t];
    const Vec3 &a = mesh.vertices[f[0]], &b = mesh.vertices[f[1]], &c = mesh.vertices[f[2]];
    // Uniform on the triangle: sqrt-warped barycentric coordinates.
    const double s = std::sqrt(unit(rng)), u = unit(rng);
    out.push_back((1 - s) * a + s * (1 - u) * b + s * u * c);
    if (normals) normals->push_back((b - a).cross(c - a).normalized());
  }
  return out;
}

SurfaceComparison compare_surfaces(const std::vector<Vec3>& points_a,
                                   const std::vector<Vec3>& normals_a,
                                   const std::vector<Vec3>& points_b,
                                   const std::vector<Vec3>& normals_b, unsigned threads) {
  if (points_a.empty() || points_b.empty())
    throw std::invalid_argument("compare_surfaces: an empty point set");
  if (!normals_a.empty() && normals_a.size() != points_a.size())
    throw std::invalid_argument("compare_surfaces: normals_a has " +
                                std::to_string(normals_a.size()) + " entries for " +
                                std::to_string(points_a.size()) + " points");
  if (!normals_b.empty() && normals_b.size() != points_b.size())
    throw std::invalid_argument("compare_surfaces: normals_b has " +
                                std::to_string(normals_b.size()) + " entries for " +
                                std::to_string(points_b.size()) + " points");
  const KdTree tree_a(points_a), tree_b(points_b);
  Directed ab = directed(points_a, normals_a, tree_b, normals_b, threads);
  Directed ba = directed(points_b, normals_b, tree_a, normals_a, threads);
  SurfaceComparison r;
  r.samples_a = points_a.size();
  r.samples_b = points_b.size();
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  r.a_to_b_mean = mean(ab.dist);
  r.b_to_a_mean = mean(ba.dist);
  r.a_to_b_max = *std::max_element(ab.dist.begin(), ab.dist.end());
  r.b_to_a_max = *std::max_element(ba.dist.begin(), ba.dist.end());
  r.chamfer_mean = 0.5 * (r.a_to_b_mean + r.b_to_a_mean);
  r.hausdorff = std::max(r.a_to_b_max, r.b_to_a_max);
  {
    std::vector<double> v = ab.dist;
    const auto k = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    r.a_to_b_p95 = v[k];
  }
  if (!ab.angle.empty()) {
    std::vector<double> s = ab.angle, u = ab.angle_unsigned;
    s.insert(s.end(), ba.angle.begin(), ba.angle.end());
    u.insert(u.end(), ba.angle_unsigned.begin(), ba.angle_unsigned.end());
    r.normal_error_median_deg = median(s);
    r.normal_error_unsigned_median_deg = median(u);
  }
  return r;
}

}  // namespace chronoscan::cloud
