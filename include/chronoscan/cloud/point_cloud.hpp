// A point cloud as plain data: positions and optional per-point attributes, each either
// empty or one entry per point. Algorithms take it (or just its arrays) by const reference.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products on Vec3 everywhere
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace chronoscan::cloud {

using Vec3 = Eigen::Vector3d;
using Rgb = std::array<std::uint8_t, 3>;

/// A per-point property the library does not interpret (a PLY vertex property or PCD
/// field it has no slot for), carried from input to output unchanged in value.
struct ExtraProperty {
  std::string name;            ///< as in the file, e.g. "intensity"
  std::string type;            ///< PLY type name: char uchar short ushort int uint float double
  std::vector<double> values;  ///< one per point (every PLY scalar type fits a double)
};

struct PointCloud {
  std::vector<Vec3> points;      ///< positions, in the cloud's frame
  std::vector<Vec3> normals;     ///< unit normals, or empty
  std::vector<Rgb> colors;       ///< 8-bit RGB, or empty
  std::vector<Vec3> viewpoints;  ///< sensor origin when each point was measured, or empty
  std::vector<double> times;     ///< per-point timestamp t (seconds), or empty
  std::vector<ExtraProperty> extra;

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_normals() const { return !normals.empty(); }
  bool has_colors() const { return !colors.empty(); }
  bool has_viewpoints() const { return !viewpoints.empty(); }
  bool has_times() const { return !times.empty(); }

  /// Empty if every attribute is empty or has one entry per point and every position is
  /// finite; otherwise a message naming the first problem.
  std::string validate() const;

  /// Keeps the points whose `keep` flag is set, in order, with all their attributes.
  /// Throws std::invalid_argument if keep.size() != size().
  PointCloud select(const std::vector<bool>& keep) const;
};

/// Axis-aligned bounding box of the points; min > max (componentwise) for an empty cloud.
struct BoundingBox {
  Vec3 min = Vec3::Constant(1.0);
  Vec3 max = Vec3::Constant(-1.0);
  bool empty() const { return (min.array() > max.array()).any(); }
  double diagonal() const { return empty() ? 0.0 : (max - min).norm(); }
};
BoundingBox bounding_box(const std::vector<Vec3>& points);

}  // namespace chronoscan::cloud
