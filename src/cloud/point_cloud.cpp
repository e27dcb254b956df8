#include "chronoscan/cloud/point_cloud.hpp"

#include <cmath>
#include <stdexcept>

namespace chronoscan::cloud {

namespace {
template <class V>
std::string check_size(const V& v, std::size_t n, const char* what) {
  if (!v.empty() && v.size() != n)
    return std::string(what) + " has " + std::to_string(v.size()) + " entries for " +
           std::to_string(n) + " points";
  return {};
}
template <class V>
V pick(const V& v, const std::vector<bool>& keep) {
  if (v.empty()) return v;
  V out;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (keep[i]) out.push_back(v[i]);
  return out;
}
}  // namespace

std::string PointCloud::validate() const {
  const std::size_t n = size();
  for (auto m : {check_size(normals, n, "normals"), check_size(colors, n, "colors"),
                 check_size(viewpoints, n, "viewpoints"), check_size(times, n, "times")}) {
    if (!m.empty()) return m;
  }
  for (const auto& e : extra) {
    if (auto m = check_size(e.values, n, ("property " + e.name).c_str()); !m.empty()) return m;
    if (e.values.empty() && n > 0) return "property " + e.name + " has no values";
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!points[i].allFinite()) return "point " + std::to_string(i) + " is not finite";
  }
  return {};
}

PointCloud PointCloud::select(const std::vector<bool>& keep) const {
  if (keep.size() != size()) throw std::invalid_argument("PointCloud::select: mask size differs");
  PointCloud out;
  out.points = pick(points, keep);
  out.normals = pick(normals, keep);
  out.colors = pick(colors, keep);
  out.viewpoints = pick(viewpoints, keep);
  out.times = pick(times, keep);
  for (const auto& e : extra) out.extra.push_back({e.name, e.type, pick(e.values, keep)});
  return out;
}

BoundingBox bounding_box(const std::vector<Vec3>& points) {
  BoundingBox b;
  if (points.empty()) return b;
  b.min = b.max = points[0];
  for (const auto& p : points) {
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  }
  return b;
}

}  // namespace chronoscan::cloud
