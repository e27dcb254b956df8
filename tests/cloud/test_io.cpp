// Point-cloud and mesh I/O: PLY round trips in every encoding (exact), hand-built PLY and
// PCD files (incl. an LZF stream built here), OFF/XYZ/PWN, a table of corrupt inputs, the
// atomic writers, and the real files of data/fetch.sh when they are present.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "chronoscan/cloud/io.hpp"
#include "support/temp_dir.hpp"

namespace cc = chronoscan::cloud;

namespace {

const char* encoding_name(cc::PlyEncoding e) {
  return e == cc::PlyEncoding::kAscii                ? "ascii"
         : e == cc::PlyEncoding::kBinaryLittleEndian ? "binary_little_endian"
                                                     : "binary_big_endian";
}

/// A cloud with every attribute and one extra property of each PLY type, with the extreme
/// values of each type; random positions from `seed`.
cc::PointCloud full_cloud(std::uint64_t seed, std::size_t n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::uniform_int_distribution<int> byte(0, 255);
  cc::PointCloud c;
  const struct {
    const char* type;
    double lo, hi;
    bool integer;
  } types[] = {{"char", -128, 127, true},
               {"uchar", 0, 255, true},
               {"short", -32768, 32767, true},
               {"ushort", 0, 65535, true},
               {"int", -2147483648.0, 2147483647.0, true},
               {"uint", 0, 4294967295.0, true},
               {"float", -3.0e38, 3.0e38, false},
               {"double", -1e300, 1e300, false}};
  for (const auto& t : types) c.extra.push_back({std::string("p_") + t.type, t.type, {}});
  for (std::size_t i = 0; i < n; ++i) {
    c.points.emplace_back(u(rng), u(rng), u(rng) * 1e-9);
    c.normals.emplace_back(u(rng), u(rng), u(rng));
    c.colors.push_back({static_cast<std::uint8_t>(byte(rng)), static_cast<std::uint8_t>(byte(rng)),
                        static_cast<std::uint8_t>(byte(rng))});
    c.viewpoints.emplace_back(u(rng), 0.1 * i, -u(rng));
    c.times.push_back(1.7e9 + 1e-9 * static_cast<double>(i) + u(rng));
    for (std::size_t k = 0; k < std::size(types); ++k) {
      const auto& t = types[k];
      double v;
      if (i == 0) {
        v = t.lo;
      } else if (i == 1) {
        v = t.hi;
      } else if (t.integer) {
        v = std::floor(std::uniform_real_distribution<double>(t.lo, t.hi)(rng));
      } else {
        v = u(rng);
      }
      if (std::string(t.type) == "float") v = static_cast<float>(v);
      c.extra[k].values.push_back(v);
    }
  }
  return c;
}

void expect_same(const cc::PointCloud& a, const cc::PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.viewpoints, b.viewpoints);
  EXPECT_EQ(a.times, b.times);
  ASSERT_EQ(a.extra.size(), b.extra.size());
  for (std::size_t k = 0; k < a.extra.size(); ++k) {
    EXPECT_EQ(a.extra[k].name, b.extra[k].name);
    EXPECT_EQ(a.extra[k].type, b.extra[k].type);
    EXPECT_EQ(a.extra[k].values, b.extra[k].values) << a.extra[k].name;
  }
}

std::string le32(std::uint32_t v) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>(v >> (8 * i));
  return s;
}
std::string f32(float f, bool big = false) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  std::string s = le32(b);
  if (big) std::reverse(s.begin(), s.end());
  return s;
}
std::string be64(double d) {
  std::uint64_t b;
  std::memcpy(&b, &d, 8);
  std::string s(8, '\0');
  for (int i = 0; i < 8; ++i) s[7 - i] = static_cast<char>(b >> (8 * i));
  return s;
}

/// The simplest valid LZF stream: literal runs of at most 32 bytes.
std::string lzf_literal_only(const std::string& in) {
  std::string out;
  for (std::size_t i = 0; i < in.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, in.size() - i);
    out += static_cast<char>(n - 1);
    out += in.substr(i, n);
  }
  return out;
}

std::string compressed_body(const std::string& lzf, std::size_t raw_size) {
  return le32(static_cast<std::uint32_t>(lzf.size())) + le32(static_cast<std::uint32_t>(raw_size)) +
         lzf;
}

}  // namespace

// ---- PLY --------------------------------------------------------------------------

class PlyRoundTrip : public ::testing::TestWithParam<cc::PlyEncoding> {};

TEST_P(PlyRoundTrip, EveryAttributeAndExtraTypeIsExact) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed) + ", " + encoding_name(GetParam()));
    const auto cloud = full_cloud(seed, 50);
    ASSERT_EQ(cloud.validate(), "");
    const std::string bytes = cc::encode_ply(cloud, GetParam());
    cc::ReadStats st;
    const auto back = cc::parse_point_cloud(bytes, "ply", "mem.ply", &st);
    EXPECT_EQ(st.encoding, encoding_name(GetParam()));
    expect_same(cloud, back);
    // Writing what was read gives the same bytes.
    EXPECT_EQ(cc::encode_ply(back, GetParam()), bytes);
  }
}

TEST_P(PlyRoundTrip, FileWriteAndReadAndMesh) {
  chronoscan::testing::TempDir dir("cs-ply");
  const auto cloud = full_cloud(7, 20);
  cc::write_ply(dir.file("c.ply"), cloud, GetParam());
  expect_same(cloud, cc::read_point_cloud(dir.file("c.ply")));

  cc::TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1.0 / 3}};
  mesh.vertex_normals = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0.6, 0.8, 0}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  cc::write_mesh_ply(dir.file("m.ply"), mesh, GetParam());
  const auto m = cc::read_mesh(dir.file("m.ply"));
  EXPECT_EQ(m.vertices, mesh.vertices);
  EXPECT_EQ(m.vertex_normals, mesh.vertex_normals);
  EXPECT_EQ(m.triangles, mesh.triangles);
  // The mesh read as a cloud: its vertices are the points, the faces are skipped.
  const auto c = cc::read_point_cloud(dir.file("m.ply"));
  EXPECT_EQ(c.points, mesh.vertices);
  EXPECT_EQ(c.normals, mesh.vertex_normals);
}

INSTANTIATE_TEST_SUITE_P(AllEncodings, PlyRoundTrip,
                         ::testing::Values(cc::PlyEncoding::kAscii,
                                           cc::PlyEncoding::kBinaryLittleEndian,
                                           cc::PlyEncoding::kBinaryBigEndian),
                         [](const auto& info) { return std::string(encoding_name(info.param)); });

TEST(PlyIo, BigEndianBytesMatchHandBuiltBuffer) {
  cc::PointCloud c;
  c.points = {{1.0, -2.0, 0.5}};
  c.colors = {{1, 2, 255}};
  c.extra = {{"intensity", "ushort", {258}}, {"w", "float", {1.5}}, {"id", "int", {-2}}};
  std::string expect =
      "ply\nformat binary_big_endian 1.0\ncomment written by chronoscan\nelement vertex 1\n"
      "property double x\nproperty double y\nproperty double z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property ushort intensity\nproperty float w\nproperty int id\nend_header\n";
  expect += be64(1.0) + be64(-2.0) + be64(0.5);
  expect += std::string("\x01\x02\xff", 3);
  expect += std::string("\x01\x02", 2);
  expect += std::string("\x3f\xc0\x00\x00", 4);
  expect += std::string("\xff\xff\xff\xfe", 4);
  EXPECT_EQ(cc::encode_ply(c, cc::PlyEncoding::kBinaryBigEndian), expect);
}

namespace {
// Vertex x y z as float plus an intensity uchar, then a face element with a quad and a
// triangle (face also has a list of texture coordinates and a scalar), then an edge element.
std::string hand_ply(const std::string& format) {
  std::string h = "ply\nformat " + format +
                  " 1.0\ncomment hand made\nobj_info x\nelement vertex 4\nproperty float x\n"
                  "property float y\nproperty float z\nproperty uchar intensity\n"
                  "element face 2\nproperty list uchar float texcoord\n"
                  "property list uchar int vertex_indices\nproperty short flags\n"
                  "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.25f}};
  if (format == "ascii") {
    h += "0 0 0 10\n1 0 0 11\n1 1 0 12\n0 1 0.25 13\n";
    h += "2 0.5 0.5 4 0 1 2 3 -7\n0 3 0 2 3 8\n0 2\n";
    return h;
  }
  const bool big = format == "binary_big_endian";
  const auto i32 = [&](std::int32_t x) {
    std::string s = le32(static_cast<std::uint32_t>(x));
    if (big) std::reverse(s.begin(), s.end());
    return s;
  };
  const auto i16 = [&](std::int16_t x) {
    std::string s = le32(static_cast<std::uint16_t>(x)).substr(0, 2);
    if (big) std::reverse(s.begin(), s.end());
    return s;
  };
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 3; ++k) h += f32(v[i][k], big);
    h += static_cast<char>(10 + i);
  }
  h += '\x02' + f32(0.5f, big) + f32(0.5f, big) + '\x04' + i32(0) + i32(1) + i32(2) + i32(3) +
       i16(-7);
  h += std::string(1, '\0') + '\x03' + i32(0) + i32(2) + i32(3) + i16(8);
  h += i32(0) + i32(2);
  return h;
}
}  // namespace

TEST(PlyIo, SkipsOtherElementsAndTriangulatesInEveryEncoding) {
  for (const char* f : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    SCOPED_TRACE(f);
    const std::string bytes = hand_ply(f);
    const auto c = cc::parse_point_cloud(bytes, "ply", "hand.ply");
    ASSERT_EQ(c.size(), 4u);
    EXPECT_EQ(c.points[3], cc::Vec3(0, 1, 0.25));
    ASSERT_EQ(c.extra.size(), 1u);
    EXPECT_EQ(c.extra[0].name, "intensity");
    EXPECT_EQ(c.extra[0].type, "uchar");
    EXPECT_EQ(c.extra[0].values, (std::vector<double>{10, 11, 12, 13}));
    const auto m = cc::parse_mesh(bytes, "ply", "hand.ply");
    EXPECT_EQ(m.triangles,
              (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 2, 3}}));
  }
}

TEST(PlyIo, ColourAliasesAndIncompleteGroups) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nproperty uchar diffuse_red\nproperty uchar diffuse_green\n"
      "property uchar diffuse_blue\nproperty float nx\nproperty float t\nend_header\n"
      "1 2 3 4 5 6 0.5 7.25\n";
  const auto c = cc::parse_point_cloud(ply, "ply", "alias.ply");
  ASSERT_EQ(c.colors.size(), 1u);
  EXPECT_EQ(c.colors[0], (cc::Rgb{4, 5, 6}));
  EXPECT_FALSE(c.has_normals());  // nx alone is not a normal: it is carried as an extra
  ASSERT_EQ(c.extra.size(), 1u);
  EXPECT_EQ(c.extra[0].name, "nx");
  EXPECT_EQ(c.times, (std::vector<double>{7.25}));
}

// ---- PCD --------------------------------------------------------------------------

namespace {
const char* kPcdHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
    "FIELDS x y z rgb intensity hist\nSIZE 4 4 4 4 2 1\nTYPE F F F F U I\nCOUNT 1 1 1 1 1 2\n"
    "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ";

struct PcdPoint {
  float x, y, z;
  std::uint32_t rgb;
  std::uint16_t intensity;
  std::int8_t hist[2];
};
const PcdPoint kPcdPoints[4] = {{1.5f, -2, 3, 0x00ff8001u, 7, {-1, 2}},
                                {std::numeric_limits<float>::quiet_NaN(), 0, 0, 0, 0, {0, 0}},
                                {0.25f, 0.5f, -0.75f, 0x00010203u, 65535, {127, -128}},
                                {4, 5, 6, 0x00ffffffu, 1, {3, 4}}};

std::string pcd_record(const PcdPoint& p) {
  std::uint16_t i = p.intensity;
  float rgb;
  std::memcpy(&rgb, &p.rgb, 4);
  return f32(p.x) + f32(p.y) + f32(p.z) + f32(rgb) + std::string(reinterpret_cast<char*>(&i), 2) +
         std::string(reinterpret_cast<const char*>(p.hist), 2);
}

/// Field-major layout of binary_compressed.
std::string pcd_columns() {
  std::string out;
  for (const auto& p : kPcdPoints) out += f32(p.x);
  for (const auto& p : kPcdPoints) out += f32(p.y);
  for (const auto& p : kPcdPoints) out += f32(p.z);
  for (const auto& p : kPcdPoints) out += pcd_record(p).substr(12, 4);
  for (const auto& p : kPcdPoints) out += pcd_record(p).substr(16, 2);
  for (const auto& p : kPcdPoints) out += pcd_record(p).substr(18, 2);
  return out;
}

void expect_pcd_points(const cc::PointCloud& c, const cc::ReadStats& st) {
  EXPECT_EQ(st.nan_points_dropped, 1u);
  EXPECT_EQ(st.declared_points, 4u);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.points[0], cc::Vec3(1.5, -2, 3));
  EXPECT_EQ(c.points[1], cc::Vec3(0.25, 0.5, -0.75));
  EXPECT_EQ(c.colors, (std::vector<cc::Rgb>{{255, 128, 1}, {1, 2, 3}, {255, 255, 255}}));
  ASSERT_EQ(c.extra.size(), 3u);
  EXPECT_EQ(c.extra[0].name, "intensity");
  EXPECT_EQ(c.extra[0].type, "ushort");
  EXPECT_EQ(c.extra[0].values, (std::vector<double>{7, 65535, 1}));
  EXPECT_EQ(c.extra[1].name, "hist_0");
  EXPECT_EQ(c.extra[1].type, "char");
  EXPECT_EQ(c.extra[1].values, (std::vector<double>{-1, 127, 3}));
  EXPECT_EQ(c.extra[2].name, "hist_1");
  EXPECT_EQ(c.extra[2].values, (std::vector<double>{2, -128, 4}));
}
}  // namespace

TEST(PcdIo, AsciiBinaryAndCompressedGiveTheSameCloud) {
  std::string ascii = std::string(kPcdHeader) + "ascii\n";
  for (const auto& p : kPcdPoints) {
    float rgb;
    std::memcpy(&rgb, &p.rgb, 4);
    char line[200];
    std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %u %d %d\n", p.x, p.y, p.z, rgb,
                  static_cast<unsigned>(p.intensity), p.hist[0], p.hist[1]);
    ascii += line;
  }
  std::string binary = std::string(kPcdHeader) + "binary\n";
  for (const auto& p : kPcdPoints) binary += pcd_record(p);
  const std::string cols = pcd_columns();
  const std::string compressed = std::string(kPcdHeader) + "binary_compressed\n" +
                                 compressed_body(lzf_literal_only(cols), cols.size());
  for (const auto& [name, bytes] : {std::pair<const char*, const std::string&>{"ascii", ascii},
                                    {"binary", binary},
                                    {"binary_compressed", compressed}}) {
    SCOPED_TRACE(name);
    cc::ReadStats st;
    const auto c = cc::parse_point_cloud(bytes, "pcd", "t.pcd", &st);
    EXPECT_EQ(st.encoding, name);
    expect_pcd_points(c, st);
  }
}

TEST(PcdIo, LzfBackReferences) {
  // Two points x y z = (1, 1, 1) as float: 24 bytes, all the 4-byte pattern 00 00 80 3f.
  // A literal of 4 bytes, a short reference (length field 6: 8 bytes, offset 4) and a long
  // one (length field 7 + 3: 12 bytes, offset 4).
  const std::string lzf = std::string("\x03\x00\x00\x80\x3f", 5) + std::string("\xc0\x03", 2) +
                          std::string("\xe0\x03\x03", 3);
  const std::string pcd =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
      "POINTS 2\nDATA binary_compressed\n" +
      compressed_body(lzf, 24);
  const auto c = cc::parse_point_cloud(pcd, "pcd", "ref.pcd");
  EXPECT_EQ(c.points, (std::vector<cc::Vec3>{{1, 1, 1}, {1, 1, 1}}));
  // A reference before the start of the output is refused.
  const std::string bad =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\n"
      "DATA binary_compressed\n" +
      compressed_body(std::string("\x00\x01\xe0\x10\x05", 5), 24);
  try {
    cc::parse_point_cloud(bad, "pcd", "bad.pcd");
    FAIL() << "no error";
  } catch (const cc::CloudIoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pcd: byte"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("back reference"), std::string::npos) << e.what();
  }
}

TEST(PcdIo, WriterRoundTripsEveryAttribute) {
  chronoscan::testing::TempDir dir("cs-pcd");
  for (std::uint64_t seed : {11u, 12u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto cloud = full_cloud(seed, 30);
    cc::write_point_cloud(dir.file("c.pcd"), cloud);
    cc::ReadStats st;
    expect_same(cloud, cc::read_point_cloud(dir.file("c.pcd"), &st));
    EXPECT_EQ(st.encoding, "binary");
  }
}

// ---- OFF, XYZ, PWN ----------------------------------------------------------------

TEST(OffIo, VariantsCommentsAndPolygons) {
  const std::string off =
      "# a comment\nOFF\n# counts next\n5 2 0\n0 0 0\n1 0 0 # trailing comment\n1 1 0\n0 1 0\n"
      "0.5 0.5 1\n\n4 0 1 2 3\n3 0 1 4 255 0 0\n";
  const auto m = cc::parse_mesh(off, "off", "q.off");
  EXPECT_EQ(m.vertices.size(), 5u);
  EXPECT_EQ(m.triangles,
            (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 1, 4}}));
  const auto c = cc::parse_point_cloud(off, "off", "q.off");
  EXPECT_EQ(c.points, m.vertices);

  const std::string coff = "COFF 2 0 0\n1 2 3 255 0 10 255\n4 5 6 0.0 1.0 0.5 1\n";
  const auto cc1 = cc::parse_point_cloud(coff, "off", "c.off");
  EXPECT_EQ(cc1.colors, (std::vector<cc::Rgb>{{255, 0, 10}, {0, 255, 128}}));
  const std::string noff = "NOFF\n1 1 0\n1 2 3 0 0 1\n3 0 0 0\n";
  cc::ReadStats st;
  const auto nm = cc::parse_mesh(noff, "off", "n.off", &st);
  EXPECT_EQ(nm.vertex_normals, (std::vector<cc::Vec3>{{0, 0, 1}}));
  EXPECT_TRUE(nm.triangles.empty());
  EXPECT_EQ(st.degenerate_faces_dropped, 1u);
}

TEST(XyzIo, XyzAndPwnWithAndWithoutCountLine) {
  const auto a = cc::parse_point_cloud("1 2 3\n# c\n\n4 5 6\r\n", "xyz", "a.xyz");
  EXPECT_EQ(a.points, (std::vector<cc::Vec3>{{1, 2, 3}, {4, 5, 6}}));
  EXPECT_FALSE(a.has_normals());
  const auto b = cc::parse_point_cloud("2\n1 2 3 0 0 1\n4 5 6 1 0 0\n", "pwn", "b.pwn");
  EXPECT_EQ(b.normals, (std::vector<cc::Vec3>{{0, 0, 1}, {1, 0, 0}}));
  const auto x6 = cc::parse_point_cloud("1 2 3 0 1 0\n", "xyz", "c.xyz");
  EXPECT_EQ(x6.normals, (std::vector<cc::Vec3>{{0, 1, 0}}));

  chronoscan::testing::TempDir dir("cs-xyz");
  auto cloud = full_cloud(5, 40);
  cloud.colors.clear();
  cloud.viewpoints.clear();
  cloud.times.clear();
  cloud.extra.clear();
  for (const char* ext : {"xyz", "pwn"}) {
    cc::write_point_cloud(dir.file(std::string("p.") + ext), cloud);
    const auto back = cc::read_point_cloud(dir.file(std::string("p.") + ext));
    EXPECT_EQ(back.points, cloud.points) << ext;
    EXPECT_EQ(back.normals, cloud.normals) << ext;
  }
  cloud.normals.clear();
  EXPECT_THROW(cc::write_point_cloud(dir.file("n.pwn"), cloud), cc::CloudIoError);
}

TEST(PlyIo, DetectsFormatByMagicThenExtension) {
  EXPECT_EQ(cc::detect_cloud_format("a.xyz", "ply\nformat ascii 1.0\n"), "ply");
  EXPECT_EQ(cc::detect_cloud_format("a.dat", "# .PCD v0.7\nVERSION 0.7\n"), "pcd");
  EXPECT_EQ(cc::detect_cloud_format("a", "COFF\n"), "off");
  EXPECT_EQ(cc::detect_cloud_format("dir.v2/A.PWN", "1 2 3 4 5 6\n"), "pwn");
  EXPECT_EQ(cc::detect_cloud_format("a.xyz", "1 2 3\n"), "xyz");
  EXPECT_THROW(cc::detect_cloud_format("a.txt", "1 2 3\n"), cc::CloudIoError);
}

// ---- corrupt inputs ---------------------------------------------------------------

namespace {
struct Corrupt {
  const char* name;
  const char* format;
  std::string bytes;
  const char* expect;  // substring of the message after "<source>: "
  bool mesh = false;
};

std::string ply_bin_header(const std::string& elements) {
  return "ply\nformat binary_little_endian 1.0\n" + elements + "end_header\n";
}
}  // namespace

TEST(CloudIoErrors, CorruptInputsThrowNamingTheSource) {
  const std::string xyz_vertex = "property float x\nproperty float y\nproperty float z\n";
  const std::vector<Corrupt> cases = {
      {"truncated binary body", "ply",
       ply_bin_header("element vertex 2\n" + xyz_vertex) + std::string(20, '\0'),
       "declares 2 records"},
      {"truncated inside a list", "ply",
       ply_bin_header("element vertex 1\n" + xyz_vertex +
                      "element face 1\nproperty list uchar int vertex_indices\n") +
           std::string(12, '\0') + "\x03" + std::string(5, '\0'),
       "element face 0 property vertex_indices", true},
      {"ascii wrong count (too few)", "ply",
       "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_vertex + "end_header\n1 2 3\n4 5 6\n",
       "element vertex 2 property x: unexpected end of data"},
      {"ascii wrong count (too many)", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex + "end_header\n1 2 3\n4 5 6\n",
       "line 9: unexpected data after the last element"},
      {"ascii bad number", "ply",
       "ply\nformat ascii 1.0\nelement vertex 2\n" + xyz_vertex + "end_header\n1 2 3\n4 x 6\n",
       "line 9, element vertex 1 property y: bad float value 'x'"},
      {"uchar out of range", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex +
           "property uchar red\nend_header\n1 2 3 256\n",
       "bad uchar value '256'"},
      {"NaN position", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex + "end_header\n1 nan 3\n",
       "element vertex 0: position is not finite"},
      {"header without end_header", "ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex,
       "no end_header"},
      {"not ply", "ply", "plx\n", "not a PLY file"},
      {"unknown property type", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
       "unknown property type"},
      {"no vertex xyz", "ply",
       "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n",
       "no scalar x, y and z"},
      {"huge declared count", "ply",
       ply_bin_header("element vertex 4000000000\n" + xyz_vertex) + std::string(24, '\0'),
       "declares 4000000000 records"},
      {"count over limit", "ply", ply_bin_header("element vertex 99999999999999\n" + xyz_vertex),
       "limit"},
      {"huge list length", "ply",
       ply_bin_header("element vertex 0\n" + xyz_vertex +
                      "element face 1\nproperty list uint int vertex_indices\n") +
           "\xff\xff\xff\x7f",
       "list length 2147483647 exceeds"},
      {"negative list length", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex +
           "element face 1\nproperty list char int vertex_indices\nend_header\n0 0 0\n-1\n",
       "negative list length -1"},
      {"face index out of range", "ply",
       "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_vertex +
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
           "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
       "element face 0: vertex index 3 out of range (3 vertices)", true},
      {"negative face index", "ply",
       "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_vertex +
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
           "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n",
       "vertex index -1 out of range", true},
      {"mesh without faces", "ply",
       "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_vertex + "end_header\n1 2 3\n",
       "no face element", true},
      {"pcd truncated binary", "pcd",
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 10\nPOINTS 10\nDATA binary\n" +
           std::string(100, '\0'),
       "truncated: 10 points of 12 bytes"},
      {"pcd POINTS mismatch", "pcd",
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 10\nPOINTS 9\nDATA ascii\n",
       "POINTS 9 differs"},
      {"pcd ascii too few points", "pcd",
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n1 2 3\n",
       "found 1 points, 2 declared"},
      {"pcd ascii bad value", "pcd",
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 zz\n",
       "line 6: field z: bad value 'zz'"},
      {"pcd field lengths", "pcd", "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n",
       "different lengths"},
      {"pcd no DATA", "pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n", "no DATA line"},
      {"pcd huge uncompressed size", "pcd",
       "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 100000000\nPOINTS 100000000\nDATA binary_compressed\n" +
           le32(2) + le32(400000000) + std::string(2, '\0'),
       "impossible"},
      {"pcd compressed size past end", "pcd",
       "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nDATA binary_compressed\n" + le32(100) + le32(4) + "\x03",
       "compressed size 100"},
      {"pcd truncated literal", "pcd",
       "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nDATA binary_compressed\n" + le32(3) + le32(4) +
           std::string("\x03\x00\x00", 3),
       "literal run past the end"},
      {"xyz bad number", "xyz", "1 2 3\n1 2 3e\n", "line 2: bad z '3e'"},
      {"xyz inf", "xyz", "1 2 inf\n", "z is not finite"},
      {"xyz column count", "xyz", "1 2 3\n1 2 3 4 5 6\n", "line 2: expected 3 values, found 6"},
      {"pwn needs normals", "pwn", "1 2 3\n", "line 1: expected 6 values, found 3"},
      {"pwn count mismatch", "pwn", "3\n1 2 3 0 0 1\n", "declares 3 points, 1 found"},
      {"off too few vertices", "off", "OFF\n3 0 0\n0 0 0\n1 0 0\n", "vertex 2 of 3 missing"},
      {"off huge count", "off", "OFF\n4000000000 1 0\n0 0 0\n", "vertex 1 of 4000000000 missing"},
      {"off face index out of range", "off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
       "line 6: face 0: vertex index 7 out of range (3 vertices)", true},
      {"off negative polygon size", "off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n",
       "face 0: a face needs at least 3 vertices", true},
      {"off variant", "off", "4OFF\n", "unsupported OFF variant"},
      {"unknown format", "las", "whatever", "unknown point cloud format 'las'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string source = std::string("bad-") + c.format;
    try {
      if (c.mesh) {
        cc::parse_mesh(c.bytes, c.format, source);
      } else {
        cc::parse_point_cloud(c.bytes, c.format, source);
      }
      ADD_FAILURE() << "no CloudIoError";
    } catch (const cc::CloudIoError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(source + ": ", 0), 0u) << m;
      EXPECT_NE(m.find(c.expect), std::string::npos) << m;
    }
  }
}

TEST(CloudIoErrors, EveryTruncationOfABinaryFileFailsCleanly) {
  for (auto enc : {cc::PlyEncoding::kBinaryLittleEndian, cc::PlyEncoding::kAscii}) {
    const std::string full = cc::encode_ply(full_cloud(3, 3), enc);
    for (std::size_t n = 0; n < full.size(); ++n) {
      // An ascii file cut inside its last number is still a complete (different) file.
      if (enc == cc::PlyEncoding::kAscii && n > full.find_last_of(' ')) break;
      EXPECT_THROW(cc::parse_point_cloud(std::string_view(full).substr(0, n), "ply", "cut"),
                   cc::CloudIoError)
          << encoding_name(enc) << " cut at " << n;
    }
  }
}

TEST(CloudIoErrors, MissingFileAndMeshFromCloudFormat) {
  chronoscan::testing::TempDir dir("cs-miss");
  try {
    cc::read_point_cloud(dir.file("nope.ply"));
    FAIL();
  } catch (const cc::CloudIoError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.ply"), std::string::npos);
  }
  std::ofstream(dir.file("a.xyz")) << "1 2 3\n";
  EXPECT_THROW(cc::read_mesh(dir.file("a.xyz")), cc::CloudIoError);
}

TEST(CloudIoWrite, FailedWriteLeavesNoFile) {
  chronoscan::testing::TempDir dir("cs-wr");
  cc::PointCloud bad;
  bad.points = {{0, 0, 0}, {1, 1, 1}};
  bad.extra = {{"label", "uchar", {1, 300}}};  // 300 does not fit a uchar
  const std::string path = dir.file("out.ply");
  try {
    cc::write_ply(path, bad);
    FAIL() << "no error";
  } catch (const cc::CloudIoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not fit uchar"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // no target, no temporary

  // An existing file survives a failed rewrite unchanged.
  cc::PointCloud good;
  good.points = {{1, 2, 3}};
  cc::write_ply(path, good, cc::PlyEncoding::kAscii);
  const std::string before = cc::encode_ply(good, cc::PlyEncoding::kAscii);
  for (auto* reserved : {"x", "t"}) {
    cc::PointCloud clash = good;
    clash.extra = {{reserved, "double", {0}}};
    EXPECT_THROW(cc::write_ply(path, clash), cc::CloudIoError);
  }
  EXPECT_THROW(cc::write_point_cloud(dir.file("x.las"), good), cc::CloudIoError);
  EXPECT_THROW(cc::write_ply(dir.file("no/such/dir.ply"), good), cc::CloudIoError);
  std::ifstream in(path, std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), before);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

// ---- real files (data/fetch.sh) ---------------------------------------------------

TEST(CloudIoRealData, FilesFromDebianPackages) {
  const char* env = std::getenv("CHRONOSCAN_DATA_DIR");
  const std::filesystem::path root =
      env ? std::filesystem::path(env)
          : std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "data" /
                "cache";
  const auto real = root / "real";
  if (!std::filesystem::exists(real / "bunny00.off"))
    GTEST_SKIP() << "run data/fetch.sh to test on real files (" << real << ")";
  const auto bunny = cc::read_mesh((real / "bunny00.off").string());
  EXPECT_EQ(bunny.vertex_count(), 37706u);
  EXPECT_EQ(bunny.triangle_count(), 75408u);
  EXPECT_EQ(cc::read_point_cloud((real / "kitten.xyz").string()).size(), 5210u);
  const auto oni = cc::read_point_cloud((real / "oni.pwn").string());
  EXPECT_EQ(oni.size(), 1435u);
  EXPECT_TRUE(oni.has_normals());
  cc::ReadStats st;
  const auto table = cc::read_point_cloud((real / "table_scene_lms400.pcd").string(), &st);
  EXPECT_EQ(st.encoding, "binary_compressed");
  EXPECT_EQ(table.size() + st.nan_points_dropped, 460400u);
  EXPECT_EQ(table.validate(), "");
  ASSERT_EQ(table.extra.size(), 3u);  // intensity distance sid
  EXPECT_EQ(table.extra[0].name, "intensity");
  // Through PLY and back, exactly.
  expect_same(table,
              cc::parse_point_cloud(cc::encode_ply(table, cc::PlyEncoding::kBinaryLittleEndian),
                                    "ply", "table.ply"));
}
