// The chessboard's size, text form and geometry.
#include <gtest/gtest.h>

#include <limits>

#include "chronoscan/calib/chessboard.hpp"

namespace chronoscan::calib {
namespace {

TEST(Chessboard, ParsesBoardSizes) {
  struct Case {
    const char* text;
    int cols, rows;
  };
  const Case cases[] = {{"9x6", 9, 6}, {"6x9", 6, 9},         {"3x3", 3, 3},
                        {"9X6", 9, 6}, {"200x200", 200, 200}, {"012x07", 12, 7}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const ChessboardSpec b = parse_board_size(c.text);
    EXPECT_EQ(b.cols, c.cols);
    EXPECT_EQ(b.rows, c.rows);
    EXPECT_EQ(b.square_m, ChessboardSpec{}.square_m);  // only the size is parsed
    EXPECT_EQ(b.validate(), "");
  }
}

TEST(Chessboard, RefusesBadBoardSizes) {
  const char* bad[] = {"",      "9",
                       "x6",    "9x",
                       "0x6",   "9x0",
                       "9x6x2", "-1x5",
                       "5x-1",  "2x6",
                       "9x2",   "9 x 6",
                       " 9x6",  "9x6 ",
                       "+9x6",  "9x+6",
                       "9.0x6", "9,6",
                       "axb",   "201x6",
                       "9x201", "99999999999999999999x6",
                       "9x6\n", "x",
                       "9xx6"};
  for (const char* text : bad) {
    SCOPED_TRACE(std::string("'") + text + "'");
    try {
      parse_board_size(text, "--board");
      ADD_FAILURE() << "accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("--board: ", 0), 0u) << e.what();
    }
  }
  try {
    parse_board_size("7", "board_size");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("board_size"), std::string::npos);
  }
}

TEST(Chessboard, ValidateNamesTheField) {
  struct Case {
    const char* field;
    ChessboardSpec spec;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case cases[] = {
      {"cols", {2, 6, 0.08, 0.5}},          {"cols", {201, 6, 0.08, 0.5}},
      {"rows", {9, -1, 0.08, 0.5}},         {"rows", {9, 1000, 0.08, 0.5}},
      {"square_m", {9, 6, 0, 0.5}},         {"square_m", {9, 6, nan, 0.5}},
      {"square_m", {9, 6, -0.1, 0.5}},      {"margin_squares", {9, 6, 0.08, -0.5}},
      {"margin_squares", {9, 6, 0.08, nan}}};
  EXPECT_EQ(ChessboardSpec{}.validate(), "");
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    EXPECT_NE(c.spec.validate().find(std::string("ChessboardSpec.") + c.field), std::string::npos)
        << c.spec.validate();
  }
}

TEST(Chessboard, BoardPointsAreRowMajorOnTheSquareGrid) {
  ChessboardSpec b;
  b.cols = 4;
  b.rows = 3;
  b.square_m = 0.05;
  const auto points = board_points(b);
  ASSERT_EQ(points.size(), 12u);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      const Vec3& p = points[static_cast<std::size_t>(r * 4 + c)];
      EXPECT_DOUBLE_EQ(p.x(), 0.05 * c);
      EXPECT_DOUBLE_EQ(p.y(), 0.05 * r);
      EXPECT_EQ(p.z(), 0);
    }
  }
}

TEST(Chessboard, OutlineHoldsTheSquaresAndTheMargin) {
  struct Case {
    int cols, rows;
    double square_m, margin;
  };
  const Case cases[] = {{9, 6, 0.08, 0.5}, {4, 3, 0.1, 0}, {7, 5, 0.025, 2}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.cols) + "x" + std::to_string(c.rows));
    const ChessboardSpec b{c.cols, c.rows, c.square_m, c.margin};
    const auto o = board_outline(b);  // TL, TR, BR, BL
    const double width = (c.cols + 1 + 2 * c.margin) * c.square_m;
    const double height = (c.rows + 1 + 2 * c.margin) * c.square_m;
    EXPECT_NEAR((o[1] - o[0]).norm(), width, 1e-12);
    EXPECT_NEAR((o[2] - o[3]).norm(), width, 1e-12);
    EXPECT_NEAR((o[3] - o[0]).norm(), height, 1e-12);
    EXPECT_NEAR((o[2] - o[1]).norm(), height, 1e-12);
    EXPECT_LT(o[0].x(), o[1].x());  // x along a row
    EXPECT_LT(o[0].y(), o[3].y());  // y down the columns
    // Every inner corner is at least one square plus the margin inside the outline.
    for (const Vec3& p : board_points(b)) {
      EXPECT_GE(p.x() - o[0].x(), (1 + c.margin) * c.square_m - 1e-12);
      EXPECT_GE(o[2].x() - p.x(), (1 + c.margin) * c.square_m - 1e-12);
      EXPECT_GE(p.y() - o[0].y(), (1 + c.margin) * c.square_m - 1e-12);
      EXPECT_GE(o[2].y() - p.y(), (1 + c.margin) * c.square_m - 1e-12);
    }
    for (const Vec3& v : o) EXPECT_EQ(v.z(), 0);
  }
}

}  // namespace
}  // namespace chronoscan::calib
