// An indexed triangle mesh as plain data.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< counter-clockwise seen from outside
  std::vector<Vec3> vertex_normals;                     ///< unit, or empty

  std::size_t vertex_count() const { return vertices.size(); }
  std::size_t triangle_count() const { return triangles.size(); }
  /// Empty if every index is in range, no triangle repeats a vertex and every vertex is
  /// finite; otherwise a message naming the first problem.
  std::string validate() const;
};

/// Topology counts, for checks and reports.
struct MeshTopology {
  std::size_t vertices = 0, triangles = 0, edges = 0;
  std::size_t boundary_edges = 0;      ///< edges with one triangle
  std::size_t non_manifold_edges = 0;  ///< edges with three or more triangles
  std::size_t duplicate_vertices = 0;  ///< vertices at exactly the position of an earlier one
  std::size_t unreferenced_vertices = 0;
  std::size_t components = 0;  ///< connected components of triangles (through shared edges)
  bool watertight() const { return boundary_edges == 0 && non_manifold_edges == 0; }
};
MeshTopology mesh_topology(const TriangleMesh& mesh);

/// Area-weighted unit normals at the vertices from the triangles.
std::vector<Vec3> compute_vertex_normals(const TriangleMesh& mesh);

}  // namespace chronoscan::cloud
