// A chessboard calibration board: `cols` x `rows` inner corners (OpenCV's patternSize, e.g.
// 9x6), squares of `square_m`. Board frame: origin at the first inner corner, x along a row
// (cols direction), y down the columns, z into the board (OpenCV's object-point convention,
// so solvePnP and calibrateCamera use board_points() unchanged). The printed board has a
// white margin of `margin_squares` around the (cols + 1) x (rows + 1) squares.
#pragma once

#include <string>
#include <vector>

#include "chronoscan/calib/target_model.hpp"

namespace chronoscan::calib {

struct ChessboardSpec {
  int cols = 9, rows = 6;       ///< inner corners
  double square_m = 0.08;       ///< square side, metres
  double margin_squares = 0.5;  ///< white border width, in squares

  std::string validate() const;  ///< empty, or names the field
};

/// "9x6" -> cols 9, rows 6; throws std::invalid_argument naming `field` otherwise.
ChessboardSpec parse_board_size(const std::string& text, const std::string& field = "--board");

/// Inner corners in the board frame, row-major (OpenCV's order).
std::vector<Vec3> board_points(const ChessboardSpec& board);
/// The board's outer rectangle (with margin) in the board frame: TL, TR, BR, BL.
std::array<Vec3, 4> board_outline(const ChessboardSpec& board);

}  // namespace chronoscan::calib
