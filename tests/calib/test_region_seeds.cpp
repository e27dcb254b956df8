// The region seeds file (thesis sec. 4.2.4, the user's rough seeds): parse_region_seeds,
// read_region_seeds and format_region_seeds.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "chronoscan/calib/target_image.hpp"

namespace cc = chronoscan::calib;

namespace {

TEST(RegionSeeds, ParsesBothLinesWithCommentsInAnyOrder) {
  const cc::RegionSeeds s = cc::parse_region_seeds(
      "# seeds of pose 3\n\n  back 12.5 -3 # on the board\r\nfront\t300 2.4e2\n", "s.txt");
  EXPECT_EQ(s.front, cc::Vec2(300, 240));
  EXPECT_EQ(s.back, cc::Vec2(12.5, -3));
}

TEST(RegionSeeds, RejectsBadLinesNamingFileAndLine) {
  struct Case {
    const char* text;
    const char* message;
  };
  const Case cases[] = {
      {"front 1 2\nback 3 4\nside 5 6\n",
       "s.txt:3: unknown keyword 'side' (expected front or back)"},
      {"FRONT 1 2\nback 3 4\n", "s.txt:1: unknown keyword 'FRONT' (expected front or back)"},
      {"front 1\nback 3 4\n", "s.txt:1: front expects 2 numbers (U V), found 1"},
      {"front 1 2\nback\n", "s.txt:2: back expects 2 numbers (U V), found 0"},
      {"front 1 2 3\nback 3 4\n", "s.txt:1: front expects 2 numbers (U V), found 3"},
      {"front 1 x\nback 3 4\n", "s.txt:1: front: 'x' is not a number"},
      {"front 1 2\nback 0x10 4\n", "s.txt:2: back: '0x10' is not a number"},
      {"front nan 2\nback 3 4\n", "s.txt:1: front: 'nan' is not finite"},
      {"front 1 2\nback 3 -inf\n", "s.txt:2: back: '-inf' is not finite"},
      {"front 1 2\nback 3 1e999\n", "s.txt:2: back: '1e999' is out of range"},
      {"front 1 2\n# again\nfront 3 4\nback 3 4\n", "s.txt:3: front given twice"},
      {"front 1 2\nback 3 4\nback 3 4\n", "s.txt:3: back given twice"},
      {"front 1 2\n", "s.txt: no 'back U V' line"},
      {"back 1 2\n", "s.txt: no 'front U V' line"},
      {"", "s.txt: no 'front U V' line"},
      {"# nothing\n", "s.txt: no 'front U V' line"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    try {
      cc::parse_region_seeds(c.text, "s.txt");
      ADD_FAILURE() << "no exception";
    } catch (const cc::CalibFileError& e) {
      EXPECT_EQ(std::string(e.what()), c.message);
    }
  }
}

TEST(RegionSeeds, FormatReadsBackExactly) {
  const cc::RegionSeeds s{cc::Vec2(0.1, 1.0 / 3), cc::Vec2(-2e-7, 639.5)};
  const cc::RegionSeeds b = cc::parse_region_seeds(cc::format_region_seeds(s), "again");
  EXPECT_EQ(b.front, s.front);
  EXPECT_EQ(b.back, s.back);
}

TEST(RegionSeeds, ReadsAFileAndNamesAMissingOne) {
  const std::string path = ::testing::TempDir() + "region_seeds_test.txt";
  {
    std::ofstream out(path);
    out << "front 10 20\nback 1 2\nbogus\n";
  }
  try {
    cc::read_region_seeds(path);
    ADD_FAILURE() << "no exception";
  } catch (const cc::CalibFileError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3: unknown keyword 'bogus' (expected front or back)");
  }
  {
    std::ofstream out(path);
    out << "front 10 20\nback 1 2\n";
  }
  EXPECT_EQ(cc::read_region_seeds(path).front, cc::Vec2(10, 20));
  std::remove(path.c_str());
  try {
    cc::read_region_seeds(path);
    ADD_FAILURE() << "no exception";
  } catch (const cc::CalibFileError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
