// Planes from the lines of successive 2D scans, thesis sec. 4.1.1, fig. 4.3, eq. (4.2)
// (scan_planes.hpp): the clustering. The lines themselves: subcloud_lines.cpp.
#include "chronoscan/laser/scan_planes.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::laser {

namespace {

constexpr double kDeg = M_PI / 180.0;
/// Two lines seed a plane only if their directions differ by at most this x
/// max_line_angle_deg: on a side wall the nodding fan's lines turn by about the elevation
/// step between their scans (~1.6 degrees per scan at the thesis's nod).
constexpr double kSeedAngleFactor = 2;
/// ... and their extents along the first line overlap by this fraction of the shorter one:
/// lines of different surfaces that share (nearly) one fan plane, as at the nod's extremes,
/// lie side by side, not over each other.
constexpr double kSeedOverlap = 0.25;
/// Lines closer than this x distance_m to each other's infinite line are collinear: they
/// extend one cluster's line instead of spanning a plane.
constexpr double kCollinearFactor = 0.25;

/// Count, mean and scatter about the mean; merged by the parallel-axis rule.
struct Moments {
  double n = 0;
  Vec3 mean = Vec3::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();

  void add(const Moments& o) {
    if (o.n == 0) return;
    const double m = n + o.n;
    const Vec3 d = o.mean - mean;
    scatter += o.scatter + (n * o.n / m) * d * d.transpose();
    mean += (o.n / m) * d;
    n = m;
  }
};

Moments moments_of(const std::vector<std::size_t>& idx, const std::vector<Vec3>& points) {
  Moments m;
  if (idx.empty()) return m;
  m.n = static_cast<double>(idx.size());
  for (std::size_t i : idx) m.mean += points[i];
  m.mean /= m.n;
  for (std::size_t i : idx) {
    const Vec3 d = points[i] - m.mean;
    m.scatter += d * d.transpose();
  }
  return m;
}

/// Eigenvalues (ascending, of the covariance scatter / n) and eigenvectors.
struct Pca {
  Eigen::Vector3d values = Eigen::Vector3d::Zero();
  Eigen::Matrix3d vectors = Eigen::Matrix3d::Identity();
};

Pca pca(const Moments& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m.scatter / std::max(1.0, m.n));
  return {es.eigenvalues().cwiseMax(0.0), es.eigenvectors()};
}

double line_distance(const Line3& l, const Vec3& p) {
  const Vec3 d = p - l.centroid;
  return (d - d.dot(l.direction) * l.direction).norm();
}

double segment_distance(const Line3& l, const Vec3& p) {
  const Vec3 e = l.end - l.start;
  const double len2 = e.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - l.start).dot(e) / len2, 0.0, 1.0) : 0.0;
  return (p - (l.start + t * e)).norm();
}

// How close two segments come (at an end of one of them: they do not cross).
double segment_gap(const Line3& a, const Line3& b) {
  return std::min({segment_distance(a, b.start), segment_distance(a, b.end),
                   segment_distance(b, a.start), segment_distance(b, a.end)});
}

// One cluster of lines (fig. 4.3): while its lines are collinear it has no plane yet.
struct Cluster {
  std::vector<std::size_t> lines;
  std::vector<std::size_t> slices;  // distinct slices of its lines
  Moments m;
  bool planar = false;
  Vec3 normal = Vec3::UnitZ();
  double offset = 0;
  std::size_t last_slice = 0;
  Vec3 viewpoint_sum = Vec3::Zero();
};

/// Joining an established plane beats extending a line, which beats seeding a plane; within
/// a rank the smaller score wins.
enum class Rank { kPlane = 0, kCollinear = 1, kSeed = 2 };

struct Candidate {
  std::size_t cluster = 0;
  Rank rank = Rank::kSeed;
  double score = std::numeric_limits<double>::infinity();  // m: RMS distance, or the gap
  Moments merged;
  bool becomes_planar = false;

  bool better_than(const Candidate& o) const {
    return rank != o.rank ? rank < o.rank : score < o.score;
  }
};

// The clustering's stages, with their state.
struct PlaneClustering {
  const std::vector<Line3>& lines;
  const std::vector<Vec3>& points;
  const PlaneOptions& o;
  std::vector<Moments> line_moments;
  std::vector<Vec3> scan_normal;  // per line: its scan's fan plane (zero if unknown)
  std::vector<Cluster> open, closed;
  double sin_angle = 0, seed_cos = 0, collinear_m = 0, max_scan_cos = 1;

  PlaneClustering(const std::vector<Line3>& l, const std::vector<Vec3>& p, const PlaneOptions& op)
      : lines(l), points(p), o(op) {
    sin_angle = std::sin(o.max_line_angle_deg * kDeg);
    seed_cos = std::cos(std::min(89.0, kSeedAngleFactor * o.max_line_angle_deg) * kDeg);
    collinear_m = kCollinearFactor * o.distance_m;
    max_scan_cos = std::cos(o.min_scan_angle_deg * kDeg);
  }

  void check_input() const;
  void close_stale(std::size_t slice);
  double plane_rms(const Vec3& n, double d, const Line3& l, double limit) const;
  bool test_planar(const Cluster& c, std::size_t li, Candidate& cand) const;
  bool test_seed(const Cluster& c, std::size_t li, Candidate& cand) const;
  void add_line(std::size_t li);
  std::vector<ScanPlane> finish();
};

void PlaneClustering::check_input() const {
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i > 0 && lines[i].slice < lines[i - 1].slice)
      throw std::invalid_argument("planes_from_lines: lines must be in slice order (line " +
                                  std::to_string(i) + ")");
    for (std::size_t p : lines[i].points)
      if (p >= points.size())
        throw std::invalid_argument("planes_from_lines: line " + std::to_string(i) +
                                    " has a point index beyond the points");
  }
}

// Clusters not extended for max_slice_gap slices are closed.
void PlaneClustering::close_stale(std::size_t slice) {
  std::size_t k = 0;
  for (std::size_t i = 0; i < open.size(); ++i) {
    if (open[i].last_slice + o.max_slice_gap < slice)
      closed.push_back(std::move(open[i]));
    else if (k++ != i)  // (a vector moved onto itself is left empty)
      open[k - 1] = std::move(open[i]);
  }
  open.resize(k);
}

// RMS distance of the line's points to the plane n.p = d, or infinity if any is farther
// than `limit`.
double PlaneClustering::plane_rms(const Vec3& n, double d, const Line3& l, double limit) const {
  const double inf = std::numeric_limits<double>::infinity();
  // The ends first: most rejections need no pass over the points.
  const double slack = limit + 3 * l.rms_m;
  if (std::abs(n.dot(l.start) - d) > slack || std::abs(n.dot(l.end) - d) > slack) return inf;
  double ss = 0;
  for (std::size_t p : l.points) {
    const double e = n.dot(points[p]) - d;
    if (std::abs(e) > limit) return inf;
    ss += e * e;
  }
  return std::sqrt(ss / std::max<std::size_t>(1, l.points.size()));
}

// A line joins a cluster with a plane if its direction lies within max_line_angle_deg of
// the plane and all its points within distance_m of it. A plane meets a scan's fan plane in
// one line: a second line of a scan the cluster already has must be collinear with it.
bool PlaneClustering::test_planar(const Cluster& c, std::size_t li, Candidate& cand) const {
  const Line3& l = lines[li];
  if (std::abs(l.direction.dot(c.normal)) > sin_angle) return false;
  if (std::abs(c.normal.dot(scan_normal[li])) > max_scan_cos) return false;
  if (c.last_slice == l.slice) {
    bool collinear = false;
    for (auto k = c.lines.rbegin(); k != c.lines.rend() && lines[*k].slice == l.slice; ++k)
      collinear = collinear || std::max(line_distance(lines[*k], l.start),
                                        line_distance(lines[*k], l.end)) <= o.distance_m;
    if (!collinear) return false;
  }
  cand.rank = Rank::kPlane;
  cand.score = plane_rms(c.normal, c.offset, l, o.distance_m);
  cand.merged = c.m;
  cand.merged.add(line_moments[li]);
  cand.becomes_planar = true;
  return std::isfinite(cand.score);
}

// A cluster of collinear lines: a collinear line extends it; a line of another scan that
// is coplanar with it, but not collinear, nearly parallel, overlapping and near (any two
// parallel lines are coplanar: nearness tells a wall's next line from another surface's),
// makes it a plane.
bool PlaneClustering::test_seed(const Cluster& c, std::size_t li, Candidate& cand) const {
  const Line3& l = lines[li];
  const Line3& a = lines[c.lines.front()];
  if (std::abs(l.direction.dot(a.direction)) < seed_cos) return false;
  const double sep = std::max({line_distance(a, l.start), line_distance(a, l.end),
                               line_distance(l, a.start), line_distance(l, a.end)});
  cand.merged = c.m;
  cand.merged.add(line_moments[li]);
  if (sep <= collinear_m) {  // the same 3D line (an occluded stretch, the nod's extreme)
    cand.rank = Rank::kCollinear;
    cand.score = sep;
    cand.becomes_planar = false;
    return true;
  }
  // Every line of one scan lies in that scan's fan plane: never a plane from one scan.
  if (std::find(c.slices.begin(), c.slices.end(), l.slice) != c.slices.end()) return false;
  const auto along = [&a](const Vec3& p) { return (p - a.start).dot(a.direction); };
  const double a_len = (a.end - a.start).norm(), l_len = (l.end - l.start).norm();
  const double lo = std::max(0.0, std::min(along(l.start), along(l.end)));
  const double hi = std::min(a_len, std::max(along(l.start), along(l.end)));
  if (hi - lo < kSeedOverlap * std::min(a_len, l_len)) return false;
  const double gap = segment_gap(a, l);
  if (gap > o.max_seed_gap_m) return false;
  const Pca p = pca(cand.merged);
  const Vec3 n = p.vectors.col(0);
  const double d = n.dot(cand.merged.mean);
  // Nearly the lines' own fan planes: lines of different surfaces in (nearly) one fan.
  if (std::abs(n.dot(scan_normal[li])) > max_scan_cos ||
      std::abs(n.dot(scan_normal[c.lines.front()])) > max_scan_cos)
    return false;
  for (std::size_t k : c.lines)
    if (std::abs(lines[k].direction.dot(n)) > sin_angle ||
        !std::isfinite(plane_rms(n, d, lines[k], o.distance_m)))
      return false;
  if (std::abs(l.direction.dot(n)) > sin_angle) return false;
  if (!std::isfinite(plane_rms(n, d, l, o.distance_m))) return false;
  cand.rank = Rank::kSeed;
  cand.score = gap;
  cand.becomes_planar = true;
  return true;
}

void PlaneClustering::add_line(std::size_t li) {
  const Line3& l = lines[li];
  if (l.points.size() < 2) return;  // no direction to test
  close_stale(l.slice);
  Candidate best;
  bool found = false;
  for (std::size_t k = 0; k < open.size(); ++k) {
    Candidate cand;
    cand.cluster = k;
    const bool ok = open[k].planar ? test_planar(open[k], li, cand) : test_seed(open[k], li, cand);
    if (ok && (!found || cand.better_than(best))) {
      best = cand;
      found = true;
    }
  }
  if (!found) {
    Cluster c;
    c.lines = {li};
    c.slices = {l.slice};
    c.m = line_moments[li];
    c.last_slice = l.slice;
    c.viewpoint_sum = l.viewpoint;
    open.push_back(std::move(c));
    return;
  }
  Cluster& c = open[best.cluster];
  c.lines.push_back(li);
  if (std::find(c.slices.begin(), c.slices.end(), l.slice) == c.slices.end())
    c.slices.push_back(l.slice);
  c.m = best.merged;
  c.last_slice = std::max(c.last_slice, l.slice);
  c.viewpoint_sum += l.viewpoint;
  c.planar = best.becomes_planar;
  if (c.planar) {  // the plane so far (PCA on all its points)
    c.normal = pca(c.m).vectors.col(0);
    c.offset = c.normal.dot(c.m.mean);
  }
}

std::vector<ScanPlane> PlaneClustering::finish() {
  for (Cluster& c : open) closed.push_back(std::move(c));
  open.clear();
  std::sort(closed.begin(), closed.end(),
            [](const Cluster& a, const Cluster& b) { return a.lines.front() < b.lines.front(); });
  std::vector<ScanPlane> out;
  for (const Cluster& c : closed) {
    if (!c.planar || c.lines.size() < o.min_lines || c.m.n < static_cast<double>(o.min_points))
      continue;
    const Pca p = pca(c.m);
    ScanPlane s;
    s.normal = p.vectors.col(0).normalized();
    s.centroid = c.m.mean;
    // Towards the sensor: its lines' mean viewpoint.
    const Vec3 view = c.viewpoint_sum / static_cast<double>(c.lines.size());
    if (s.normal.dot(view - s.centroid) < 0) s.normal = -s.normal;
    s.offset_m = s.normal.dot(s.centroid);
    s.area_m2 = 12 * std::sqrt(p.values(1) * p.values(2));
    if (s.area_m2 < o.min_area_m2) continue;
    s.rms_m = std::sqrt(p.values(0));
    s.points = static_cast<std::size_t>(c.m.n);
    s.lines = c.lines.size();
    s.line_index = c.lines;
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

std::string PlaneOptions::validate() const {
  if (!(distance_m > 0) || !std::isfinite(distance_m))
    return "PlaneOptions.distance_m must be > 0 and finite";
  if (!(max_line_angle_deg > 0 && max_line_angle_deg < 90))
    return "PlaneOptions.max_line_angle_deg must be in (0, 90)";
  if (max_slice_gap < 1) return "PlaneOptions.max_slice_gap must be >= 1";
  if (!(max_seed_gap_m > 0) || !std::isfinite(max_seed_gap_m))
    return "PlaneOptions.max_seed_gap_m must be > 0 and finite";
  if (!(min_scan_angle_deg >= 0 && min_scan_angle_deg < 90))
    return "PlaneOptions.min_scan_angle_deg must be in [0, 90)";
  if (min_lines < 2) return "PlaneOptions.min_lines must be >= 2";
  if (min_points < 3) return "PlaneOptions.min_points must be >= 3";
  if (!(min_area_m2 >= 0) || !std::isfinite(min_area_m2))
    return "PlaneOptions.min_area_m2 must be >= 0 and finite";
  return {};
}

std::vector<ScanPlane> planes_from_lines(const std::vector<Line3>& lines,
                                         const std::vector<Vec3>& points,
                                         const PlaneOptions& options) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  PlaneClustering c(lines, points, options);
  c.check_input();
  c.line_moments.reserve(lines.size());
  for (const Line3& l : lines) {
    c.line_moments.push_back(moments_of(l.points, points));
    const Vec3 m = l.direction.cross(l.centroid - l.viewpoint);  // the scan's fan plane
    c.scan_normal.push_back(m.norm() > 1e-9 ? Vec3(m.normalized()) : Vec3::Zero());
  }
  for (std::size_t i = 0; i < lines.size(); ++i) c.add_line(i);
  return c.finish();
}

}  // namespace chronoscan::laser
