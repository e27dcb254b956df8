// Point-cloud and mesh file I/O: PLY (ascii, binary little/big endian), PCD (ascii, binary,
// binary_compressed), XYZ, PWN and OFF. Formats and limits are in docs/file-formats.md
// ("Point clouds and meshes").
//
// Every expected failure (missing file, unknown format, corrupt or truncated data, counts
// that do not match, a non-finite position where none is allowed, a declared size larger
// than the data) throws CloudIoError, whose message starts with the file (or source) name
// and names the line (text formats) or byte offset, element and property (binary ones).
// No reader allocates from a declared count before checking it against the bytes that
// are actually present. All writers go through common::write_file_atomically: a failed
// write leaves no file (and an existing target untouched).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

class CloudIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a reader saw besides the data it returns.
struct ReadStats {
  std::string format;               ///< "ply", "pcd", "xyz", "pwn" or "off"
  std::string encoding;             ///< "ascii", "binary_little_endian", "binary_big_endian" (PLY);
                                    ///< "ascii", "binary", "binary_compressed" (PCD); "text"
  std::size_t declared_points = 0;  ///< vertex / point count in the header (or read)
  std::size_t nan_points_dropped = 0;        ///< PCD points with a non-finite x, y or z
  std::size_t degenerate_faces_dropped = 0;  ///< mesh triangles that repeat a vertex
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

/// "ply", "pcd", "off" from the file's magic ("ply" line; "VERSION"/"FIELDS" after '#'
/// comments; "OFF"/"COFF"/"NOFF"/"CNOFF"), else "xyz", "pwn", "ply", "pcd", "off" from the
/// extension (case-insensitive). Throws CloudIoError naming `path` if neither decides.
std::string detect_cloud_format(std::string_view path, std::string_view bytes);

/// Reads any supported file as a point cloud (the vertices of a mesh file are the points).
PointCloud read_point_cloud(const std::string& path);
PointCloud read_point_cloud(const std::string& path, ReadStats* stats);

/// Reads a PLY file with a face element or an OFF file; polygons become triangle fans.
TriangleMesh read_mesh(const std::string& path);
TriangleMesh read_mesh(const std::string& path, ReadStats* stats);

/// The readers on memory; `format` is "ply", "pcd", "xyz", "pwn" or "off" and
/// `source_name` starts every error message.
PointCloud parse_point_cloud(std::string_view bytes, std::string_view format,
                             std::string_view source_name, ReadStats* stats = nullptr);
TriangleMesh parse_mesh(std::string_view bytes, std::string_view format,
                        std::string_view source_name, ReadStats* stats = nullptr);

/// PLY bytes of `cloud`: x y z (double), nx ny nz (double), red green blue (uchar),
/// vx vy vz (double), t (double), each present attribute in that order, then every extra
/// property with its own name and type. Throws CloudIoError if the cloud is inconsistent
/// (see PointCloud::validate), an extra property has a bad or reserved name or type, or a
/// value does not fit its type.
std::string encode_ply(const PointCloud& cloud, PlyEncoding encoding);
/// PLY bytes of a mesh: vertex x y z (double) [nx ny nz], face list uchar int vertex_indices.
std::string encode_mesh_ply(const TriangleMesh& mesh, PlyEncoding encoding);
/// Bytes of `cloud` in "ply" (binary little endian), "pcd" (binary), "xyz" (x y z, plus
/// nx ny nz when the cloud has normals) or "pwn" (x y z nx ny nz; needs normals).
std::string encode_point_cloud(const PointCloud& cloud, std::string_view format);

void write_ply(const std::string& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
void write_mesh_ply(const std::string& path, const TriangleMesh& mesh,
                    PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
/// Chooses the format by extension: .ply (binary little endian), .pcd (binary), .xyz, .pwn.
void write_point_cloud(const std::string& path, const PointCloud& cloud);

}  // namespace chronoscan::cloud
