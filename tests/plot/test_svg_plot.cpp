#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/plot/svg_plot.hpp"

namespace plot = chronoscan::plot;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- a tiny XML well-formedness checker ------------------------------------------------

/// Empty if `text` (character data or an attribute value) has no raw '<' and only the
/// predefined or numeric entities; else what is wrong.
std::string check_char_data(std::string_view text) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    if (text[k] == '<') return "raw '<' in character data";
    if (text[k] != '&') continue;
    const auto semi = text.find(';', k);
    if (semi == std::string_view::npos) return "unterminated entity";
    const auto name = text.substr(k + 1, semi - k - 1);
    const bool numeric = name.size() > 1 && name[0] == '#';
    if (!numeric && name != "amp" && name != "lt" && name != "gt" && name != "quot" &&
        name != "apos") {
      return "unknown entity &" + std::string(name) + ";";
    }
  }
  return {};
}

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == ':' || c == '-' ||
         c == '.';
}

/// Empty if `doc` is a well-formed XML document (one root, balanced and properly nested
/// tags, quoted unique attributes, escaped text); else a description of the first problem.
std::string check_xml(const std::string& doc) {
  std::vector<std::string> stack;
  bool root_done = false, root_seen = false;
  std::size_t i = 0;
  const auto at = [&](std::size_t pos) { return " at offset " + std::to_string(pos); };
  while (i < doc.size()) {
    const auto lt = doc.find('<', i);
    const std::string_view text(doc.data() + i, (lt == std::string::npos ? doc.size() : lt) - i);
    if (auto e = check_char_data(text); !e.empty()) return e + at(i);
    if (stack.empty() && text.find_first_not_of(" \t\r\n") != std::string_view::npos) {
      return "text outside the root element" + at(i);
    }
    if (lt == std::string::npos) break;
    if (doc.compare(lt, 2, "<?") == 0) {
      const auto end = doc.find("?>", lt);
      if (end == std::string::npos || root_seen) return "bad processing instruction" + at(lt);
      i = end + 2;
      continue;
    }
    if (doc.compare(lt, 4, "<!--") == 0) {
      const auto end = doc.find("-->", lt);
      if (end == std::string::npos) return "unterminated comment" + at(lt);
      i = end + 3;
      continue;
    }
    std::size_t k = lt + 1;
    const bool closing = k < doc.size() && doc[k] == '/';
    if (closing) ++k;
    const std::size_t name_begin = k;
    while (k < doc.size() && is_name_char(doc[k])) ++k;
    const std::string name = doc.substr(name_begin, k - name_begin);
    if (name.empty()) return "missing tag name" + at(lt);
    if (closing) {
      while (k < doc.size() && std::isspace(static_cast<unsigned char>(doc[k]))) ++k;
      if (k >= doc.size() || doc[k] != '>') return "bad closing tag" + at(lt);
      if (stack.empty() || stack.back() != name) return "mismatched </" + name + ">" + at(lt);
      stack.pop_back();
      if (stack.empty()) root_done = true;
      i = k + 1;
      continue;
    }
    if (root_done) return "second root element <" + name + ">" + at(lt);
    root_seen = true;
    std::set<std::string> attributes;
    for (;;) {
      const std::size_t before = k;
      while (k < doc.size() && std::isspace(static_cast<unsigned char>(doc[k]))) ++k;
      if (k >= doc.size()) return "unterminated tag <" + name + ">" + at(lt);
      if (doc.compare(k, 2, "/>") == 0) {
        if (stack.empty()) root_done = true;
        i = k + 2;
        break;
      }
      if (doc[k] == '>') {
        stack.push_back(name);
        i = k + 1;
        break;
      }
      if (k == before) return "no space before attribute in <" + name + ">" + at(k);
      const std::size_t attr_begin = k;
      while (k < doc.size() && is_name_char(doc[k])) ++k;
      const std::string attr = doc.substr(attr_begin, k - attr_begin);
      if (attr.empty() || k + 1 >= doc.size() || doc[k] != '=' ||
          (doc[k + 1] != '"' && doc[k + 1] != '\'')) {
        return "malformed attribute in <" + name + ">" + at(k);
      }
      if (!attributes.insert(attr).second) return "duplicate attribute " + attr + at(k);
      const char quote = doc[k + 1];
      const auto end = doc.find(quote, k + 2);
      if (end == std::string::npos) return "unterminated attribute value" + at(k);
      if (auto e = check_char_data(std::string_view(doc).substr(k + 2, end - k - 2)); !e.empty()) {
        return e + " in attribute " + attr + at(k);
      }
      k = end + 1;
    }
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (!root_seen) return "no root element";
  return {};
}

/// Well-formed and free of non-finite numbers.
void expect_valid_svg(const std::string& svg) {
  EXPECT_EQ(check_xml(svg), "");
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
}

// ---- pulling geometry back out of the SVG -----------------------------------------------

struct Pt {
  double x, y;
};
using Subpaths = std::vector<std::vector<Pt>>;

/// The value of attribute `name` in the element starting at `pos`.
std::string attribute(const std::string& svg, std::size_t pos, const std::string& name) {
  const auto end = svg.find('>', pos);
  const auto a = svg.find(" " + name + "=\"", pos);
  if (a == std::string::npos || a > end) return {};
  const auto begin = a + name.size() + 3;
  return svg.substr(begin, svg.find('"', begin) - begin);
}

/// Start offsets of the elements whose text begins with `prefix` (e.g. "<circle").
std::vector<std::size_t> find_all(const std::string& svg, const std::string& prefix) {
  std::vector<std::size_t> at;
  for (auto pos = svg.find(prefix); pos != std::string::npos; pos = svg.find(prefix, pos + 1)) {
    at.push_back(pos);
  }
  return at;
}

/// Path data with only M and L commands (absolute; pairs after M/L repeat the command).
Subpaths parse_path(const std::string& d) {
  Subpaths out;
  std::size_t i = 0;
  std::vector<double> numbers;
  char command = 0;
  const auto flush = [&] {
    for (std::size_t k = 0; k + 1 < numbers.size(); k += 2) {
      if (command == 'M' && k == 0) out.emplace_back();
      out.back().push_back({numbers[k], numbers[k + 1]});
    }
    numbers.clear();
  };
  while (i < d.size()) {
    const char c = d[i];
    if (c == 'M' || c == 'L') {
      flush();
      command = c;
      ++i;
    } else if (c == ' ' || c == ',') {
      ++i;
    } else {
      std::size_t used = 0;
      numbers.push_back(std::stod(d.substr(i), &used));
      i += used;
    }
  }
  flush();
  return out;
}

/// Geometry of every `<path class="series"` in document order.
std::vector<Subpaths> series_paths(const std::string& svg) {
  std::vector<Subpaths> out;
  for (const auto pos : find_all(svg, "<path class=\"series\"")) {
    out.push_back(parse_path(attribute(svg, pos, "d")));
  }
  return out;
}

/// Centres of the circles of the idx-th point series (`<g class="series"`).
std::vector<Pt> series_circles(const std::string& svg, std::size_t idx) {
  const auto groups = find_all(svg, "<g class=\"series\"");
  std::vector<Pt> out;
  if (idx >= groups.size()) return out;
  const auto end = svg.find("</g>", groups[idx]);
  for (const auto pos : find_all(svg, "<circle")) {
    if (pos < groups[idx] || pos > end) continue;
    out.push_back({std::stod(attribute(svg, pos, "cx")), std::stod(attribute(svg, pos, "cy"))});
  }
  return out;
}

struct Box {
  double x, y, w, h;
};
std::vector<Box> frames(const std::string& svg) {
  std::vector<Box> out;
  for (const auto pos : find_all(svg, "<rect class=\"frame\"")) {
    out.push_back({std::stod(attribute(svg, pos, "x")), std::stod(attribute(svg, pos, "y")),
                   std::stod(attribute(svg, pos, "width")),
                   std::stod(attribute(svg, pos, "height"))});
  }
  return out;
}

bool has(const std::string& svg, const std::string& needle) {
  return svg.find(needle) != std::string::npos;
}

plot::Series line(std::vector<double> x, std::vector<double> y, std::string label = {}) {
  plot::Series s;
  s.label = std::move(label);
  s.x = std::move(x);
  s.y = std::move(y);
  return s;
}

// ---- tick checks --------------------------------------------------------------------

/// The mantissa of a positive step in [1, 10).
double mantissa(double step) { return step / std::pow(10.0, std::floor(std::log10(step))); }

}  // namespace

TEST(PlotTicks, LinearTicksAreNiceForTableOfRanges) {
  const std::pair<double, double> ranges[] = {
      {0, 1},        {0.013, 0.087},   {-3e-6, 7e-6},    {-1, 1},
      {5, 7},        {-1234.5, 98765}, {1e-12, 3.3e-12}, {1.7e9, 1.7e9 + 10},
      {-0.05, 1.05}, {0.99, 1.01},     {-250, -3},       {0, 1e300},
  };
  for (const auto& [lo, hi] : ranges) {
    SCOPED_TRACE("range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    const auto t = plot::linear_ticks(lo, hi, 7);
    ASSERT_GE(t.major.size(), 2u);
    EXPECT_LE(t.major.size(), 7u);
    EXPECT_TRUE(t.minor.empty());
    const double step = t.major[1] - t.major[0];
    const double m = mantissa(step);
    EXPECT_TRUE(std::abs(m - 1) < 1e-9 || std::abs(m - 2) < 1e-9 || std::abs(m - 5) < 1e-9)
        << "step " << step;
    const double eps = step * 1e-9;
    for (std::size_t i = 0; i < t.major.size(); ++i) {
      const double v = t.major[i];
      EXPECT_GE(v, lo - eps);
      EXPECT_LE(v, hi + eps);
      EXPECT_NEAR(v / step, std::round(v / step), 1e-6) << v;  // a multiple of the step
      if (i > 0) {
        EXPECT_NEAR(t.major[i] - t.major[i - 1], step, step * 1e-6);
      }
    }
    // The next finer nice step would not have fitted.
    const double finer = step / (std::abs(m - 2) < 1e-9 ? 2 : std::abs(m - 5) < 1e-9 ? 2.5 : 2);
    EXPECT_GT(std::floor(hi / finer + 1e-9) - std::ceil(lo / finer - 1e-9) + 1, 7.0);
  }

  // Exact values: every tick is the double nearest to its decimal.
  EXPECT_EQ(plot::linear_ticks(0, 1).major, (std::vector<double>{0, 0.2, 0.4, 0.6, 0.8, 1}));
  EXPECT_EQ(plot::linear_ticks(0.013, 0.087).major,
            (std::vector<double>{0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08}));
  EXPECT_EQ(plot::linear_ticks(0.013, 0.087, 5).major,
            (std::vector<double>{0.02, 0.04, 0.06, 0.08}));
  EXPECT_EQ(plot::linear_ticks(-3e-6, 7e-6).major,
            (std::vector<double>{-2e-6, 0, 2e-6, 4e-6, 6e-6}));
}

TEST(PlotTicks, DegenerateRangeGivesOneTick) {
  EXPECT_EQ(plot::linear_ticks(1, 1).major, std::vector<double>{1});
  EXPECT_EQ(plot::linear_ticks(0, 0).major, std::vector<double>{0});
  EXPECT_EQ(plot::linear_ticks(-7.5, -7.5).major, std::vector<double>{-7.5});
  EXPECT_EQ(plot::linear_ticks(1e9, 1e9 * (1 + 1e-15)).major.size(), 1u);

  // A figure of constant data still gets a usable, labelled range around the value.
  plot::Figure f;
  f.series.push_back(line({0, 1, 2}, {1, 1, 1}));
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);
  EXPECT_TRUE(has(svg, ">1</text>"));
  EXPECT_FALSE(has(svg, "no data"));
}

TEST(PlotTicks, LogTicksAreDecadesWithMinorTicks) {
  const auto t = plot::log_ticks(1e-9, 1e-3);
  EXPECT_EQ(t.major, (std::vector<double>{1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3}));
  EXPECT_EQ(t.minor.size(), 6u * 8u);  // 2..9 x 10^k for each of the six full decades
  EXPECT_EQ(t.minor.front(), 2e-9);
  EXPECT_EQ(t.minor.back(), 9e-4);
  EXPECT_EQ(
      plot::format_tick_labels(t.major),
      (std::vector<std::string>{"1e-09", "1e-08", "1e-07", "1e-06", "1e-05", "1e-04", "1e-03"}));

  // Many decades: every s-th one is labelled, the others become minor ticks.
  const auto wide = plot::log_ticks(1e-30, 1e30, 8);
  ASSERT_GE(wide.major.size(), 2u);
  EXPECT_LE(wide.major.size(), 8u);
  for (const double v : wide.major) {
    EXPECT_NEAR(std::log10(v), std::round(std::log10(v)), 1e-12);
  }
  EXPECT_EQ(wide.major.size() + wide.minor.size(), 61u);

  // Less than two decades: 1-2-5 labels, the other integer multiples minor.
  const auto narrow = plot::log_ticks(2, 30);
  EXPECT_EQ(narrow.major, (std::vector<double>{2, 5, 10, 20}));
  EXPECT_EQ(narrow.minor, (std::vector<double>{3, 4, 6, 7, 8, 9, 30}));
  // No 1-2-5 value inside: plain linear ticks.
  EXPECT_EQ(plot::log_ticks(2.5, 4.5).major, (std::vector<double>{2.5, 3, 3.5, 4, 4.5}));
}

TEST(PlotTicks, RejectsInvalidRanges) {
  EXPECT_THROW(plot::linear_ticks(1, 0), std::invalid_argument);
  EXPECT_THROW(plot::linear_ticks(kNaN, 1), std::invalid_argument);
  EXPECT_THROW(plot::linear_ticks(0, kInf), std::invalid_argument);
  EXPECT_THROW(plot::linear_ticks(0, 1, 1), std::invalid_argument);
  EXPECT_THROW(plot::log_ticks(0, 1), std::invalid_argument);
  EXPECT_THROW(plot::log_ticks(-1, 1), std::invalid_argument);
  EXPECT_THROW(plot::log_ticks(2, 1), std::invalid_argument);
}

TEST(PlotTickLabels, CompactAndConsistentPerAxis) {
  using V = std::vector<std::string>;
  EXPECT_EQ(plot::format_tick_labels({0, 0.2, 0.4, 1}), (V{"0", "0.2", "0.4", "1"}));
  EXPECT_EQ(plot::format_tick_labels({0, 0.5, 1, 1.5}), (V{"0", "0.5", "1", "1.5"}));
  EXPECT_EQ(plot::format_tick_labels({-2e-6, 0, 2e-6, 4e-6}), (V{"-2e-06", "0", "2e-06", "4e-06"}));
  EXPECT_EQ(plot::format_tick_labels({2.5}), (V{"2.5"}));
  EXPECT_EQ(plot::format_tick_labels({0.1 + 0.2}), (V{"0.3"}));
  EXPECT_EQ(plot::format_tick_labels({0.02, 0.04, 0.06}), (V{"0.02", "0.04", "0.06"}));
  EXPECT_EQ(plot::format_tick_labels({0, 5e-6, 1e-5, 1.5e-5}),
            (V{"0", "5e-06", "1e-05", "1.5e-05"}));  // all tiny: exponents
  EXPECT_EQ(plot::format_tick_labels({0.001, 0.002}), (V{"0.001", "0.002"}));
  EXPECT_EQ(plot::format_tick_labels({1, 10, 100, 1000}), (V{"1", "10", "100", "1000"}));
  EXPECT_EQ(plot::format_tick_labels({0, 5e8, 1e9, 1.5e9}), (V{"0", "5e+08", "1e+09", "1.5e+09"}));
  EXPECT_EQ(plot::format_tick_labels({1700000000, 1700000002, 1700000004}),
            (V{"1700000000", "1700000002", "1700000004"}));
  EXPECT_EQ(plot::format_tick_labels({-1, -0.5, 0}), (V{"-1", "-0.5", "0"}));
  EXPECT_TRUE(plot::format_tick_labels({}).empty());
}

TEST(SvgPlot, WellFormedWithEscapedText) {
  plot::Figure f;
  f.title = "Offset <us> & \"drift\"";
  f.x.label = "time [s] <since 'boot'>";
  f.y.label = "offset & error";
  f.series.push_back(line({0, 1, 2, 3}, {0, 1, 4, 9}, "a&b <estimate>"));
  f.series.push_back(line({0, 1, 2, 3}, {1, 2, 3, 4}, "bound"));
  f.series.back().style = plot::Series::Style::kDashed;
  f.series.push_back(line({0.5, 1.5, 2.5}, {3, 2, 1}, "samples"));
  f.series.back().style = plot::Series::Style::kPoints;
  f.series.push_back(line({0, 1, 2, 3}, {2, 2.5, 0.5, 1}, "step"));
  f.series.back().style = plot::Series::Style::kStep;
  f.series.back().color = "#123456";
  f.markers.push_back({1.5, "switch <1>", "", true});
  f.markers.push_back({99, "off-range marker", "red", false});
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);

  EXPECT_TRUE(has(svg, ">Offset &lt;us&gt; &amp; &quot;drift&quot;</text>"));
  EXPECT_TRUE(has(svg, "<title>Offset &lt;us&gt; &amp; &quot;drift&quot;</title>"));
  EXPECT_TRUE(has(svg, ">time [s] &lt;since &apos;boot&apos;&gt;</text>"));
  EXPECT_TRUE(has(svg, ">offset &amp; error</text>"));
  EXPECT_TRUE(has(svg, ">a&amp;b &lt;estimate&gt;</text>"));
  EXPECT_TRUE(has(svg, ">switch &lt;1&gt;</text>"));
  EXPECT_FALSE(has(svg, "off-range marker"));  // markers do not widen the range
  EXPECT_FALSE(has(svg, "<us>"));

  // Legend with every labelled series; default palette, explicit colour kept.
  const auto legend = svg.find("<g class=\"legend\"");
  ASSERT_NE(legend, std::string::npos);
  for (const char* label : {">bound<", ">samples<", ">step<"}) {
    EXPECT_NE(svg.find(label, legend), std::string::npos) << label;
  }
  EXPECT_TRUE(has(svg, "stroke=\"" + plot::default_palette()[0] + "\""));
  EXPECT_TRUE(has(svg, "stroke=\"#123456\""));
  EXPECT_TRUE(has(svg, "stroke-dasharray"));
}

TEST(SvgPlot, PassesXmllintWhenAvailable) {
  if (std::system("command -v xmllint > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "xmllint not installed";
  }
  plot::Figure f;
  f.title = "A & B";
  f.y.log = true;
  f.series.push_back(line({1, 2, 3}, {1e-3, 1e-1, 10}, "<x>"));
  const auto path = (std::filesystem::temp_directory_path() /
                     ("chronoscan-xmllint-" + std::to_string(::getpid()) + ".svg"))
                        .string();
  chronoscan::common::write_file_atomically(path, plot::render_svg({f, f}));
  const int rc = std::system(("xmllint --noout '" + path + "'").c_str());
  std::filesystem::remove(path);
  EXPECT_EQ(rc, 0);
}

TEST(SvgPlot, NonFiniteValuesBreakLinesAndSkipPoints) {
  plot::Figure f;
  f.series.push_back(line({}, {1, 2, kNaN, 3, 4, kInf, 5, 6, -kInf, 7, 8, kNaN}));
  plot::Series pts = line({0, 1, 2, 3, kNaN, 5}, {1, kNaN, 2, kInf, 4, 5});
  pts.style = plot::Series::Style::kPoints;
  f.series.push_back(pts);
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);
  const auto paths = series_paths(svg);
  ASSERT_EQ(paths.size(), 1u);
  ASSERT_EQ(paths[0].size(), 4u);  // four runs of two valid samples each
  for (const auto& sub : paths[0]) EXPECT_EQ(sub.size(), 2u);
  // x defaults to the sample index: the runs start at 0, 3, 6 and 9.
  EXPECT_LT(paths[0][0][0].x, paths[0][1][0].x);
  EXPECT_NEAR(paths[0][1][0].x - paths[0][0][0].x, paths[0][2][0].x - paths[0][1][0].x, 0.02);
  EXPECT_EQ(series_circles(svg, 0).size(), 3u);  // (0,1), (2,2), (5,5)
}

TEST(SvgPlot, AutoRangeHasFivePercentPadding) {
  plot::Figure f;
  f.series.push_back(line({0, 10}, {-5, 5}));
  const std::string svg = plot::render_svg(f);
  const auto frame = frames(svg);
  ASSERT_EQ(frame.size(), 1u);
  const auto paths = series_paths(svg);
  ASSERT_EQ(paths.size(), 1u);
  ASSERT_EQ(paths[0].size(), 1u);
  const auto& v = paths[0][0];
  ASSERT_EQ(v.size(), 2u);
  const double fx = 0.05 / 1.1;
  EXPECT_NEAR(v[0].x, frame[0].x + fx * frame[0].w, 0.02);
  EXPECT_NEAR(v[1].x, frame[0].x + (1 - fx) * frame[0].w, 0.02);
  EXPECT_NEAR(v[0].y, frame[0].y + (1 - fx) * frame[0].h, 0.02);  // y grows downwards
  EXPECT_NEAR(v[1].y, frame[0].y + fx * frame[0].h, 0.02);

  // Given bounds are used as they are, one-sided ones pad only the other side.
  f.x.min = 0;
  f.x.max = 20;
  f.y.min = -5;
  const std::string fixed = plot::render_svg(f);
  const auto fr = frames(fixed)[0];
  const auto p = series_paths(fixed)[0][0];
  EXPECT_NEAR(p[0].x, fr.x, 0.02);
  EXPECT_NEAR(p[1].x, fr.x + fr.w / 2, 0.02);
  EXPECT_NEAR(p[0].y, fr.y + fr.h, 0.02);
  EXPECT_NEAR(p[1].y, fr.y + (0.05 / 1.05) * fr.h, 0.02);
}

TEST(SvgPlot, DecimationKeepsExtremeSpikes) {
  constexpr std::size_t kN = 200000;
  static_assert(kN > plot::kDecimateAbove);
  plot::Figure f;
  f.x.min = 0;
  f.x.max = kN;
  f.y.min = -2;
  f.y.max = 12;
  plot::Series noisy;
  noisy.label = "noisy";
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.1);
  for (std::size_t i = 0; i < kN; ++i) {
    noisy.x.push_back(static_cast<double>(i));
    noisy.y.push_back(0.5 * std::sin(static_cast<double>(i) * 1e-4) + noise(rng));
  }
  noisy.y[123457] = 10;   // a one-sample spike up ...
  noisy.y[54321] = -1.5;  // ... and one down
  plot::Series spikes;    // the same two samples, drawn undecimated as points
  spikes.style = plot::Series::Style::kPoints;
  spikes.x = {123457, 54321};
  spikes.y = {10, -1.5};
  f.series = {noisy, spikes};
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);

  const auto paths = series_paths(svg);
  ASSERT_EQ(paths.size(), 1u);
  std::size_t vertices = 0;
  double top = kInf, bottom = -kInf;
  for (const auto& sub : paths[0]) {
    vertices += sub.size();
    for (const auto& q : sub) {
      top = std::min(top, q.y);
      bottom = std::max(bottom, q.y);
    }
  }
  const auto marks = series_circles(svg, 0);
  ASSERT_EQ(marks.size(), 2u);
  EXPECT_NEAR(top, marks[0].y, 0.011);
  EXPECT_NEAR(bottom, marks[1].y, 0.011);
  // At most four vertices per pixel column survive.
  EXPECT_LE(vertices, 4u * static_cast<std::size_t>(f.width));
  EXPECT_GT(vertices, 500u);
  EXPECT_LT(svg.size(), 120000u);

  // Below the threshold nothing is dropped.
  plot::Figure small;
  small.series.push_back(line({}, std::vector<double>(5000, 1.0)));
  for (std::size_t i = 0; i < 5000; ++i) small.series[0].y[i] = static_cast<double>(i % 7);
  const auto sp = series_paths(plot::render_svg(small));
  ASSERT_EQ(sp.size(), 1u);
  EXPECT_EQ(sp[0][0].size(), 5000u);
}

TEST(SvgPlot, PointDecimationBoundsOutputAndKeepsOutliers) {
  plot::Figure f;
  f.width = 400;
  f.height = 300;
  plot::Series cloud;
  cloud.style = plot::Series::Style::kPoints;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 300000; ++i) {
    cloud.x.push_back(g(rng));
    cloud.y.push_back(g(rng));
  }
  cloud.x.push_back(0);
  cloud.y.push_back(40);  // a lone outlier far above the cloud
  f.series.push_back(cloud);
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);
  const auto circles = series_circles(svg, 0);
  EXPECT_LT(circles.size(), static_cast<std::size_t>(f.width * f.height));
  const auto frame = frames(svg)[0];
  double top = kInf;
  for (const auto& c : circles) top = std::min(top, c.y);
  EXPECT_NEAR(top, frame.y + frame.h * 0.05 / 1.1, 1.0);  // the outlier is still drawn
}

TEST(SvgPlot, LogAxesSkipNonPositiveData) {
  plot::Figure f;
  f.y.log = true;
  plot::Series pts = line({1, 2, 3, 4, 5, 6}, {1, 0, -1, 10, kNaN, 100});
  pts.style = plot::Series::Style::kPoints;
  f.series.push_back(pts);
  f.series.push_back(line({1, 2, 3, 4, 5, 6, 7}, {1, 10, 0, 100, 1000, -5, 10}));
  const std::string svg = plot::render_svg(f);
  expect_valid_svg(svg);
  EXPECT_EQ(series_circles(svg, 0).size(), 3u);
  const auto paths = series_paths(svg);
  ASSERT_EQ(paths.size(), 1u);
  EXPECT_EQ(paths[0].size(), 2u);  // 1-10 and 100-1000; the lone 10 has no segment
  // The range comes from the positive values only: decades 1 .. 1000 are labelled.
  for (const char* label : {">1</text>", ">10</text>", ">100</text>", ">1000</text>"}) {
    EXPECT_TRUE(has(svg, label)) << label;
  }

  // A log x axis too, and a marker at a non-positive x is skipped.
  plot::Figure g;
  g.x.log = true;
  g.series.push_back(line({0, 1e-3, 1e-2, 1e-1, -1}, {1, 2, 3, 4, 5}));
  g.markers.push_back({0, "zero", "", true});
  g.markers.push_back({1e-2, "ten ms", "", true});
  const std::string svg2 = plot::render_svg(g);
  expect_valid_svg(svg2);
  EXPECT_EQ(series_paths(svg2)[0].size(), 1u);
  EXPECT_EQ(series_paths(svg2)[0][0].size(), 3u);
  EXPECT_FALSE(has(svg2, ">zero<"));
  EXPECT_TRUE(has(svg2, ">ten ms<"));
}

TEST(SvgPlot, EmptyOrUnusableDataSaysNoData) {
  std::vector<plot::Figure> cases(5);
  cases[0].title = "nothing at all";
  cases[1].series.push_back(line({}, {}, "empty"));
  cases[2].series.push_back(line({1, 2, 3}, {kNaN, kNaN, kNaN}, "all NaN"));
  cases[3].y.log = true;
  cases[3].series.push_back(line({1, 2}, {-1, 0}, "negative on log"));
  cases[4].x.log = cases[4].y.log = true;
  cases[4].x.label = "f [Hz]";
  for (const auto& f : cases) {
    SCOPED_TRACE(f.title + (f.series.empty() ? "" : f.series[0].label));
    const std::string svg = plot::render_svg(f);
    expect_valid_svg(svg);
    EXPECT_TRUE(has(svg, ">no data</text>"));
    EXPECT_EQ(frames(svg).size(), 1u);
    EXPECT_TRUE(has(svg, "class=\"tick-labels\""));
    EXPECT_TRUE(series_paths(svg).empty());
  }
}

TEST(SvgPlot, PanelsStackVerticallyWithAlignedPlotAreas) {
  plot::Figure a;
  a.title = "offset";
  a.height = 300;
  a.y.label = "offset [us]";
  a.series.push_back(line({0, 1, 2}, {-123456.5, 0, 5}, "a"));
  plot::Figure b;
  b.height = 200;
  b.width = 700;
  b.series.push_back(line({0, 1, 2}, {0, 1, 0.5}, "b"));
  const std::string svg = plot::render_svg({a, b});
  expect_valid_svg(svg);
  EXPECT_TRUE(has(svg, "width=\"900\" height=\"500\" viewBox=\"0 0 900 500\""));
  EXPECT_EQ(find_all(svg, "<g class=\"panel\"").size(), 2u);
  EXPECT_TRUE(has(svg, "translate(0 300)"));
  const auto fr = frames(svg);
  ASSERT_EQ(fr.size(), 2u);
  EXPECT_EQ(fr[0].x, fr[1].x);  // left edges shared although b's labels are narrower

  // Clip-path ids are unique within the document.
  std::set<std::string> ids;
  for (const auto pos : find_all(svg, "<clipPath")) {
    EXPECT_TRUE(ids.insert(attribute(svg, pos, "id")).second);
  }
  EXPECT_EQ(ids.size(), 2u);
  for (const auto& id : ids) EXPECT_TRUE(has(svg, "clip-path=\"url(#" + id + ")\""));
}

TEST(SvgPlot, StepSeriesHoldsValueUntilNextSample) {
  plot::Figure f;
  f.series.push_back(line({0, 1, 2}, {0, 1, 0}));
  f.series[0].style = plot::Series::Style::kStep;
  const auto paths = series_paths(plot::render_svg(f));
  ASSERT_EQ(paths.size(), 1u);
  ASSERT_EQ(paths[0].size(), 1u);
  const auto& v = paths[0][0];
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[1].y, v[0].y);  // horizontal at y0 ...
  EXPECT_EQ(v[2].x, v[1].x);  // ... then vertical at x1
  EXPECT_EQ(v[3].y, v[2].y);
  EXPECT_EQ(v[4].x, v[3].x);
}

TEST(SvgPlot, RejectsInvalidFigures) {
  const auto bad = [](auto mutate) {
    plot::Figure f;
    f.series.push_back(line({0, 1}, {0, 1}));
    mutate(f);
    return f;
  };
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) { f.series[0].x.push_back(2); })),
               std::invalid_argument);
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) { f.width = 50; })), std::invalid_argument);
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) { f.series[0].width = kNaN; })),
               std::invalid_argument);
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) {
                 f.y.log = true;
                 f.y.min = 0;
               })),
               std::invalid_argument);
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) {
                 f.x.min = 1;
                 f.x.max = 1;
               })),
               std::invalid_argument);
  EXPECT_THROW(plot::render_svg(bad([](plot::Figure& f) { f.y.max = kInf; })),
               std::invalid_argument);
  EXPECT_THROW(plot::render_svg(std::vector<plot::Figure>{}), std::invalid_argument);
  try {
    plot::render_svg(bad([](plot::Figure& f) {
      f.series[0].label = "offset";
      f.series[0].y.pop_back();
    }));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(has(e.what(), "'offset'")) << e.what();
  }
}
