// Logs of a plain 2D scanner (docs/laser-formats.md, "2D scan files"), and line extraction
// over a whole log (thesis sec. 4.1.1 on real SICK scans).
#include "chronoscan/laser/scan_log_2d.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "text_util.hpp"

namespace chronoscan::laser {

namespace {

using detail::num;
using detail::quote;
using detail::trim;

constexpr std::string_view kHeader = "t,angle_min,angle_step,n";  ///< then ",ranges" or anything
constexpr std::int64_t kMaxBeams = 100000;  ///< per scan: far above any 2D scanner's

/// One scan line's fields in order, checked as they are read.
struct RowReader {
  std::string_view line;
  std::string_view source;
  std::size_t line_no;
  std::size_t start = 0;
  std::size_t field = 0;
  bool done = false;

  [[noreturn]] void fail(const std::string& what) const {
    throw ScanLogError(std::string(source) + ":" + std::to_string(line_no) + ": " + what);
  }
  bool more() const { return !done; }
  std::string_view next() {
    const std::size_t comma = line.find(',', start);
    const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
    const std::string_view tok = trim(line.substr(start, end - start));
    done = comma == std::string_view::npos;
    start = end + 1;
    ++field;
    return tok;
  }
  double real(std::string_view what) {
    if (done) fail("missing " + std::string(what));
    const std::string_view tok = next();
    double v = 0;
    switch (common::parse_real(tok, &v)) {
      case common::NumberStatus::kOk:
        return v;
      case common::NumberStatus::kNotFinite:
        fail(std::string(what) + ": " + quote(tok) + " is not finite");
      case common::NumberStatus::kOutOfRange:
        fail(std::string(what) + ": " + quote(tok) + " is out of range");
      default:
        fail(std::string(what) + ": " + quote(tok) + " is not a number");
    }
  }
};

Scan2D parse_row(RowReader& r) {
  Scan2D s;
  s.t_s = r.real("t");
  s.angle_min_rad = r.real("angle_min");
  s.angle_step_rad = r.real("angle_step");
  if (!(s.angle_step_rad > 0)) r.fail("angle_step: " + num(s.angle_step_rad) + " must be > 0");
  if (r.done) r.fail("missing n");
  const std::string_view n_tok = r.next();
  std::int64_t n = 0;
  if (common::parse_integer(n_tok, &n) != common::NumberStatus::kOk)
    r.fail("n: " + quote(n_tok) + " is not an integer");
  if (n < 1 || n > kMaxBeams)
    r.fail("n: " + std::to_string(n) + " must be in [1, " + std::to_string(kMaxBeams) + "]");
  if (!(std::abs(s.angle_min_rad) <= 1e3 && s.angle_step_rad * static_cast<double>(n) <= 1e3))
    r.fail("angle_min and angle_step: the beams' angles must stay within 1000 rad");
  s.ranges_m.reserve(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) {
    if (r.done)
      r.fail("n = " + std::to_string(n) + " but only " + std::to_string(i) + " ranges follow");
    const double v = r.real("range " + std::to_string(i));
    if (!(std::abs(v) <= std::numeric_limits<float>::max()))
      r.fail("range " + std::to_string(i) + ": " + num(v) + " is out of range");
    s.ranges_m.push_back(static_cast<float>(v));
  }
  if (!r.done) r.fail("n = " + std::to_string(n) + " but more ranges follow");
  return s;
}

double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace

std::vector<Vec2> scan_points(const Scan2D& scan, double max_range_m,
                              std::vector<std::size_t>* beams) {
  std::vector<Vec2> out;
  out.reserve(scan.ranges_m.size());
  if (beams) beams->clear();
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double r = scan.ranges_m[i];
    if (!(r > 0) || !(r <= max_range_m)) continue;  // no return (or NaN), or too far
    const double a = scan.angle_min_rad + static_cast<double>(i) * scan.angle_step_rad;
    out.emplace_back(r * std::cos(a), r * std::sin(a));
    if (beams) beams->push_back(i);
  }
  return out;
}

ScanLog2D parse_scan_log_csv(std::string_view text, std::string_view source_name) {
  ScanLog2D log;
  std::size_t pos = 0, line_no = 0;
  bool may_be_header = true;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = trim(text.substr(pos, end - pos));
    ++line_no;
    pos = end + 1;
    if (!line.empty() && line.front() != '#') {
      RowReader r{line, source_name, line_no};
      if (may_be_header && trim(line.substr(0, line.find(','))) == "t") {
        if (line.substr(0, kHeader.size()) != kHeader ||
            (line.size() > kHeader.size() && line[kHeader.size()] != ','))
          r.fail("expected the header '" + std::string(kHeader) + ",...', found " + quote(line));
      } else {
        Scan2D s = parse_row(r);
        if (!log.scans.empty() && s.t_s < log.scans.back().t_s)
          r.fail("t: " + num(s.t_s) + " decreases (previous " + num(log.scans.back().t_s) + ")");
        log.scans.push_back(std::move(s));
      }
      may_be_header = false;
    }
    if (nl == std::string_view::npos) break;
  }
  if (log.scans.empty())
    throw ScanLogError(std::string(source_name) + ":" + std::to_string(line_no) + ": no scans");
  return log;
}

ScanLog2D read_scan_log_csv(const std::string& path) {
  return parse_scan_log_csv(common::read_file_as<ScanLogError>(path), path);
}

std::string format_scan_log_csv(const ScanLog2D& log) {
  std::string out = std::string(kHeader) + ",ranges\n";
  char buf[32];
  for (const Scan2D& s : log.scans) {
    out += num(s.t_s) + "," + num(s.angle_min_rad) + "," + num(s.angle_step_rad) + "," +
           std::to_string(s.ranges_m.size());
    for (const float r : s.ranges_m) {
      std::snprintf(buf, sizeof buf, ",%.9g", static_cast<double>(r));  // float round trip
      out += buf;
    }
    out += "\n";
  }
  return out;
}

LineExtractionStats evaluate_line_extraction(const ScanLog2D& log, const LineOptions& options,
                                             double max_range_m) {
  if (const std::string m = options.validate(); !m.empty())
    throw std::invalid_argument("evaluate_line_extraction: " + m);
  LineExtractionStats st;
  std::vector<double> per_scan, residuals, lengths;
  std::vector<std::size_t> beams;
  double sum2 = 0;
  std::size_t inliers = 0;
  std::chrono::steady_clock::duration spent{0};
  for (const Scan2D& scan : log.scans) {
    const std::vector<Vec2> points = scan_points(scan, max_range_m, &beams);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<Line2> lines = extract_lines(points, options, &beams);
    spent += std::chrono::steady_clock::now() - t0;
    st.points += points.size();
    st.lines += lines.size();
    per_scan.push_back(static_cast<double>(lines.size()));
    for (const Line2& l : lines) {
      lengths.push_back(l.length_m());
      const Vec2 normal(-l.direction.y(), l.direction.x());
      for (const std::size_t i : l.inliers) {
        const double r = normal.dot(points[i] - l.centroid);
        sum2 += r * r;
        residuals.push_back(std::abs(r));
      }
      inliers += l.inliers.size();
    }
  }
  st.scans = log.scans.size();
  st.seconds = std::chrono::duration<double>(spent).count();
  if (st.scans > 0) {
    st.lines_per_scan_mean = static_cast<double>(st.lines) / static_cast<double>(st.scans);
    st.microseconds_per_scan = 1e6 * st.seconds / static_cast<double>(st.scans);
  }
  st.lines_per_scan_p50 = quantile(per_scan, 0.5);
  st.lines_per_scan_p95 = quantile(per_scan, 0.95);
  if (st.points > 0) st.inlier_fraction = static_cast<double>(inliers) / st.points;
  if (inliers > 0) st.residual_rms_m = std::sqrt(sum2 / static_cast<double>(inliers));
  st.residual_p50_m = quantile(residuals, 0.5);
  st.residual_p95_m = quantile(residuals, 0.95);
  st.line_length_p50_m = quantile(lengths, 0.5);
  return st;
}

std::string line_stats_json(const LineExtractionStats& s) {
  const nlohmann::ordered_json j = {{"scans", s.scans},
                                    {"points", s.points},
                                    {"lines", s.lines},
                                    {"lines_per_scan_mean", s.lines_per_scan_mean},
                                    {"lines_per_scan_p50", s.lines_per_scan_p50},
                                    {"lines_per_scan_p95", s.lines_per_scan_p95},
                                    {"inlier_fraction", s.inlier_fraction},
                                    {"residual_rms_m", s.residual_rms_m},
                                    {"residual_p50_m", s.residual_p50_m},
                                    {"residual_p95_m", s.residual_p95_m},
                                    {"line_length_p50_m", s.line_length_p50_m},
                                    {"seconds", s.seconds},
                                    {"microseconds_per_scan", s.microseconds_per_scan}};
  return j.dump(2);
}

}  // namespace chronoscan::laser
