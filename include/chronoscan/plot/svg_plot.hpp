// A small, dependency-free SVG writer for engineering line and scatter plots.
//
//   plot::Figure fig;
//   fig.title = "Offset estimate";
//   fig.x.label = "time [s]";
//   fig.y.label = "offset [us]";
//   fig.series.push_back({"MaxSep", t, offset_us});
//   write_file_atomically("offset.svg", plot::render_svg(fig));
//
// Data handling: a NaN or infinite x or y breaks a line (a gap) and is skipped for points;
// on a log axis non-positive values are treated the same way. Axis ranges not given are
// taken from the drawable data plus 5 % padding on each side (in log space for log axes).
// Series larger than kDecimateAbove points are thinned in pixel space without visible
// change: lines keep the first, last, lowest and highest sample of every pixel column (so
// spikes survive), points keep one sample per occupied pixel.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace chronoscan::plot {

/// Series with more drawable points than this are decimated (see the file comment).
inline constexpr std::size_t kDecimateAbove = 20000;

struct Series {
  std::string label;      ///< legend text; empty = not listed in the legend
  std::vector<double> x;  ///< empty = sample index 0, 1, 2, ...; otherwise same size as y
  std::vector<double> y;
  enum class Style {
    kLine,    ///< solid polyline
    kPoints,  ///< filled circles of point_radius
    kStep,    ///< "post" steps: y[i] holds from x[i] until x[i + 1]
    kDashed,  ///< dashed polyline
  } style = Style::kLine;
  std::string color;          ///< any SVG colour ("#0072B2", "red"); empty = palette
  double width = 1.5;         ///< line width [px]
  double point_radius = 1.5;  ///< circle radius for kPoints [px]
};

/// A full-height vertical line at x (an event, a window boundary, ...).
struct VerticalMarker {
  double x = 0;        ///< data units; skipped if outside the x range (never widens it)
  std::string label;   ///< drawn at the top of the line; may be empty
  std::string color;   ///< empty = dark grey
  bool dashed = true;  ///< dashed or solid line
};

struct Axis {
  std::string label;          ///< axis title, e.g. "offset [us]"
  bool log = false;           ///< base-10 logarithmic scale
  std::optional<double> min;  ///< fixed lower end; unset = data minimum - 5 % padding
  std::optional<double> max;  ///< fixed upper end; unset = data maximum + 5 % padding
};

struct Figure {
  std::string title;
  Axis x, y;
  std::vector<Series> series;
  std::vector<VerticalMarker> markers;
  int width = 900;     ///< [px], 100 .. 20000
  int height = 500;    ///< [px], 80 .. 20000
  bool legend = true;  ///< legend of the labelled series, in the emptiest corner
};

/// One complete SVG document (UTF-8 text) of a single figure.
/// Throws std::invalid_argument for a figure that cannot be drawn: x and y sizes of a
/// series differ; a size outside 100 x 80 .. 20000 x 20000 px or one leaving no room for
/// the plot area after titles and labels; a non-finite or negative line width or point
/// radius; a non-finite axis bound, min >= max, or a bound <= 0 on a log axis.
std::string render_svg(const Figure& figure);

/// The panels stacked top to bottom in one document (width = widest panel, height = sum
/// of heights). The plot areas of the panels share their left edge so that stacked time
/// axes line up. Throws std::invalid_argument for no panels or as the overload above.
std::string render_svg(const std::vector<Figure>& panels_stacked_vertically);

// ---- building blocks, exposed for tests ------------------------------------------------

/// Tick positions of one axis in data units, ascending, all within the requested range.
struct Ticks {
  std::vector<double> major;  ///< labelled ticks
  std::vector<double> minor;  ///< unlabelled ticks (log axes)
};

/// Multiples of the smallest step in {1, 2, 5} x 10^n that puts at most max_major ticks
/// in [lo, hi]. A degenerate range (hi - lo below 1e-12 x max(|lo|, |hi|), or below
/// 1e-290) gets the single tick (lo + hi) / 2. Throws std::invalid_argument unless lo <= hi are
/// finite and max_major >= 2.
Ticks linear_ticks(double lo, double hi, int max_major = 7);

/// Decades 10^k in [lo, hi] (every s-th decade, s in {1, 2, 3, 5, 10, 20, ...}, if more
/// than max_major fit) with minor ticks at 2..9 x 10^k, or at the skipped decades. A range
/// holding fewer than two decades is labelled at 1, 2, 5 x 10^k (minor: the other integer
/// multiples), or by linear_ticks() if that gives fewer than two labels. Throws
/// std::invalid_argument unless 0 < lo <= hi are finite and max_major >= 2.
Ticks log_ticks(double lo, double hi, int max_major = 8);

/// Labels for one axis's ticks, formatted together: plain decimals ("0.25", "1500") unless
/// the %g-style exponent form ("1e-06", "2.5e+09") is clearly shorter for the axis or all
/// values are below 1e-3 in magnitude; as few digits as tell the values apart, no trailing
/// zeros, and "0" for zero.
std::vector<std::string> format_tick_labels(const std::vector<double>& values);

/// The default colours: the Okabe-Ito colour-blind-safe palette, most legible first.
const std::vector<std::string>& default_palette();

}  // namespace chronoscan::plot
