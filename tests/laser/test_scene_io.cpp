// The scene text format: a documented example, format/parse round trips of random scenes,
// and a table of bad inputs whose errors must name the source and the line.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>

#include "chronoscan/laser/scene.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

cl::Scene random_scene(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-50, 50), pos(0.01, 5);
  cl::Scene s;
  s.name = "random scene " + std::to_string(seed);
  for (int i = 0; i < 3; ++i) {
    cl::Plane p;
    p.normal = cl::Vec3(u(rng), u(rng), u(rng)).normalized();
    p.offset = u(rng);
    s.planes.push_back(p);
  }
  for (int i = 0; i < 4; ++i)
    s.rectangles.push_back({cl::Vec3(u(rng), u(rng), u(rng)), cl::Vec3(u(rng), 0, u(rng)),
                            cl::Vec3(0, u(rng), u(rng))});
  for (int i = 0; i < 2; ++i)
    s.boxes.push_back(
        {cl::Vec3(u(rng), u(rng), u(rng)), cl::Vec3(pos(rng), pos(rng), pos(rng)), u(rng)});
  for (int i = 0; i < 5; ++i) {
    const double z = u(rng);
    s.cylinders.push_back({u(rng), u(rng), pos(rng), z, z + pos(rng)});
  }
  return s;
}

void expect_near(const cl::Vec3& a, const cl::Vec3& b, double tol) {
  EXPECT_LE((a - b).norm(), tol) << a.transpose() << " vs " << b.transpose();
}

std::string error_of(const std::string& text) {
  try {
    cl::parse_scene(text, "room.scene");
  } catch (const cl::SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SceneIo, DocumentedExample) {
  const char* text =
      "# the calibration room\n"
      "\n"
      "chronoscan-scene 1   # format and version\n"
      "name   calibration room  \n"
      "plane 0 0 2 0        # floor: normal normalised, d scaled with it\n"
      "plane 0 -3 0 -12\n"
      "rect 1 2 3  4 0 0  0 0 5\r\n"
      "box 0 5 0.5  1 2 0.5  30\n"
      "\tcylinder 2 3 0.1 0 +4.5e0\n";
  const cl::Scene s = cl::parse_scene(text, "doc");
  EXPECT_EQ(s.name, "calibration room");
  ASSERT_EQ(s.planes.size(), 2u);
  expect_near(s.planes[0].normal, cl::Vec3(0, 0, 1), 0);
  EXPECT_EQ(s.planes[0].offset, 0);
  expect_near(s.planes[1].normal, cl::Vec3(0, -1, 0), 0);
  EXPECT_EQ(s.planes[1].offset, -4);
  ASSERT_EQ(s.rectangles.size(), 1u);
  expect_near(s.rectangles[0].corner, cl::Vec3(1, 2, 3), 0);
  expect_near(s.rectangles[0].edge_u, cl::Vec3(4, 0, 0), 0);
  expect_near(s.rectangles[0].edge_v, cl::Vec3(0, 0, 5), 0);
  ASSERT_EQ(s.boxes.size(), 1u);
  expect_near(s.boxes[0].half_size, cl::Vec3(1, 2, 0.5), 0);
  EXPECT_EQ(s.boxes[0].yaw_deg, 30);
  ASSERT_EQ(s.cylinders.size(), 1u);
  EXPECT_EQ(s.cylinders[0].radius, 0.1);
  EXPECT_EQ(s.cylinders[0].z_max, 4.5);
  EXPECT_EQ(s.primitive_count(), 5u);
}

TEST(SceneIo, HeaderOnlyAndHugeNormals) {
  const cl::Scene empty = cl::parse_scene("chronoscan-scene 1", "e");
  EXPECT_EQ(empty.primitive_count(), 0u);
  EXPECT_EQ(empty.name, "");
  // Normalising must neither overflow nor underflow.
  const cl::Scene s = cl::parse_scene(
      "chronoscan-scene 1\nplane 1e300 1e300 0 1e300\nplane 0 3e-310 0 6e-310\n", "s");
  expect_near(s.planes[0].normal, cl::Vec3(1, 1, 0).normalized(), 1e-15);
  EXPECT_NEAR(s.planes[0].offset, std::sqrt(0.5), 1e-15);
  expect_near(s.planes[1].normal, cl::Vec3(0, 1, 0), 0);
  EXPECT_NEAR(s.planes[1].offset, 2, 1e-12);
}

TEST(SceneIo, FormatParseRoundTrips) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    const cl::Scene s = random_scene(seed);
    const std::string text = cl::format_scene(s);
    const cl::Scene b = cl::parse_scene(text, "rt");
    EXPECT_EQ(b.name, s.name);
    ASSERT_EQ(b.planes.size(), s.planes.size());
    ASSERT_EQ(b.rectangles.size(), s.rectangles.size());
    ASSERT_EQ(b.boxes.size(), s.boxes.size());
    ASSERT_EQ(b.cylinders.size(), s.cylinders.size());
    for (std::size_t i = 0; i < s.planes.size(); ++i) {
      expect_near(b.planes[i].normal, s.planes[i].normal, 1e-15);
      EXPECT_NEAR(b.planes[i].offset, s.planes[i].offset, 1e-13);
    }
    // Everything except normalised normals is exact at 17 digits.
    for (std::size_t i = 0; i < s.rectangles.size(); ++i) {
      EXPECT_EQ(b.rectangles[i].corner, s.rectangles[i].corner);
      EXPECT_EQ(b.rectangles[i].edge_u, s.rectangles[i].edge_u);
      EXPECT_EQ(b.rectangles[i].edge_v, s.rectangles[i].edge_v);
    }
    for (std::size_t i = 0; i < s.boxes.size(); ++i) {
      EXPECT_EQ(b.boxes[i].center, s.boxes[i].center);
      EXPECT_EQ(b.boxes[i].half_size, s.boxes[i].half_size);
      EXPECT_EQ(b.boxes[i].yaw_deg, s.boxes[i].yaw_deg);
    }
    for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
      EXPECT_EQ(b.cylinders[i].x, s.cylinders[i].x);
      EXPECT_EQ(b.cylinders[i].y, s.cylinders[i].y);
      EXPECT_EQ(b.cylinders[i].radius, s.cylinders[i].radius);
      EXPECT_EQ(b.cylinders[i].z_min, s.cylinders[i].z_min);
      EXPECT_EQ(b.cylinders[i].z_max, s.cylinders[i].z_max);
    }
  }
}

TEST(SceneIo, FormatKeepsTheNameOnOneLine) {
  cl::Scene s;
  s.name = "two\nlines # and a hash";
  const cl::Scene b = cl::parse_scene(cl::format_scene(s), "n");
  EXPECT_EQ(b.name, "two lines   and a hash");
  s.name = "";
  EXPECT_EQ(cl::format_scene(s), "chronoscan-scene 1\n");
}

TEST(SceneIo, ErrorsNameSourceAndLine) {
  const std::string h = "# comment\nchronoscan-scene 1\n";  // the header is line 2
  struct Case {
    std::string text;
    std::string where;  // "room.scene:LINE: "
    std::string what;
  } cases[] = {
      {"", "room.scene:1: ", "end of the file"},
      {"# only a comment\n\n", "room.scene:3: ", "end of the file"},
      {"plane 0 0 1 0\n", "room.scene:1: ", "expected the header"},
      {"chronoscan-scene\n", "room.scene:1: ", "expected the header"},
      {"chronoscan-scene 2\n", "room.scene:1: ", "version '2'"},
      {"chronoscan-scene 1 extra\n", "room.scene:1: ", "expected the header"},
      {h + "sphere 0 0 0 1\n", "room.scene:3: ", "unknown primitive 'sphere'"},
      {h + "name a\nname b\n", "room.scene:4: ", "name given twice"},
      {h + "plane 0 0 1\n", "room.scene:3: ", "plane expects 4 numbers, found 3"},
      {h + "plane 0 0 1 0 0\n", "room.scene:3: ", "plane expects 4 numbers, found 5"},
      {h + "\nplane 0 0 x 0\n", "room.scene:4: ", "plane: number 3: 'x' is not a number"},
      {h + "plane 0 0 1 1,5\n", "room.scene:3: ", "'1,5' is not a number"},
      {h + "plane 0 0 1 +-1\n", "room.scene:3: ", "'+-1' is not a number"},
      {h + "plane 0 0 nan 0\n", "room.scene:3: ", "'nan' is not finite"},
      {h + "plane 0 0 1 inf\n", "room.scene:3: ", "'inf' is not finite"},
      {h + "plane 0 0 1 1e999\n", "room.scene:3: ", "out of range"},
      {h + "plane 0 0 0 1\n", "room.scene:3: ", "plane: the normal is zero"},
      {h + "plane 1e-300 0 0 1e300\n", "room.scene:3: ", "overflows"},
      {h + "rect 0 0 0 0 0 0 0 1 0\n", "room.scene:3: ", "rect: edge u is zero"},
      {h + "rect 0 0 0 1 0 0 0 0 0\n", "room.scene:3: ", "rect: edge v is zero"},
      {h + "rect 0 0 0 1 2 3 -2 -4 -6\n", "room.scene:3: ", "rect: edges u and v are parallel"},
      {h + "rect 0 0 0 1 0 0 0 1\n", "room.scene:3: ", "rect expects 9 numbers"},
      {h + "box 0 0 0 1 0 1 0\n", "room.scene:3: ", "box: half sizes must be > 0"},
      {h + "box 0 0 0 1 1 -1 0\n", "room.scene:3: ", "box: half sizes must be > 0"},
      {h + "cylinder 0 0 0 0 1\n", "room.scene:3: ", "cylinder: radius must be > 0"},
      {h + "cylinder 0 0 1 2 2\n", "room.scene:3: ", "cylinder: z_min must be < z_max"},
      {h + "cylinder 0 0 1 2\n", "room.scene:3: ", "cylinder expects 5 numbers"},
      {h + "plane \x01\x02 0 1 0\n", "room.scene:3: ", "'\\x01\\x02' is not a number"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind(c.where, 0), 0u) << e;
    EXPECT_NE(e.find(c.what), std::string::npos) << e;
  }
}

TEST(SceneIo, PrimitiveLimit) {
  std::string text = "chronoscan-scene 1\n";
  for (int i = 0; i < 100000; ++i) text += "cylinder 0 0 1 0 1\n";
  EXPECT_EQ(cl::parse_scene(text, "big").primitive_count(), 100000u);
  text += "plane 0 0 1 0\n";
  const std::string e = error_of(text);
  EXPECT_EQ(e.rfind("room.scene:100002: ", 0), 0u) << e;
  EXPECT_NE(e.find("too many primitives"), std::string::npos) << e;
}

TEST(SceneIo, ReadScene) {
  chronoscan::testing::TempDir dir("scene");
  const std::string path = dir.file("s.scene");
  std::ofstream(path) << cl::format_scene(random_scene(9));
  EXPECT_EQ(cl::read_scene(path).primitive_count(), random_scene(9).primitive_count());
  try {
    cl::read_scene(dir.file("none.scene"));
    FAIL();
  } catch (const cl::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("none.scene"), std::string::npos);
  }
  std::ofstream(dir.file("bad.scene")) << "chronoscan-scene 1\nbox 1\n";
  try {
    cl::read_scene(dir.file("bad.scene"));
    FAIL();
  } catch (const cl::SceneError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir.file("bad.scene") + ":2: ", 0), 0u) << e.what();
  }
}
