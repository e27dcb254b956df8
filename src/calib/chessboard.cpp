// The chessboard calibration board: its size, text form and geometry (board frame of
// chessboard.hpp, OpenCV's object-point convention).
#include "chronoscan/calib/chessboard.hpp"

#include <cmath>
#include <stdexcept>

#include "chronoscan/common/text.hpp"

namespace chronoscan::calib {

namespace {
constexpr int kMaxCorners = 200;  // per side; a larger board is a typo, not a board
}  // namespace

std::string ChessboardSpec::validate() const {
  if (cols < 3 || cols > kMaxCorners) return "ChessboardSpec.cols must be in 3 .. 200";
  if (rows < 3 || rows > kMaxCorners) return "ChessboardSpec.rows must be in 3 .. 200";
  if (!std::isfinite(square_m) || square_m <= 0) return "ChessboardSpec.square_m must be > 0";
  if (!std::isfinite(margin_squares) || margin_squares < 0) {
    return "ChessboardSpec.margin_squares must be >= 0";
  }
  return "";
}

ChessboardSpec parse_board_size(const std::string& text, const std::string& field) {
  const auto fail = [&]() -> ChessboardSpec {
    throw std::invalid_argument(field + ": " + common::quote(text) +
                                " is not COLSxROWS inner corners (e.g. 9x6, each 3 .. 200)");
  };
  const std::size_t x = text.find_first_of("xX");
  if (x == std::string::npos || text.find_first_of("xX", x + 1) != std::string::npos) {
    return fail();
  }
  const std::string_view view(text);
  const auto cols = common::parse_uint(view.substr(0, x));
  const auto rows = common::parse_uint(view.substr(x + 1));
  // parse_uint accepts a leading '+'; a board size is plain digits.
  if (!cols || !rows || view.substr(0, x).find('+') != std::string_view::npos ||
      view.substr(x + 1).find('+') != std::string_view::npos) {
    return fail();
  }
  if (*cols > static_cast<std::uint64_t>(kMaxCorners) ||
      *rows > static_cast<std::uint64_t>(kMaxCorners)) {
    return fail();
  }
  ChessboardSpec board;
  board.cols = static_cast<int>(*cols);
  board.rows = static_cast<int>(*rows);
  if (!board.validate().empty()) return fail();
  return board;
}

std::vector<Vec3> board_points(const ChessboardSpec& board) {
  std::vector<Vec3> points;
  if (board.cols <= 0 || board.rows <= 0) return points;
  points.reserve(static_cast<std::size_t>(board.cols) * static_cast<std::size_t>(board.rows));
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      points.emplace_back(c * board.square_m, r * board.square_m, 0.0);
    }
  }
  return points;
}

std::array<Vec3, 4> board_outline(const ChessboardSpec& board) {
  // The squares span [-1, cols] x [-1, rows] squares around the inner corners.
  const double s = board.square_m, m = board.margin_squares;
  const double x0 = -(1 + m) * s, x1 = (board.cols + m) * s;
  const double y0 = -(1 + m) * s, y1 = (board.rows + m) * s;
  return {Vec3(x0, y0, 0), Vec3(x1, y0, 0), Vec3(x1, y1, 0), Vec3(x0, y1, 0)};
}

}  // namespace chronoscan::calib
