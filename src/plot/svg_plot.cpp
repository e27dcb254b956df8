#include "chronoscan/plot/svg_plot.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <unordered_set>

namespace chronoscan::plot {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- look ---------------------------------------------------------------------------
constexpr const char* kFontFamily =
    "Helvetica, Arial, &apos;DejaVu Sans&apos;, &apos;Liberation Sans&apos;, sans-serif";
constexpr double kTickFontPx = 11;
constexpr double kLabelFontPx = 12.5;
constexpr double kTitleFontPx = 14;
constexpr double kLegendFontPx = 11;
constexpr double kMarkerFontPx = 10.5;
constexpr double kMajorTickPx = 5;
constexpr double kMinorTickPx = 3;
constexpr const char* kTextColor = "#222222";
constexpr const char* kAxisColor = "#444444";
constexpr const char* kMajorGridColor = "#e3e3e3";
constexpr const char* kMinorGridColor = "#f1f1f1";
constexpr const char* kMarkerColor = "#555555";
constexpr int kMaxSizePx = 20000;

// ---- numbers and text ---------------------------------------------------------------

/// Coordinates are clamped to this many pixels so that wild data cannot overflow the
/// arithmetic below; the plot area is at most kMaxSizePx, so clamped values are far away.
constexpr double kCoordLimitPx = 1e6;

double clamp_px(double v) {
  if (std::isnan(v)) return v;
  return std::clamp(v, -kCoordLimitPx, kCoordLimitPx);
}

/// Hundredths of a pixel, the resolution of every coordinate written.
long long centi(double v) { return std::llround(clamp_px(v) * 100.0); }

/// Appends v with at most two decimals and no trailing zeros ("12", "12.5", "-0.25").
void append_num(std::string& out, double v) {
  long long c = std::isfinite(v) ? centi(v) : 0;
  if (c < 0) {
    out += '-';
    c = -c;
  }
  out += std::to_string(c / 100);
  const int frac = static_cast<int>(c % 100);
  if (frac != 0) {
    out += '.';
    out += static_cast<char>('0' + frac / 10);
    if (frac % 10 != 0) out += static_cast<char>('0' + frac % 10);
  }
}

std::string num(double v) {
  std::string s;
  append_num(s, v);
  return s;
}

/// Appends text with XML's special characters escaped and the control characters that
/// XML 1.0 forbids dropped.
void append_escaped(std::string& out, std::string_view text) {
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        if (c >= 0x20 || ch == '\t' || ch == '\n' || ch == '\r') out += ch;
    }
  }
}

std::string escaped(std::string_view text) {
  std::string s;
  append_escaped(s, text);
  return s;
}

/// Rough advance width of UTF-8 text in a sans-serif face, for layout only.
double text_width(std::string_view text, double font_px) {
  double em = 0;
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c & 0xC0) == 0x80) continue;  // UTF-8 continuation byte
    if (std::string_view(" .,:;'!|ijlI").find(ch) != std::string_view::npos) {
      em += 0.28;
    } else if (std::string_view("-()[]{}ftr/").find(ch) != std::string_view::npos) {
      em += 0.36;
    } else if (ch == 'm' || ch == 'w' || ch == 'M' || ch == 'W') {
      em += 0.85;
    } else if (ch >= 'A' && ch <= 'Z') {
      em += 0.68;
    } else {
      em += 0.56;
    }
  }
  return em * font_px;
}

// ---- tick arithmetic ----------------------------------------------------------------

/// 10^e as exactly as a double allows (exact for |e| <= 22 in both directions).
double pow10(int e) {
  if (e >= 0) return std::pow(10.0, e);
  if (e >= -300) return 1.0 / std::pow(10.0, -e);
  return std::pow(10.0, e);
}

/// km x 10^e with a single rounding for negative e (3 x 10^-2 gives the double 0.03).
double scaled(double km, int e) { return e >= 0 ? km * pow10(e) : km / pow10(-e); }

long long floor_div(long long a, long long b) {
  long long q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

/// Shortest text of v with `fixed` or scientific notation that reads back within tol.
std::string shortest(double v, double tol, std::chars_format format) {
  if (v == 0) return "0";
  if (format == std::chars_format::fixed && std::abs(v) >= 1e17) return {};  // unusable
  char buf[400];
  for (int digits = 0; digits <= 17; ++digits) {
    const auto res = std::to_chars(buf, buf + sizeof buf, v, format, digits);
    if (res.ec != std::errc()) break;
    double back = 0;
    std::from_chars(buf, res.ptr, back);
    if (std::abs(back - v) <= tol) {
      std::string s(buf, res.ptr);
      // A value within tol of zero may print as "-0" or "-0.0": write it as "0".
      if (s.find_first_not_of("-0.") == std::string::npos) return "0";
      if (format == std::chars_format::fixed && s.find('.') != std::string::npos) {
        s.erase(s.find_last_not_of('0') + 1);
        if (s.back() == '.') s.pop_back();
      }
      return s;
    }
  }
  const auto res = std::to_chars(buf, buf + sizeof buf, v, format);
  return res.ec == std::errc() ? std::string(buf, res.ptr) : std::string();
}

// ---- scales -------------------------------------------------------------------------

struct Scale {
  bool log = false;
  double t0 = 0, t1 = 1;  ///< range ends in transformed units (log10 for log axes)
  double p0 = 0, p1 = 1;  ///< pixel positions of t0 and t1

  double transform(double v) const { return log ? std::log10(v) : v; }
  bool drawable(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double lo() const { return log ? std::pow(10.0, t0) : t0; }
  double hi() const { return log ? std::pow(10.0, t1) : t1; }
  double px(double v) const { return clamp_px(p0 + (transform(v) - t0) / (t1 - t0) * (p1 - p0)); }
};

struct Extent {
  double lo = kInf, hi = -kInf;
  void add(double t) {
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  bool any() const { return lo <= hi; }
};

/// Half-width of the range given to constant data (or a one-sided bound past the data).
double degenerate_half_width(const Scale& s, double t) {
  if (s.log) return 0.5;  // half a decade
  return t == 0 ? 1.0 : std::abs(t) * 0.1;
}

Scale resolve_scale(const Axis& axis, const Extent& data) {
  Scale s;
  s.log = axis.log;
  const bool has_min = axis.min.has_value();
  const bool has_max = axis.max.has_value();
  double t0 = has_min ? s.transform(*axis.min) : data.any() ? data.lo : 0.0;
  double t1 = has_max ? s.transform(*axis.max) : data.any() ? data.hi : 1.0;
  const double scale = std::max(std::abs(t0), std::abs(t1));
  if (!(t1 - t0 > scale * 1e-12) && !(has_min && has_max)) {
    if (has_min) {
      t1 = t0 + 2 * degenerate_half_width(s, t0);
    } else if (has_max) {
      t0 = t1 - 2 * degenerate_half_width(s, t1);
    } else {
      const double c = t0 / 2 + t1 / 2;
      const double half = degenerate_half_width(s, c);
      t0 = c - half;
      t1 = c + half;
    }
  } else {
    const double pad = 0.05 * (t1 / 2 - t0 / 2) * 2;
    if (!has_min) t0 -= pad;
    if (!has_max) t1 += pad;
  }
  // Keep the span finite for data near the limits of double.
  const double limit = s.log ? 300.0 : 1e300;
  s.t0 = std::clamp(t0, -limit, limit);
  s.t1 = std::clamp(t1, -limit, limit);
  if (!(s.t1 > s.t0)) s.t1 = s.t0 + 2 * degenerate_half_width(s, s.t0);  // both clamped
  return s;
}

// ---- geometry -----------------------------------------------------------------------

struct Pt {
  double x, y;
};
constexpr Pt kGap{kNaN, kNaN};
bool is_gap(const Pt& p) { return std::isnan(p.x); }

struct Rect {
  double x0, y0, x1, y1;
  bool contains(const Pt& p) const { return p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1; }
  Rect grown(double m) const { return {x0 - m, y0 - m, x1 + m, y1 + m}; }
};

/// Pixel positions of a series' drawable samples, one kGap between runs; step series get
/// the intermediate corner vertices. Counts the drawable samples into *drawable.
std::vector<Pt> project(const Series& s, const Scale& xs, const Scale& ys, std::size_t* drawable) {
  const bool step = s.style == Series::Style::kStep;
  std::vector<Pt> out;
  out.reserve(s.y.size() * (step ? 2 : 1));
  bool previous_valid = false;
  Pt previous{};
  for (std::size_t i = 0; i < s.y.size(); ++i) {
    const double xv = s.x.empty() ? static_cast<double>(i) : s.x[i];
    const double yv = s.y[i];
    if (!xs.drawable(xv) || !ys.drawable(yv)) {
      if (previous_valid) out.push_back(kGap);
      previous_valid = false;
      continue;
    }
    const Pt p{xs.px(xv), ys.px(yv)};
    ++*drawable;
    if (step && previous_valid) out.push_back({p.x, previous.y});
    out.push_back(p);
    previous = p;
    previous_valid = true;
  }
  return out;
}

/// Keeps, of every run of consecutive vertices in one pixel column, the first, the lowest,
/// the highest and the last (in their original order): identical to the eye, spikes kept.
std::vector<Pt> decimate_columns(const std::vector<Pt>& in) {
  std::vector<Pt> out;
  std::size_t i = 0;
  while (i < in.size()) {
    if (is_gap(in[i])) {
      out.push_back(in[i++]);
      continue;
    }
    const double column = std::floor(in[i].x);
    std::size_t j = i, lowest = i, highest = i;
    while (j < in.size() && !is_gap(in[j]) && std::floor(in[j].x) == column) {
      if (in[j].y < in[lowest].y) lowest = j;
      if (in[j].y > in[highest].y) highest = j;
      ++j;
    }
    std::size_t keep[4] = {i, lowest, highest, j - 1};
    std::sort(keep, keep + 4);
    const auto end = std::unique(keep, keep + 4);
    for (auto* k = keep; k != end; ++k) out.push_back(in[*k]);
    i = j;
  }
  return out;
}

/// Keeps the first point of every occupied square cell. The cell starts at the marker
/// radius (the kept discs then cover every dropped centre) and grows up to the diameter
/// while more than kDecimateAbove points remain, which bounds the output of dense clouds.
std::vector<Pt> thin_points(const std::vector<Pt>& in, double radius) {
  std::vector<Pt> out;
  for (double cell = std::max(0.5, radius);; cell *= 1.4) {
    out.clear();
    std::unordered_set<std::uint64_t> seen;
    for (const Pt& q : in) {
      const auto cx = static_cast<std::uint32_t>(static_cast<std::int32_t>(std::floor(q.x / cell)));
      const auto cy = static_cast<std::uint32_t>(static_cast<std::int32_t>(std::floor(q.y / cell)));
      if (seen.insert((static_cast<std::uint64_t>(cx) << 32) | cy).second) out.push_back(q);
    }
    if (out.size() <= kDecimateAbove || cell * 1.4 > 2 * std::max(0.5, radius)) return out;
  }
}

/// Liang-Barsky: clips segment a-b to r in place; false if nothing of it is inside.
bool clip_segment(Pt& a, Pt& b, const Rect& r) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  double u0 = 0, u1 = 1;
  const auto edge = [&](double p, double q) {
    if (p == 0) return q >= 0;
    const double u = q / p;
    if (p < 0) {
      if (u > u1) return false;
      u0 = std::max(u0, u);
    } else {
      if (u < u0) return false;
      u1 = std::min(u1, u);
    }
    return true;
  };
  if (!edge(-dx, a.x - r.x0) || !edge(dx, r.x1 - a.x) || !edge(-dy, a.y - r.y0) ||
      !edge(dy, r.y1 - a.y)) {
    return false;
  }
  const Pt start = a;
  if (u1 < 1) b = {start.x + u1 * dx, start.y + u1 * dy};
  if (u0 > 0) a = {start.x + u0 * dx, start.y + u0 * dy};
  return true;
}

/// Coarse occupancy of the plot area, to put the legend where it hides the least data.
class Occupancy {
 public:
  explicit Occupancy(const Rect& area)
      : area_(area),
        cols_(static_cast<int>((area.x1 - area.x0) / kCell) + 1),
        rows_(static_cast<int>((area.y1 - area.y0) / kCell) + 1),
        cells_(static_cast<std::size_t>(cols_) * static_cast<std::size_t>(rows_), 0) {}

  void mark(const Pt& p) {
    if (!area_.contains(p)) return;
    const int c = static_cast<int>((p.x - area_.x0) / kCell);
    const int r = static_cast<int>((p.y - area_.y0) / kCell);
    cells_[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(c)] = 1;
  }

  void mark_segment(const Pt& a, const Pt& b) {
    const double length = std::hypot(b.x - a.x, b.y - a.y);
    const int steps = std::min(1000, static_cast<int>(length / (kCell / 2)) + 1);
    for (int k = 0; k <= steps; ++k) {
      const double u = static_cast<double>(k) / steps;
      mark({a.x + u * (b.x - a.x), a.y + u * (b.y - a.y)});
    }
  }

  /// Occupied cells overlapping r.
  int count(const Rect& r) const {
    int n = 0;
    const int c0 = std::max(0, static_cast<int>((r.x0 - area_.x0) / kCell));
    const int c1 = std::min(cols_ - 1, static_cast<int>((r.x1 - area_.x0) / kCell));
    const int r0 = std::max(0, static_cast<int>((r.y0 - area_.y0) / kCell));
    const int r1 = std::min(rows_ - 1, static_cast<int>((r.y1 - area_.y0) / kCell));
    for (int row = r0; row <= r1; ++row) {
      for (int col = c0; col <= c1; ++col) {
        n += cells_[static_cast<std::size_t>(row) * static_cast<std::size_t>(cols_) +
                    static_cast<std::size_t>(col)];
      }
    }
    return n;
  }

 private:
  static constexpr double kCell = 6;  // px
  Rect area_;
  int cols_, rows_;
  std::vector<std::uint8_t> cells_;
};

// ---- layout -------------------------------------------------------------------------

struct Plan {
  const Figure* figure = nullptr;
  Scale xs, ys;
  Ticks xt, yt;
  std::vector<std::string> xlabels, ylabels;
  double left = 0, right = 0, top = 0, bottom = 0;  ///< plot area edges, panel coordinates
  double required_left = 0;
  std::size_t drawable = 0;  ///< drawable samples over all series
};

/// Snaps a coordinate to the middle of a device pixel so 1 px lines stay sharp.
double crisp(double v) { return std::floor(v) + 0.5; }

Ticks axis_ticks(const Scale& s, int max_major) {
  return s.log ? log_ticks(s.lo(), s.hi(), max_major) : linear_ticks(s.t0, s.t1, max_major);
}

double max_width(const std::vector<std::string>& labels, double font_px) {
  double w = 0;
  for (const auto& l : labels) w = std::max(w, text_width(l, font_px));
  return w;
}

double x_tick_label_baseline(const Plan& p) {
  return p.bottom + kMajorTickPx + 3 + 0.78 * kTickFontPx;
}

void validate(const Figure& f, std::size_t index) {
  const std::string where = "render_svg: panel " + std::to_string(index) + ": ";
  if (f.width < 100 || f.height < 80 || f.width > kMaxSizePx || f.height > kMaxSizePx) {
    throw std::invalid_argument(where + "size " + std::to_string(f.width) + " x " +
                                std::to_string(f.height) + " px is outside 100 x 80 .. " +
                                std::to_string(kMaxSizePx) + " px");
  }
  for (const auto& s : f.series) {
    const std::string name = where + "series '" + s.label + "': ";
    if (!s.x.empty() && s.x.size() != s.y.size()) {
      throw std::invalid_argument(name + "x has " + std::to_string(s.x.size()) +
                                  " values but y has " + std::to_string(s.y.size()));
    }
    if (!(std::isfinite(s.width) && s.width >= 0) ||
        !(std::isfinite(s.point_radius) && s.point_radius >= 0)) {
      throw std::invalid_argument(name + "width and point_radius must be finite and >= 0");
    }
  }
  for (const auto* axis : {&f.x, &f.y}) {
    const std::string name = where + (axis == &f.x ? "x" : "y") + " axis: ";
    for (const auto& bound : {axis->min, axis->max}) {
      if (bound && !std::isfinite(*bound)) throw std::invalid_argument(name + "bound not finite");
      if (bound && axis->log && !(*bound > 0)) {
        throw std::invalid_argument(name + "log axis bound must be > 0");
      }
    }
    if (axis->min && axis->max && !(*axis->min < *axis->max)) {
      throw std::invalid_argument(name + "min must be < max");
    }
  }
}

/// Everything that does not depend on the left margin: ranges, vertical layout, y ticks.
Plan plan_vertical(const Figure& f) {
  Plan p;
  p.figure = &f;
  Extent xe, ye;
  Scale probe_x, probe_y;
  probe_x.log = f.x.log;
  probe_y.log = f.y.log;
  for (const auto& s : f.series) {
    for (std::size_t i = 0; i < s.y.size(); ++i) {
      const double xv = s.x.empty() ? static_cast<double>(i) : s.x[i];
      if (!probe_x.drawable(xv) || !probe_y.drawable(s.y[i])) continue;
      xe.add(probe_x.transform(xv));
      ye.add(probe_y.transform(s.y[i]));
      ++p.drawable;
    }
  }
  p.xs = resolve_scale(f.x, xe);
  p.ys = resolve_scale(f.y, ye);

  p.top = f.title.empty() ? 14 : 12 + kTitleFontPx + 12;
  double bottom_margin = kMajorTickPx + 3 + kTickFontPx + 8;
  if (!f.x.label.empty()) bottom_margin += kLabelFontPx + 6;
  p.bottom = f.height - bottom_margin;
  p.top = crisp(p.top);
  p.bottom = crisp(p.bottom);
  if (p.bottom - p.top < 10) {
    throw std::invalid_argument("render_svg: height " + std::to_string(f.height) +
                                " px leaves no room for the plot area");
  }
  p.ys.p0 = p.bottom;
  p.ys.p1 = p.top;
  const int max_y = std::clamp(static_cast<int>((p.bottom - p.top) / 38) + 1, 2, 10);
  p.yt = axis_ticks(p.ys, max_y);
  p.ylabels = format_tick_labels(p.yt.major);
  p.required_left = 10 + max_width(p.ylabels, kTickFontPx) + 4 + kMajorTickPx;
  if (!f.y.label.empty()) p.required_left += kLabelFontPx + 8;
  return p;
}

void plan_horizontal(Plan& p, double left) {
  const Figure& f = *p.figure;
  p.left = crisp(left);
  double right_margin = 20;
  for (int pass = 0; pass < 2; ++pass) {
    p.right = crisp(f.width - right_margin);
    if (p.right - p.left < 10) {
      throw std::invalid_argument("render_svg: width " + std::to_string(f.width) +
                                  " px leaves no room for the plot area");
    }
    p.xs.p0 = p.left;
    p.xs.p1 = p.right;
    const double plot_w = p.right - p.left;
    // As many ticks as fit with neighbouring labels comfortably apart.
    for (int max_x = std::clamp(static_cast<int>(plot_w / 45), 2, 12);; --max_x) {
      p.xt = axis_ticks(p.xs, max_x);
      p.xlabels = format_tick_labels(p.xt.major);
      bool fits = true;
      for (std::size_t i = 1; i < p.xt.major.size() && fits; ++i) {
        const double gap = std::abs(p.xs.px(p.xt.major[i]) - p.xs.px(p.xt.major[i - 1]));
        const double half_widths =
            (text_width(p.xlabels[i], kTickFontPx) + text_width(p.xlabels[i - 1], kTickFontPx)) / 2;
        fits = gap >= half_widths + 14;
      }
      if (fits || max_x == 2) break;
    }
    if (p.xt.major.empty()) break;
    // Let the last label stick out of the plot area but not off the figure.
    const double half = text_width(p.xlabels.back(), kTickFontPx) / 2;
    const double overhang = p.xs.px(p.xt.major.back()) + half - (f.width - 4);
    if (!(overhang > 0.5)) break;
    right_margin += overhang;
  }
}

// ---- drawing ------------------------------------------------------------------------

struct SeriesPaint {
  std::string color;
  const Series* series = nullptr;
};

void append_text(std::string& out, double x, double y, std::string_view text, const char* anchor,
                 std::string_view extra = {}) {
  out += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\"";
  if (anchor != nullptr) out += std::string(" text-anchor=\"") + anchor + "\"";
  if (!extra.empty()) {
    out += ' ';
    out += extra;
  }
  out += '>';
  append_escaped(out, text);
  out += "</text>\n";
}

std::string dash_array(double width) {
  const double w = std::max(width, 1.0);
  return num(4 * w) + " " + num(2.5 * w);
}

/// Polyline path data, clipped to `clip`, one subpath per visible run.
std::string polyline_path(const std::vector<Pt>& pts, const Rect& clip, Occupancy& occupancy) {
  std::string d;
  bool open = false;        // the pen sits at the unclipped end of the previous segment
  bool after_move = false;  // the next vertex needs the "L" command letter
  long long last_x = 0, last_y = 0;
  const auto vertex = [&](const Pt& p, bool move) {
    const long long cx = centi(p.x), cy = centi(p.y);
    if (!move && cx == last_x && cy == last_y) return;  // invisible at 0.01 px
    if (move) {
      d += 'M';
      after_move = true;
    } else {
      d += after_move ? 'L' : ' ';
      after_move = false;
    }
    append_num(d, p.x);
    d += ' ';
    append_num(d, p.y);
    last_x = cx;
    last_y = cy;
  };
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const Pt& a = pts[i - 1];
    const Pt& b = pts[i];
    if (is_gap(a) || is_gap(b)) {
      open = false;
      continue;
    }
    Pt ca = a, cb = b;
    if (!clip_segment(ca, cb, clip)) {
      open = false;
      continue;
    }
    const bool start_clipped = ca.x != a.x || ca.y != a.y;
    if (!open || start_clipped) vertex(ca, true);
    vertex(cb, false);
    occupancy.mark_segment(ca, cb);
    open = cb.x == b.x && cb.y == b.y;
  }
  return d;
}

void draw_series(std::string& out, const Plan& p, const Series& s, const std::string& color,
                 Occupancy& occupancy) {
  std::size_t drawable = 0;
  std::vector<Pt> pts = project(s, p.xs, p.ys, &drawable);
  if (drawable == 0) return;
  const Rect area{p.left, p.top, p.right, p.bottom};

  if (s.style == Series::Style::kPoints) {
    const Rect visible = area.grown(s.point_radius + 1);
    std::vector<Pt> kept;
    for (const Pt& q : pts) {
      if (!is_gap(q) && visible.contains(q)) kept.push_back(q);
    }
    if (kept.size() > kDecimateAbove) kept = thin_points(kept, s.point_radius);
    out += "<g class=\"series\" fill=\"" + escaped(color) + "\">\n";
    const std::string r = num(s.point_radius);
    for (const Pt& q : kept) {
      out += "<circle cx=\"";
      append_num(out, q.x);
      out += "\" cy=\"";
      append_num(out, q.y);
      out += "\" r=\"" + r + "\"/>\n";
      occupancy.mark(q);
    }
    out += "</g>\n";
    return;
  }

  if (drawable > kDecimateAbove) pts = decimate_columns(pts);
  const std::string d = polyline_path(pts, area.grown(s.width + 2), occupancy);
  out += "<path class=\"series\" fill=\"none\" stroke=\"" + escaped(color) + "\" stroke-width=\"" +
         num(s.width) + "\" stroke-linejoin=\"round\"";
  if (s.style == Series::Style::kDashed) {
    out += " stroke-linecap=\"butt\" stroke-dasharray=\"" + dash_array(s.width) + "\"";
  } else {
    out += " stroke-linecap=\"round\"";
  }
  out += " d=\"" + d + "\"/>\n";
}

void draw_legend(std::string& out, const Plan& p, const std::vector<SeriesPaint>& styles,
                 const Occupancy& occupancy) {
  std::vector<const SeriesPaint*> entries;
  for (const auto& st : styles) {
    if (!st.series->label.empty()) entries.push_back(&st);
  }
  if (entries.empty()) return;
  constexpr double kPad = 7, kRow = 16, kSample = 24, kGapPx = 6, kInset = 8;
  double text_w = 0;
  for (const auto* e : entries)
    text_w = std::max(text_w, text_width(e->series->label, kLegendFontPx));
  const double w = kPad + kSample + kGapPx + text_w + kPad;
  const double h = 2 * kPad + static_cast<double>(entries.size()) * kRow - (kRow - kLegendFontPx);
  // Candidate corners in order of preference; take the one covering the least data.
  const Rect corners[] = {
      {p.right - kInset - w, p.top + kInset, p.right - kInset, p.top + kInset + h},
      {p.left + kInset, p.top + kInset, p.left + kInset + w, p.top + kInset + h},
      {p.right - kInset - w, p.bottom - kInset - h, p.right - kInset, p.bottom - kInset},
      {p.left + kInset, p.bottom - kInset - h, p.left + kInset + w, p.bottom - kInset},
  };
  const Rect* best = &corners[0];
  int best_count = occupancy.count(*best);
  for (const auto& c : corners) {
    const int n = occupancy.count(c);
    if (n < best_count) {
      best = &c;
      best_count = n;
    }
  }
  const double x0 = std::round(best->x0) + 0.5, y0 = std::round(best->y0) + 0.5;
  out += "<g class=\"legend\" font-size=\"" + num(kLegendFontPx) + "\">\n";
  out += "<rect x=\"" + num(x0) + "\" y=\"" + num(y0) + "\" width=\"" + num(std::round(w)) +
         "\" height=\"" + num(std::round(h)) +
         "\" rx=\"2\" fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#c8c8c8\"/>\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Series& s = *entries[i]->series;
    const std::string color = escaped(entries[i]->color);
    const double cy = y0 + kPad + kLegendFontPx / 2 + static_cast<double>(i) * kRow;
    const double sx = x0 + kPad;
    if (s.style == Series::Style::kPoints) {
      const double r = std::max(s.point_radius, 2.5);
      out += "<circle cx=\"" + num(sx + kSample / 2) + "\" cy=\"" + num(cy) + "\" r=\"" + num(r) +
             "\" fill=\"" + color + "\"/>\n";
    } else {
      std::string d = "M" + num(sx) + " " + num(cy) + "H" + num(sx + kSample);
      if (s.style == Series::Style::kStep) {
        d = "M" + num(sx) + " " + num(cy + 3) + "H" + num(sx + kSample / 2) + "V" + num(cy - 3) +
            "H" + num(sx + kSample);
      }
      out += "<path fill=\"none\" stroke=\"" + color + "\" stroke-width=\"" +
             num(std::clamp(s.width, 1.0, 4.0)) + "\"";
      if (s.style == Series::Style::kDashed) {
        out += " stroke-dasharray=\"" + dash_array(std::min(s.width, 1.5)) + "\"";
      }
      out += " d=\"" + d + "\"/>\n";
    }
    append_text(out, sx + kSample + kGapPx, cy + 0.36 * kLegendFontPx, s.label, nullptr,
                std::string("fill=\"") + kTextColor + "\"");
  }
  out += "</g>\n";
}

void draw_panel(std::string& out, const Plan& p, const std::string& clip_id) {
  const Figure& f = *p.figure;
  const Rect area{p.left, p.top, p.right, p.bottom};
  const std::string L = num(p.left), R = num(p.right), T = num(p.top), B = num(p.bottom);

  out += "<clipPath id=\"" + clip_id + "\"><rect x=\"" + L + "\" y=\"" + T + "\" width=\"" +
         num(p.right - p.left) + "\" height=\"" + num(p.bottom - p.top) + "\"/></clipPath>\n";

  // Grid: minor lines first so major ones draw over them.
  const auto grid = [&](const std::vector<double>& xs, const std::vector<double>& ys,
                        const char* color) {
    std::string d;
    for (const double v : xs) {
      const double x = crisp(p.xs.px(v));
      if (x <= p.left + 0.5 || x >= p.right - 0.5) continue;
      d += "M" + num(x) + " " + T + "V" + B;
    }
    for (const double v : ys) {
      const double y = crisp(p.ys.px(v));
      if (y <= p.top + 0.5 || y >= p.bottom - 0.5) continue;
      d += "M" + L + " " + num(y) + "H" + R;
    }
    if (!d.empty()) {
      out += std::string("<path class=\"grid\" fill=\"none\" stroke=\"") + color +
             "\" stroke-width=\"1\" shape-rendering=\"crispEdges\" d=\"" + d + "\"/>\n";
    }
  };
  grid(p.xt.minor, p.yt.minor, kMinorGridColor);
  grid(p.xt.major, p.yt.major, kMajorGridColor);

  // Data, clipped to the plot area.
  Occupancy occupancy(area);
  std::vector<SeriesPaint> styles;
  const auto& palette = default_palette();
  for (std::size_t i = 0; i < f.series.size(); ++i) {
    const Series& s = f.series[i];
    styles.push_back({s.color.empty() ? palette[i % palette.size()] : s.color, &s});
  }
  out += "<g clip-path=\"url(#" + clip_id + ")\">\n";
  for (const auto& st : styles) draw_series(out, p, *st.series, st.color, occupancy);
  out += "</g>\n";

  // Vertical markers.
  for (const auto& m : f.markers) {
    if (!p.xs.drawable(m.x)) continue;
    const double x = p.xs.px(m.x);
    if (x < p.left - 0.01 || x > p.right + 0.01) continue;
    const std::string color = escaped(m.color.empty() ? kMarkerColor : m.color);
    out += "<path class=\"marker\" fill=\"none\" stroke=\"" + color + "\" stroke-width=\"1.2\"";
    if (m.dashed) out += " stroke-dasharray=\"5 3\"";
    out += " d=\"M" + num(x) + " " + T + "V" + B + "\"/>\n";
    occupancy.mark_segment({x, p.top}, {x, p.bottom});
    if (!m.label.empty()) {
      const double w = text_width(m.label, kMarkerFontPx);
      const bool flip = x + 4 + w > p.right - 2;
      append_text(out, flip ? x - 4 : x + 4, p.top + 4 + 0.8 * kMarkerFontPx, m.label,
                  flip ? "end" : nullptr,
                  "font-size=\"" + num(kMarkerFontPx) + "\" fill=\"" + color +
                      "\" stroke=\"#ffffff\" stroke-width=\"3\" stroke-linejoin=\"round\" "
                      "paint-order=\"stroke\"");
    }
  }

  // Frame, tick marks and tick labels.
  out += std::string("<rect class=\"frame\" x=\"") + L + "\" y=\"" + T + "\" width=\"" +
         num(p.right - p.left) + "\" height=\"" + num(p.bottom - p.top) +
         "\" fill=\"none\" stroke=\"" + kAxisColor + "\" stroke-width=\"1\"/>\n";
  std::string d;
  const auto x_tick = [&](double v, double len) {
    const double x = crisp(p.xs.px(v));
    if (x < p.left - 0.5 || x > p.right + 0.5) return;
    d += "M" + num(x) + " " + B + "v" + num(len);
  };
  const auto y_tick = [&](double v, double len) {
    const double y = crisp(p.ys.px(v));
    if (y < p.top - 0.5 || y > p.bottom + 0.5) return;
    d += "M" + L + " " + num(y) + "h" + num(-len);
  };
  for (const double v : p.xt.major) x_tick(v, kMajorTickPx);
  for (const double v : p.xt.minor) x_tick(v, kMinorTickPx);
  for (const double v : p.yt.major) y_tick(v, kMajorTickPx);
  for (const double v : p.yt.minor) y_tick(v, kMinorTickPx);
  if (!d.empty()) {
    out += std::string("<path class=\"ticks\" fill=\"none\" stroke=\"") + kAxisColor +
           "\" stroke-width=\"1\" shape-rendering=\"crispEdges\" d=\"" + d + "\"/>\n";
  }
  out += std::string("<g class=\"tick-labels\" font-size=\"") + num(kTickFontPx) + "\" fill=\"" +
         kTextColor + "\">\n";
  for (std::size_t i = 0; i < p.xt.major.size(); ++i) {
    append_text(out, crisp(p.xs.px(p.xt.major[i])), x_tick_label_baseline(p), p.xlabels[i],
                "middle");
  }
  for (std::size_t i = 0; i < p.yt.major.size(); ++i) {
    append_text(out, p.left - kMajorTickPx - 3, crisp(p.ys.px(p.yt.major[i])) + 0.36 * kTickFontPx,
                p.ylabels[i], "end");
  }
  out += "</g>\n";

  // Axis titles and the figure title.
  const double mid_x = (p.left + p.right) / 2;
  const std::string label_attrs =
      "font-size=\"" + num(kLabelFontPx) + "\" fill=\"" + kTextColor + "\"";
  if (!f.x.label.empty()) {
    append_text(out, mid_x, x_tick_label_baseline(p) + 0.3 * kTickFontPx + 6 + 0.8 * kLabelFontPx,
                f.x.label, "middle", label_attrs);
  }
  if (!f.y.label.empty()) {
    const double x = 8 + 0.8 * kLabelFontPx, y = (p.top + p.bottom) / 2;
    append_text(out, x, y, f.y.label, "middle",
                label_attrs + " transform=\"rotate(-90 " + num(x) + " " + num(y) + ")\"");
  }
  if (!f.title.empty()) {
    append_text(out, mid_x, 12 + 0.8 * kTitleFontPx, f.title, "middle",
                "font-size=\"" + num(kTitleFontPx) + "\" font-weight=\"600\" fill=\"#111111\"");
  }

  if (p.drawable == 0) {
    append_text(out, mid_x, (p.top + p.bottom) / 2 + 0.36 * kLabelFontPx, "no data", "middle",
                "class=\"no-data\" font-size=\"" + num(kLabelFontPx) +
                    "\" font-style=\"italic\" fill=\"#888888\"");
  } else if (f.legend) {
    draw_legend(out, p, styles, occupancy);
  }
}

/// A short id prefix derived from the content, so that several plots inlined in one HTML
/// page are unlikely to share clip-path ids.
std::string id_prefix(const std::vector<Figure>& panels) {
  std::uint32_t h = 2166136261u;
  const auto mix = [&](std::string_view s) {
    for (const char c : s) h = (h ^ static_cast<unsigned char>(c)) * 16777619u;
    h = (h ^ 0xffu) * 16777619u;
  };
  for (const auto& f : panels) {
    mix(f.title);
    mix(f.x.label);
    mix(f.y.label);
    for (const auto& s : f.series) {
      mix(s.label);
      mix(std::to_string(s.y.size()));
    }
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id = "cs";
  for (int shift = 28; shift >= 0; shift -= 4) id += kHex[(h >> shift) & 0xf];
  return id;
}

}  // namespace

// ---- public -------------------------------------------------------------------------

const std::vector<std::string>& default_palette() {
  // Okabe & Ito (2008), ordered for contrast against white; yellow last.
  static const std::vector<std::string> kPalette = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                                    "#E69F00", "#56B4E9", "#000000", "#F0E442"};
  return kPalette;
}

Ticks linear_ticks(double lo, double hi, int max_major) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo <= hi)) {
    throw std::invalid_argument("linear_ticks: need finite lo <= hi");
  }
  if (max_major < 2) throw std::invalid_argument("linear_ticks: max_major must be >= 2");
  Ticks t;
  const double span = hi - lo;
  if (!std::isfinite(span)) {  // only near +-DBL_MAX: tick the halved range and scale back
    t = linear_ticks(lo / 2, hi / 2, max_major);
    for (double& v : t.major) v *= 2;
    return t;
  }
  // Degenerate: too narrow to tell ticks apart, or so narrow (subnormal) that the steps
  // themselves would not be representable.
  if (!(span > std::max(std::abs(lo), std::abs(hi)) * 1e-12) || span < 1e-290) {
    t.major.push_back(lo / 2 + hi / 2);
    return t;
  }
  // Start from a step certainly too fine and take the first that fits.
  for (int e = static_cast<int>(std::floor(std::log10(span / max_major))) - 1;; ++e) {
    for (const int m : {1, 2, 5}) {
      const double step = scaled(m, e);
      const double k0 = std::ceil(lo / step - 1e-9);
      const double k1 = std::floor(hi / step + 1e-9);
      if (k1 - k0 + 1 > max_major) continue;
      for (auto k = static_cast<long long>(k0); k <= static_cast<long long>(k1); ++k) {
        t.major.push_back(scaled(static_cast<double>(k) * m, e));
      }
      return t;
    }
  }
}

Ticks log_ticks(double lo, double hi, int max_major) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo > 0) || !(lo <= hi)) {
    throw std::invalid_argument("log_ticks: need finite 0 < lo <= hi");
  }
  if (max_major < 2) throw std::invalid_argument("log_ticks: max_major must be >= 2");
  const int k0 = static_cast<int>(std::ceil(std::log10(lo) - 1e-9));
  const int k1 = static_cast<int>(std::floor(std::log10(hi) + 1e-9));
  const auto in_range = [&](double v) { return v >= lo * (1 - 1e-12) && v <= hi * (1 + 1e-12); };
  if (k1 - k0 + 1 < 2) {
    // Less than two decades: label 1, 2 and 5 x 10^k if that gives at least two ticks,
    // with the other integer multiples as minor ticks; else the range is nearly linear.
    Ticks t;
    for (int k = k0 - 1; k <= k1; ++k) {
      for (int m = 1; m <= 9; ++m) {
        const double v = scaled(m, k);
        if (!in_range(v)) continue;
        (m == 1 || m == 2 || m == 5 ? t.major : t.minor).push_back(v);
      }
    }
    if (t.major.size() >= 2 && t.major.size() <= static_cast<std::size_t>(max_major)) return t;
    t = linear_ticks(lo, hi, max_major);
    t.major.erase(std::remove_if(t.major.begin(), t.major.end(), [](double v) { return v <= 0; }),
                  t.major.end());
    return t;
  }
  // Label every stride-th decade, stride in 1, 2, 3, 5, 10, 20, 30, 50, ...
  long long stride = 1;
  for (long long scale = 1;; scale *= 10) {
    bool found = false;
    for (const long long s : {1LL, 2LL, 3LL, 5LL}) {
      stride = s * scale;
      if (floor_div(k1, stride) - floor_div(k0 - 1, stride) <= max_major) {
        found = true;
        break;
      }
    }
    if (found) break;
  }
  Ticks t;
  for (int k = k0; k <= k1; ++k) {
    const double decade = pow10(k);
    if (k % stride == 0) {
      t.major.push_back(decade);
    } else if (in_range(decade)) {
      t.minor.push_back(decade);
    }
  }
  if (stride == 1) {
    for (int k = k0 - 1; k <= k1; ++k) {
      for (int m = 2; m <= 9; ++m) {
        const double v = scaled(m, k);
        if (in_range(v)) t.minor.push_back(v);
      }
    }
  }
  return t;
}

std::vector<std::string> format_tick_labels(const std::vector<double>& values) {
  std::vector<double> sorted;
  for (const double v : values) {
    if (std::isfinite(v)) sorted.push_back(v);
  }
  std::sort(sorted.begin(), sorted.end());
  double gap = kInf, magnitude = 0;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    magnitude = std::max(magnitude, std::abs(sorted[i]));
    if (i > 0 && sorted[i] > sorted[i - 1]) gap = std::min(gap, sorted[i] - sorted[i - 1]);
  }
  // Digits enough to tell neighbours apart; at least 9 significant for a lone value.
  double tol = std::isfinite(gap) ? gap * 1e-6 : magnitude * 1e-9;
  tol = std::max(tol, magnitude * 1e-15);

  std::vector<std::string> fixed, sci;
  std::size_t fixed_len = 0, sci_len = 0;
  for (const double v : values) {
    if (!std::isfinite(v)) {
      fixed.emplace_back(std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf");
      sci.push_back(fixed.back());
      continue;
    }
    fixed.push_back(shortest(v, tol, std::chars_format::fixed));
    sci.push_back(shortest(v, tol, std::chars_format::scientific));
    fixed_len = std::max(fixed_len, fixed.back().empty() ? std::size_t{1000} : fixed.back().size());
    sci_len = std::max(sci_len, sci.back().size());
  }
  // Exponents when clearly shorter, and always for all-tiny values (0.000015 is hard to
  // read); never just because values are large (1700000002 reads better than 1.700000002e+09).
  const bool tiny = magnitude > 0 && magnitude < 1e-3;
  return sci_len + 1 < fixed_len || tiny ? sci : fixed;
}

std::string render_svg(const Figure& figure) { return render_svg(std::vector<Figure>{figure}); }

std::string render_svg(const std::vector<Figure>& panels) {
  if (panels.empty()) throw std::invalid_argument("render_svg: no panels");
  for (std::size_t i = 0; i < panels.size(); ++i) validate(panels[i], i);

  std::vector<Plan> plans;
  plans.reserve(panels.size());
  double left = 0;
  int width = 0, height = 0;
  for (const auto& f : panels) {
    plans.push_back(plan_vertical(f));
    left = std::max(left, plans.back().required_left);
    width = std::max(width, f.width);
    height += f.height;
  }
  for (auto& p : plans) plan_horizontal(p, left);

  std::string out;
  out.reserve(16384);
  const std::string w = std::to_string(width), h = std::to_string(height);
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + w + "\" height=\"" +
         h + "\" viewBox=\"0 0 " + w + " " + h + "\" font-family=\"" + kFontFamily + "\">\n";
  if (!panels.front().title.empty()) {
    out += "<title>" + escaped(panels.front().title) + "</title>\n";
  }
  out += "<rect width=\"" + w + "\" height=\"" + h + "\" fill=\"#ffffff\"/>\n";
  const std::string prefix = id_prefix(panels);
  int y = 0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    out += "<g class=\"panel\" transform=\"translate(0 " + std::to_string(y) + ")\">\n";
    draw_panel(out, plans[i], prefix + "-clip" + std::to_string(i));
    out += "</g>\n";
    y += panels[i].height;
  }
  out += "</svg>\n";
  return out;
}

}  // namespace chronoscan::plot
