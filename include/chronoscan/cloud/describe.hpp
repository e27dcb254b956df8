// What `chronoscan cloud info` reports about a cloud or mesh file: counts, attributes,
// extent, nearest-neighbour spacing and, for a mesh, its topology.
#pragma once

#include <string>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct CloudDescription {
  std::string json;  ///< one JSON object (text, indented by 2, no trailing newline)
  std::string text;  ///< the same as lines of text (ends in '\n')
};

/// Describes `cloud`, read from `name`; `mesh` (optional) is the same file's mesh.
CloudDescription describe_cloud(const std::string& name, const PointCloud& cloud,
                                const TriangleMesh* mesh = nullptr);

}  // namespace chronoscan::cloud
