// Line extraction from one 2D scan (thesis sec. 4.1.1): synthetic scans of known walls, ray
// cast with seeded noise, occlusions, gaps and clutter; and a brute-force oracle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "chronoscan/laser/scan_lines.hpp"

namespace cl = chronoscan::laser;
using cl::Vec2;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Segment {
  Vec2 a, b;
};

/// A synthetic scan: beams at angle_min + i step from the origin, the nearest segment hit,
/// Gaussian range noise; `owner` says which segment each return came from (-1 = clutter).
struct SyntheticScan {
  std::vector<Segment> walls;
  std::vector<Vec2> points;
  std::vector<std::size_t> beams;
  std::vector<int> owner;
};

/// Distance along the ray (origin, angle) to the segment, or +inf.
double hit(const Segment& s, double angle) {
  const Vec2 u(std::cos(angle), std::sin(angle));
  const Vec2 e = s.b - s.a;
  const double den = u.x() * e.y() - u.y() * e.x();
  if (std::abs(den) < 1e-12) return INFINITY;
  const double t = (s.a.x() * e.y() - s.a.y() * e.x()) / den;
  const double w = (s.a.x() * u.y() - s.a.y() * u.x()) / den;
  return (t > 0 && w >= 0 && w <= 1) ? t : INFINITY;
}

/// Ray casts `walls` (beam i at angle_min_rad + i step_rad); a beam hits the nearest. With
/// probability `clutter` a beam that is not next to another clutter beam returns a random point in
/// front of the wall instead.
SyntheticScan cast(const std::vector<Segment>& walls, std::size_t beams, double step_rad,
                   double sigma_m, double clutter, std::uint64_t seed,
                   double angle_min_rad = -0.5 * kPi) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma_m);
  std::uniform_real_distribution<double> u01(0, 1);
  SyntheticScan s;
  s.walls = walls;
  bool previous_clutter = false;
  for (std::size_t i = 0; i < beams; ++i) {
    const double angle = angle_min_rad + static_cast<double>(i) * step_rad;
    double best = INFINITY;
    int who = -1;
    for (std::size_t k = 0; k < walls.size(); ++k) {
      const double r = hit(walls[k], angle);
      if (r < best) {
        best = r;
        who = static_cast<int>(k);
      }
    }
    if (!std::isfinite(best)) {
      previous_clutter = false;
      continue;  // no return
    }
    double r = best + noise(rng);
    const bool is_clutter = !previous_clutter && u01(rng) < clutter;
    if (is_clutter) {
      r = 0.3 + (best - 0.6) * u01(rng);  // in front of the wall, off it by > 0.3 m
      who = -1;
    }
    previous_clutter = is_clutter;
    s.points.emplace_back(r * std::cos(angle), r * std::sin(angle));
    s.beams.push_back(i);
    s.owner.push_back(who);
  }
  return s;
}

/// Walls filling disjoint angular sectors (a few beams of no return between them) at 1.5 -
/// 12 m, each beam meeting its wall at up to 60 degrees of incidence (beyond that the
/// returns thin out to gaps that rightly split the wall).
std::vector<Segment> random_walls(std::mt19937_64& rng, std::size_t count) {
  std::uniform_real_distribution<double> range(1.5, 12), u(-1, 1);
  std::vector<Segment> walls;
  const double sector = kPi / static_cast<double>(count);
  for (std::size_t k = 0; k < count; ++k) {
    const double lo = -0.5 * kPi + k * sector + 0.04, hi = lo + sector - 0.08;  // 4.6 deg gaps
    const double mid = 0.5 * (lo + hi), rho = range(rng);
    const double normal_angle = mid + u(rng) * (kPi / 3 - 0.5 * (hi - lo));
    const Vec2 n(std::cos(normal_angle), std::sin(normal_angle));
    const double c = rho * std::cos(normal_angle - mid);  // n . p = c through rho at mid
    auto at = [&](double a) {
      const Vec2 u(std::cos(a), std::sin(a));
      return Vec2(u * (c / n.dot(u)));
    };
    walls.push_back({at(lo), at(hi)});
  }
  return walls;
}

double angle_between(const Vec2& d, const Vec2& e) {
  return std::acos(std::min(1.0, std::abs(d.dot(e)) / (d.norm() * e.norm())));
}

double distance_to_line(const Vec2& p, const Segment& s) {
  const Vec2 d = (s.b - s.a).normalized();
  const Vec2 q = p - s.a;
  return std::abs(d.x() * q.y() - d.y() * q.x());
}

/// The structural promises: inliers increasing and disjoint, lines ordered by their first
/// inlier, direction unit from start to end, rms the inliers' residual, size limits.
void check_structure(const std::vector<Vec2>& pts, const std::vector<cl::Line2>& lines,
                     const cl::LineOptions& o) {
  std::vector<int> used(pts.size(), 0);
  for (std::size_t l = 0; l < lines.size(); ++l) {
    const cl::Line2& line = lines[l];
    ASSERT_GE(line.inliers.size(), o.min_points);
    EXPECT_TRUE(std::is_sorted(line.inliers.begin(), line.inliers.end()));
    if (l > 0) {
      EXPECT_LT(lines[l - 1].inliers.front(), line.inliers.front());
    }
    EXPECT_NEAR(line.direction.norm(), 1, 1e-12);
    EXPECT_GE((line.end - line.start).dot(line.direction), -1e-12);
    const Vec2 n(-line.direction.y(), line.direction.x());
    double sum2 = 0;
    for (const std::size_t i : line.inliers) {
      ASSERT_LT(i, pts.size());
      EXPECT_EQ(used[i]++, 0) << "point " << i << " in two lines";
      sum2 += std::pow(n.dot(pts[i] - line.centroid), 2);
    }
    EXPECT_NEAR(line.rms_m, std::sqrt(sum2 / line.inliers.size()), 1e-9);
  }
  EXPECT_LE(lines.size(), o.max_lines);
}

/// For a failure message: the lines holding wall k's returns, as beam ranges.
std::string describe(const SyntheticScan& s, const std::vector<cl::Line2>& lines, int k) {
  std::string out;
  for (const cl::Line2& l : lines) {
    std::size_t hits = 0;
    for (const std::size_t i : l.inliers) hits += s.owner[i] == k;
    if (hits > 0)
      out += "\n  line of " + std::to_string(l.inliers.size()) + " (" + std::to_string(hits) +
             " of the wall), beams " + std::to_string(s.beams[l.inliers.front()]) + "-" +
             std::to_string(s.beams[l.inliers.back()]);
  }
  return out;
}

TEST(ScanLines, RecoversRandomWallsWithNoiseAndClutter) {
  const cl::LineOptions o;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 2 + seed % 4;
    const double sigma = 0.004 + 0.002 * (seed % 5);  // 4 - 12 mm
    const SyntheticScan s = cast(random_walls(rng, count), 361, kPi / 360, sigma, 0.05, seed);
    const std::vector<cl::Line2> lines = cl::extract_lines(s.points, o, &s.beams);
    check_structure(s.points, lines, o);
    // Every line is (mostly) one wall: no line of clutter.
    std::vector<std::size_t> best_line(count, SIZE_MAX), best_hits(count, 0);
    for (std::size_t l = 0; l < lines.size(); ++l) {
      std::vector<std::size_t> hits(count, 0);
      for (const std::size_t i : lines[l].inliers)
        if (s.owner[i] >= 0) ++hits[s.owner[i]];
      const std::size_t k = std::max_element(hits.begin(), hits.end()) - hits.begin();
      EXPECT_GE(hits[k], 0.9 * lines[l].inliers.size()) << "line " << l;
      if (hits[k] > best_hits[k]) {
        best_hits[k] = hits[k];
        best_line[k] = l;
      }
    }
    // Every wall is one line with nearly all its returns, within the noise's tolerance.
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t returns = std::count(s.owner.begin(), s.owner.end(), static_cast<int>(k));
      ASSERT_NE(best_line[k], SIZE_MAX) << "wall " << k << " not found";
      EXPECT_GE(best_hits[k], 0.95 * returns) << "wall " << k << describe(s, lines, k);
      const cl::Line2& line = lines[best_line[k]];
      const Segment& w = s.walls[k];
      const double n = static_cast<double>(best_hits[k]);
      // TLS: offset sd ~ sigma / sqrt(n), angle sd ~ sigma sqrt(12 / n) / length.
      EXPECT_LE(distance_to_line(line.centroid, w), 6 * sigma / std::sqrt(n) + 1e-3);
      EXPECT_LE(angle_between(line.direction, w.b - w.a),
                6 * sigma * std::sqrt(12 / n) / line.length_m() + 1e-3);
      EXPECT_LE(line.rms_m, 1.5 * sigma + 1e-3);  // range noise, seen obliquely
    }
  }
}

TEST(ScanLines, OcclusionAndGapsSplitAWall) {
  const cl::LineOptions o;
  const Segment wall{{5, -6}, {5, 6}};
  // A pole of 0.2 m in front of the wall's middle (shorter than min_length_m).
  const SyntheticScan occluded = cast({wall, {{2, -0.1}, {2, 0.1}}}, 181, kPi / 180, 0.005, 0, 7);
  std::vector<cl::Line2> lines = cl::extract_lines(occluded.points, o, &occluded.beams);
  check_structure(occluded.points, lines, o);
  std::size_t on_wall = 0;
  for (const cl::Line2& l : lines) on_wall += distance_to_line(l.centroid, wall) < 0.02;
  EXPECT_EQ(on_wall, 2u) << "the pole splits the wall";

  // Dropped returns: up to max_gap_beams missing beams join, one more splits.
  const SyntheticScan full = cast({wall}, 181, kPi / 180, 0.005, 0, 8);
  ASSERT_EQ(cl::extract_lines(full.points, o, &full.beams).size(), 1u);
  for (const std::size_t missing : {o.max_gap_beams, o.max_gap_beams + 1}) {
    SCOPED_TRACE("missing " + std::to_string(missing));
    std::vector<Vec2> pts;
    std::vector<std::size_t> beams;
    for (std::size_t i = 0; i < full.points.size(); ++i) {
      if (full.beams[i] >= 90 && full.beams[i] < 90 + missing) continue;
      pts.push_back(full.points[i]);
      beams.push_back(full.beams[i]);
    }
    lines = cl::extract_lines(pts, o, &beams);
    check_structure(pts, lines, o);
    EXPECT_EQ(lines.size(), missing > o.max_gap_beams ? 2u : 1u);
    // Without beam numbers the inputs are consecutive beams: no beam gap, one line.
    EXPECT_EQ(cl::extract_lines(pts, o).size(), 1u);
  }

  // A spatial gap: two collinear walls 1 m apart (beyond max_gap_m) on the same beams.
  const SyntheticScan split =
      cast({{{5, -6}, {5, -0.5}}, {{5, 0.5}, {5, 6}}}, 181, kPi / 180, 0.005, 0, 9);
  lines = cl::extract_lines(split.points, o);
  check_structure(split.points, lines, o);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_LT(lines[0].end.y(), -0.4);
  EXPECT_GT(lines[1].start.y(), 0.4);
}

TEST(ScanLines, DeterministicForASeed) {
  std::mt19937_64 rng(5);
  const SyntheticScan s = cast(random_walls(rng, 5), 361, kPi / 360, 0.01, 0.05, 5);
  cl::LineOptions o;
  const auto a = cl::extract_lines(s.points, o, &s.beams);
  const auto b = cl::extract_lines(s.points, o, &s.beams);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t l = 0; l < a.size(); ++l) {
    EXPECT_EQ(a[l].inliers, b[l].inliers);
    EXPECT_EQ(a[l].centroid, b[l].centroid);
    EXPECT_EQ(a[l].direction, b[l].direction);
  }
  o.seed = 99;  // another stream: the same walls
  EXPECT_EQ(cl::extract_lines(s.points, o, &s.beams).size(), a.size());
}

TEST(ScanLines, DegenerateInputs) {
  const cl::LineOptions o;
  EXPECT_TRUE(cl::extract_lines({}, o).empty());
  EXPECT_TRUE(cl::extract_lines({{1, 0}, {1, 0.1}, {1, 0.2}}, o).empty());       // < min_points
  EXPECT_TRUE(cl::extract_lines(std::vector<Vec2>(20, Vec2(2, 1)), o).empty());  // one spot
  // Non-finite points are never inliers; the rest still make the line.
  std::vector<Vec2> pts;
  for (int i = 0; i < 30; ++i) pts.emplace_back(3, -1.5 + 0.1 * i);
  pts[10] = Vec2(NAN, 1);
  pts[20] = Vec2(INFINITY, 0);
  const auto lines = cl::extract_lines(pts, o);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].inliers.size(), 28u);
  EXPECT_NEAR(lines[0].length_m(), 2.9, 1e-9);
  EXPECT_NEAR(lines[0].rms_m, 0, 1e-12);
}

TEST(ScanLines, OptionsAreValidated) {
  const auto bad = [](auto change, const char* field) {
    cl::LineOptions o;
    change(o);
    const std::string m = o.validate();
    EXPECT_NE(m.find(field), std::string::npos) << m;
    try {
      cl::extract_lines({{1, 0}}, o);
      ADD_FAILURE() << field << ": no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  EXPECT_EQ(cl::LineOptions().validate(), "");
  bad([](cl::LineOptions& o) { o.distance_m = 0; }, "distance_m");
  bad([](cl::LineOptions& o) { o.distance_m = NAN; }, "distance_m");
  bad([](cl::LineOptions& o) { o.distance_per_m = -1; }, "distance_per_m");
  bad([](cl::LineOptions& o) { o.min_points = 1; }, "min_points");
  bad([](cl::LineOptions& o) { o.min_length_m = INFINITY; }, "min_length_m");
  bad([](cl::LineOptions& o) { o.max_gap_m = 0; }, "max_gap_m");
  bad([](cl::LineOptions& o) { o.iterations = 0; }, "iterations");
  bad([](cl::LineOptions& o) { o.max_lines = 0; }, "max_lines");
  bad([](cl::LineOptions& o) { o.sample_window = 0; }, "sample_window");
  const std::vector<Vec2> pts{{1, 0}, {1, 1}};
  const std::vector<std::size_t> short_beams{0}, unordered{3, 3};
  EXPECT_THROW(cl::extract_lines(pts, {}, &short_beams), std::invalid_argument);
  EXPECT_THROW(cl::extract_lines(pts, {}, &unordered), std::invalid_argument);
}

/// The largest valid run over every hypothesis RANSAC could draw (every pair at most
/// sample_window apart), by a direct implementation of the definition.
std::size_t brute_force_best_run(const SyntheticScan& s, const cl::LineOptions& o) {
  std::size_t best = 0;
  const std::size_t n = s.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n && j - i <= o.sample_window; ++j) {
      const Vec2 d = (s.points[j] - s.points[i]).normalized();
      const Vec2 nrm(-d.y(), d.x());
      std::vector<std::size_t> run;
      auto close_run = [&] {
        if (run.size() >= o.min_points &&
            std::abs(d.dot(s.points[run.back()] - s.points[run.front()])) >= o.min_length_m)
          best = std::max(best, run.size());
        run.clear();
      };
      for (std::size_t k = 0; k < n; ++k) {
        const double band = o.distance_m + o.distance_per_m * s.points[k].norm();
        if (std::abs(nrm.dot(s.points[k] - s.points[i])) > band) continue;
        if (!run.empty() && (s.beams[k] - s.beams[run.back()] - 1 > o.max_gap_beams ||
                             (s.points[k] - s.points[run.back()]).norm() > o.max_gap_m))
          close_run();
        run.push_back(k);
      }
      close_run();
    }
  }
  return best;
}

TEST(ScanLines, LargestLineMatchesBruteForceBestRun) {
  cl::LineOptions o;
  for (std::uint64_t seed = 1; seed <= 25; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(100 + seed);
    // Small scans: 61 beams over 60 degrees, 2-3 walls, clutter.
    std::vector<Segment> walls = random_walls(rng, 2 + seed % 2);
    for (Segment& w : walls) {  // squeeze the sectors into -30..30 degrees
      for (Vec2* p : {&w.a, &w.b}) {
        const double a = std::atan2(p->y(), p->x()) / 3, r = p->norm();
        *p = Vec2(r * std::cos(a), r * std::sin(a));
      }
    }
    const SyntheticScan s = cast(walls, 61, kPi / 180, 0.008, 0.08, seed, -kPi / 6);
    o.seed = seed;
    const auto lines = cl::extract_lines(s.points, o, &s.beams);
    const std::size_t oracle = brute_force_best_run(s, o);
    ASSERT_GT(oracle, 0u);
    std::size_t largest = 0;
    for (const auto& l : lines) largest = std::max(largest, l.inliers.size());
    // The refit may gain or lose a point at the band's edge.
    EXPECT_LE(std::abs(static_cast<long>(largest) - static_cast<long>(oracle)), 1)
        << "largest line " << largest << ", brute force " << oracle;
  }
}

}  // namespace
