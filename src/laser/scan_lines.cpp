// Lines in one 2D scan by sequential RANSAC (thesis sec. 4.1.1): hypotheses from two nearby
// returns, each scored by the contiguous run of inliers through its first sample point (a
// line is a run of consecutive beams without gaps, so only that run can become the line);
// the best run is refitted by total least squares, its run re-collected in the band of the
// refitted line and refitted once more, then removed, until no run is long enough.
#include "chronoscan/laser/scan_lines.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace chronoscan::laser {

std::string LineOptions::validate() const {
  if (!(distance_m > 0) || !std::isfinite(distance_m)) return "distance_m must be > 0 and finite";
  if (!(distance_per_m >= 0) || !std::isfinite(distance_per_m))
    return "distance_per_m must be >= 0 and finite";
  if (min_points < 2) return "min_points must be >= 2";
  if (!(min_length_m >= 0) || !std::isfinite(min_length_m))
    return "min_length_m must be >= 0 and finite";
  if (!(max_gap_m > 0) || !std::isfinite(max_gap_m)) return "max_gap_m must be > 0 and finite";
  if (iterations < 1) return "iterations must be >= 1";
  if (max_lines < 1) return "max_lines must be >= 1";
  if (sample_window < 1) return "sample_window must be >= 1";
  return "";
}

namespace {

/// SplitMix64: a fixed, portable stream (the standard distributions differ between
/// standard libraries, and the lines must not).
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, n) (n >= 1), by the multiply-shift map (bias < n / 2^64).
  std::size_t below(std::size_t n) {
    return static_cast<std::size_t>((static_cast<unsigned __int128>(next()) * n) >> 64);
  }
};

/// A hypothesis n . p = c (n unit) and the run of its inliers through the sample point,
/// as positions [first, last] among the still-unassigned points.
struct Run {
  Vec2 normal{0, 1};
  double offset = 0;
  std::size_t first = 0, last = 0;
  std::size_t count = 0;
  double length_m = 0;
};

struct Fit {
  Vec2 centroid{0, 0};
  Vec2 normal{0, 1};
  double offset = 0;
};

/// The state of one extraction: the still-unassigned points as parallel arrays, compacted
/// after each line so that a hypothesis touches only memory it needs.
struct Extraction {
  const LineOptions& o;
  double max_gap2_m2;
  std::int64_t max_skip;           ///< beams: o.max_gap_beams, clamped into the signed range
  std::vector<std::size_t> index;  ///< input index of each unassigned point, increasing
  std::vector<double> x, y, band;  ///< its coordinates and inlier half-band
  std::vector<std::int64_t> beam;  ///< its beam number
  std::vector<char> assigned;      ///< per input point
  Rng rng;
  std::vector<Line2> lines;

  Extraction(const std::vector<Vec2>& p, const LineOptions& options,
             const std::vector<std::size_t>* beams);
  void compact();
  bool inlier(const Run& h, std::size_t k) const {
    return std::abs(h.normal.x() * x[k] + h.normal.y() * y[k] - h.offset) <= band[k];
  }
  bool joined(std::size_t a, std::size_t b) const;  ///< inliers a < b may be in one run
  void grow(Run& h, std::size_t seed) const;
  bool hypothesis(Run& h);
  bool best_run(Run& best);
  Fit fit(const std::vector<std::size_t>& positions) const;
  void collect(const Run& h, std::vector<std::size_t>& out) const;
  void accept(const Run& run);
};

Extraction::Extraction(const std::vector<Vec2>& p, const LineOptions& options,
                       const std::vector<std::size_t>* beams)
    : o(options),
      max_gap2_m2(options.max_gap_m * options.max_gap_m),
      max_skip(static_cast<std::int64_t>(std::min<std::size_t>(options.max_gap_beams, 1ull << 62))),
      assigned(p.size(), 0),
      rng{options.seed} {
  index.reserve(p.size());
  x.reserve(p.size());
  y.reserve(p.size());
  band.reserve(p.size());
  beam.reserve(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!std::isfinite(p[i].x()) || !std::isfinite(p[i].y())) {
      assigned[i] = 1;  // never usable: treat as taken
      continue;
    }
    index.push_back(i);
    x.push_back(p[i].x());
    y.push_back(p[i].y());
    band.push_back(o.distance_m + o.distance_per_m * p[i].norm());  // range from the scanner
    beam.push_back(static_cast<std::int64_t>(beams ? (*beams)[i] : i));
  }
}

void Extraction::compact() {
  std::size_t w = 0;
  for (std::size_t k = 0; k < index.size(); ++k) {
    if (assigned[index[k]]) continue;
    index[w] = index[k];
    x[w] = x[k];
    y[w] = y[k];
    band[w] = band[k];
    beam[w] = beam[k];
    ++w;
  }
  index.resize(w);
  x.resize(w);
  y.resize(w);
  band.resize(w);
  beam.resize(w);
}

bool Extraction::joined(std::size_t a, std::size_t b) const {
  if (beam[b] - beam[a] - 1 > max_skip) return false;
  const double dx = x[b] - x[a], dy = y[b] - y[a];
  return dx * dx + dy * dy <= max_gap2_m2;
}

/// The run of h's inliers that contains `seed` (an inlier): outwards until a gap.
void Extraction::grow(Run& h, std::size_t seed) const {
  std::size_t count = 1, first = seed, last = seed;
  for (std::size_t k = seed; k-- > 0;) {
    if (beam[first] - beam[k] - 1 > max_skip) break;  // no later inlier could join
    if (!inlier(h, k)) continue;
    if (!joined(k, first)) break;
    first = k;
    ++count;
  }
  for (std::size_t k = seed + 1; k < index.size(); ++k) {
    if (beam[k] - beam[last] - 1 > max_skip) break;
    if (!inlier(h, k)) continue;
    if (!joined(last, k)) break;
    last = k;
    ++count;
  }
  h.first = first;
  h.last = last;
  h.count = count;
  const Vec2 d(-h.normal.y(), h.normal.x());
  h.length_m = std::abs(d.x() * (x[last] - x[first]) + d.y() * (y[last] - y[first]));
}

/// One RANSAC hypothesis: two unassigned points at most sample_window apart.
bool Extraction::hypothesis(Run& h) {
  const std::size_t m = index.size();
  const std::size_t a = rng.below(m - 1);
  const std::size_t b = a + 1 + rng.below(std::min(o.sample_window, m - 1 - a));
  const double dx = x[b] - x[a], dy = y[b] - y[a];
  const double len = std::sqrt(dx * dx + dy * dy);
  if (!(len > 1e-12)) return false;
  h.normal = Vec2(-dy / len, dx / len);
  h.offset = h.normal.x() * x[a] + h.normal.y() * y[a];
  grow(h, a);
  return true;
}

/// Up to o.iterations hypotheses; fewer once a larger run than the best would have been hit
/// with 99 % probability: a hypothesis lands on a given run of k of the m points when its
/// first sample does (k / m) and its second one is an inlier of that run (taken as 1/2).
bool Extraction::best_run(Run& best) {
  best.count = 0;
  Run h;
  const double m = static_cast<double>(index.size());
  std::size_t needed = o.iterations;
  for (std::size_t it = 0; it < needed; ++it) {
    if (!hypothesis(h)) continue;
    if (h.count < o.min_points || h.length_m < o.min_length_m) continue;
    if (h.count > best.count || (h.count == best.count && h.length_m > best.length_m)) {
      best = h;
      const double hit = 0.5 * static_cast<double>(best.count) / m;  // <= 1/2
      const double n = std::ceil(std::log(0.01) / std::log1p(-hit));
      if (n < static_cast<double>(needed)) needed = std::max(it + 1, static_cast<std::size_t>(n));
    }
  }
  return best.count > 0;
}

/// Total least squares through the points at `positions`: the normal is the eigenvector of
/// the scatter matrix's smaller eigenvalue (closed form for 2x2).
Fit Extraction::fit(const std::vector<std::size_t>& positions) const {
  double mx = 0, my = 0;
  for (const std::size_t k : positions) {
    mx += x[k];
    my += y[k];
  }
  const double n = static_cast<double>(positions.size());
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0, syy = 0;
  for (const std::size_t k : positions) {
    const double dx = x[k] - mx, dy = y[k] - my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  const double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);  // direction of largest spread
  Fit f;
  f.centroid = Vec2(mx, my);
  f.normal = Vec2(-std::sin(theta), std::cos(theta));
  f.offset = f.normal.dot(f.centroid);
  return f;
}

/// The inliers of h in its run [h.first, h.last].
void Extraction::collect(const Run& h, std::vector<std::size_t>& out) const {
  out.clear();
  for (std::size_t k = h.first; k <= h.last; ++k)
    if (inlier(h, k)) out.push_back(k);
}

/// The run becomes a line: refitted by total least squares, then the run of the refitted
/// line's inliers through the old run's best-fitting point is collected (it may reach past
/// the old run's extent: a two-point hypothesis drifts off a long wall, its refit does
/// not) and refitted once more; twice more at most while the run still changes.
void Extraction::accept(const Run& run) {
  std::vector<std::size_t> positions, grown;
  collect(run, positions);
  Fit f = fit(positions);
  for (int round = 0; round < 3; ++round) {
    Run h;
    h.normal = f.normal;
    h.offset = f.offset;
    std::size_t seed = positions.front();
    double best = INFINITY;
    for (const std::size_t k : positions) {
      const double r = std::abs(h.normal.x() * x[k] + h.normal.y() * y[k] - h.offset);
      if (r < best) {
        best = r;
        seed = k;
      }
    }
    if (!inlier(h, seed)) break;
    grow(h, seed);
    collect(h, grown);
    if (grown.size() < o.min_points || grown == positions) break;
    positions.swap(grown);
    f = fit(positions);
  }

  Line2 line;
  line.centroid = f.centroid;
  Vec2 d(-f.normal.y(), f.normal.x());
  const std::size_t p0 = positions.front(), p1 = positions.back();
  if (d.x() * (x[p1] - x[p0]) + d.y() * (y[p1] - y[p0]) < 0) d = -d;
  line.direction = d;
  const auto project = [&](std::size_t k) {
    return f.centroid + d * (d.x() * (x[k] - f.centroid.x()) + d.y() * (y[k] - f.centroid.y()));
  };
  line.start = project(p0);
  line.end = project(p1);
  double sum2 = 0;
  line.inliers.reserve(positions.size());
  for (const std::size_t k : positions) {
    const double r = f.normal.x() * x[k] + f.normal.y() * y[k] - f.offset;
    sum2 += r * r;
    line.inliers.push_back(index[k]);
    assigned[index[k]] = 1;
  }
  line.rms_m = std::sqrt(sum2 / static_cast<double>(positions.size()));
  lines.push_back(std::move(line));
}

}  // namespace

std::vector<Line2> extract_lines(const std::vector<Vec2>& points, const LineOptions& options,
                                 const std::vector<std::size_t>* beam_index) {
  if (const std::string m = options.validate(); !m.empty())
    throw std::invalid_argument("extract_lines: " + m);
  if (beam_index) {
    if (beam_index->size() != points.size())
      throw std::invalid_argument("extract_lines: beam_index and points differ in size");
    for (std::size_t i = 1; i < beam_index->size(); ++i)
      if (!((*beam_index)[i] > (*beam_index)[i - 1]))
        throw std::invalid_argument("extract_lines: beam_index must increase");
  }
  Extraction e(points, options, beam_index);
  while (e.lines.size() < options.max_lines && e.index.size() >= options.min_points &&
         e.index.size() >= 2) {
    Run best;
    if (!e.best_run(best)) break;
    e.accept(best);
    e.compact();
  }
  std::sort(e.lines.begin(), e.lines.end(),
            [](const Line2& a, const Line2& b) { return a.inliers.front() < b.inliers.front(); });
  return std::move(e.lines);
}

}  // namespace chronoscan::laser
