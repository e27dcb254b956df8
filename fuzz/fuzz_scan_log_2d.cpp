// libFuzzer target: 2D scan logs (scan_log_2d.hpp, docs/laser-formats.md "2D scan files").
// Whatever the parser accepts must format and parse back to the same scans, and its first
// scans must go through scan_points and extract_lines keeping their promises (every point
// in at most one line, inliers increasing); failures must be ScanLogError naming the source.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/scan_log_2d.hpp"

namespace cl = chronoscan::laser;

namespace {

void lines_keep_promises(const cl::Scan2D& scan) {
  std::vector<std::size_t> beams;
  const std::vector<cl::Vec2> points = cl::scan_points(scan, 80, &beams);
  if (beams.size() != points.size()) __builtin_trap();
  const std::vector<cl::Line2> lines = cl::extract_lines(points, cl::LineOptions{}, &beams);
  std::vector<char> used(points.size(), 0);
  for (const cl::Line2& line : lines) {
    if (line.inliers.size() < cl::LineOptions{}.min_points) __builtin_trap();
    for (std::size_t k = 0; k < line.inliers.size(); ++k) {
      const std::size_t i = line.inliers[k];
      if (i >= points.size() || used[i]++ != 0) __builtin_trap();
      if (k > 0 && !(line.inliers[k - 1] < i)) __builtin_trap();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cl::ScanLog2D log;
  try {
    log = cl::parse_scan_log_csv(text, "fuzz");
  } catch (const cl::ScanLogError& e) {
    if (std::string_view(e.what()).rfind("fuzz:", 0) != 0) __builtin_trap();
    return 0;
  }
  if (log.scans.empty()) __builtin_trap();
  const cl::ScanLog2D back = cl::parse_scan_log_csv(cl::format_scan_log_csv(log), "again");
  if (back.scans.size() != log.scans.size()) __builtin_trap();
  for (std::size_t k = 0; k < log.scans.size(); ++k) {
    const cl::Scan2D &a = log.scans[k], &b = back.scans[k];
    if (a.t_s != b.t_s || a.angle_min_rad != b.angle_min_rad ||
        a.angle_step_rad != b.angle_step_rad || a.ranges_m != b.ranges_m)
      __builtin_trap();
  }
  for (std::size_t k = 0; k < log.scans.size() && k < 3; ++k) lines_keep_promises(log.scans[k]);
  return 0;
}
