#include "chronoscan/cloud/mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <map>
#include <numeric>
#include <tuple>
#include <unordered_map>

namespace chronoscan::cloud {

std::string TriangleMesh::validate() const {
  const std::size_t n = vertices.size();
  if (!vertex_normals.empty() && vertex_normals.size() != n)
    return "vertex_normals has " + std::to_string(vertex_normals.size()) + " entries for " +
           std::to_string(n) + " vertices";
  for (std::size_t i = 0; i < n; ++i)
    if (!vertices[i].allFinite()) return "vertex " + std::to_string(i) + " is not finite";
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const auto& f = triangles[t];
    for (auto v : f)
      if (v >= n)
        return "triangle " + std::to_string(t) + " refers to vertex " + std::to_string(v) + " of " +
               std::to_string(n);
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2])
      return "triangle " + std::to_string(t) + " repeats a vertex";
  }
  return {};
}

MeshTopology mesh_topology(const TriangleMesh& mesh) {
  MeshTopology topo;
  topo.vertices = mesh.vertices.size();
  topo.triangles = mesh.triangles.size();
  // Edges as sorted vertex pairs -> the triangles using them.
  std::vector<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    for (std::size_t e = 0; e < 3; ++e) {
      std::uint32_t a = f[e], b = f[(e + 1) % 3];
      if (a > b) std::swap(a, b);
      edges.emplace_back(a, b, static_cast<std::uint32_t>(t));
    }
  }
  std::sort(edges.begin(), edges.end());
  // Union-find over triangles through shared edges.
  std::vector<std::uint32_t> parent(mesh.triangles.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && std::get<0>(edges[j]) == std::get<0>(edges[i]) &&
           std::get<1>(edges[j]) == std::get<1>(edges[i]))
      ++j;
    ++topo.edges;
    const std::size_t uses = j - i;
    if (uses == 1) ++topo.boundary_edges;
    if (uses >= 3) ++topo.non_manifold_edges;
    const std::uint32_t first = std::get<2>(edges[i]);
    for (auto it = edges.begin() + static_cast<std::ptrdiff_t>(i) + 1;
         it != edges.begin() + static_cast<std::ptrdiff_t>(j); ++it) {
      const auto a = find(first), b = find(std::get<2>(*it));
      if (a != b) parent[a] = b;
    }
    i = j;
  }
  for (std::size_t t = 0; t < parent.size(); ++t)
    if (find(static_cast<std::uint32_t>(t)) == t) ++topo.components;
  std::vector<bool> used(mesh.vertices.size(), false);
  for (const auto& f : mesh.triangles)
    for (auto v : f)
      if (v < used.size()) used[v] = true;
  topo.unreferenced_vertices =
      static_cast<std::size_t>(std::count(used.begin(), used.end(), false));
  std::map<std::tuple<double, double, double>, int> seen;
  for (const auto& v : mesh.vertices)
    if (++seen[{v.x(), v.y(), v.z()}] > 1) ++topo.duplicate_vertices;
  return topo;
}

std::vector<Vec3> compute_vertex_normals(const TriangleMesh& mesh) {
  std::vector<Vec3> n(mesh.vertices.size(), Vec3::Zero());
  for (const auto& f : mesh.triangles) {
    const Vec3 c = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                       .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);  // 2 x area x normal
    for (auto v : f) n[v] += c;
  }
  for (auto& v : n) {
    const double l = v.norm();
    v = l > 0 ? Vec3(v / l) : Vec3::Zero();
  }
  return n;
}

}  // namespace chronoscan::cloud
