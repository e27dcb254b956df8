// The lines of a sub-cloud's scans in 3D, thesis sec. 4.1.1 (scan_planes.hpp): RANSAC lines
// in each slice's 2D scan (scan_lines.hpp), lifted onto the sub-cloud's points and refitted
// there, each with its scan's viewpoint in the sub-cloud's frame.
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/laser/scan_planes.hpp"

namespace chronoscan::laser {

namespace {

/// Slices either side whose points take part in a slice's rigid fit (a slice's points lie
/// in one fan, often along one or two lines: the neighbours' make the fit well posed).
constexpr std::size_t kViewWindow = 2;

// Per slice, what the rigid fit vehicle -> sub-cloud frame needs: sums of p, q and q p^T.
struct CrossSums {
  double n = 0;
  Vec3 p = Vec3::Zero(), q = Vec3::Zero();
  Eigen::Matrix3d qp = Eigen::Matrix3d::Zero();

  void add(const CrossSums& o) {
    n += o.n;
    p += o.p;
    q += o.q;
    qp += o.qp;
  }
};

// The stages of subcloud_lines, with their state.
struct LineLifting {
  const MotionInput& in;
  const SubCloud& sub;
  const std::vector<Vec3>& points;
  const LineOptions& o;
  std::vector<std::size_t> offset;  // per slice of the sub-cloud: its first point
  std::vector<CrossSums> sums;
  std::vector<Line3> out;

  LineLifting(const MotionInput& i, const SubCloud& s, const std::vector<Vec3>& p,
              const LineOptions& opts)
      : in(i), sub(s), points(p), o(opts) {}

  void index_slices(const std::vector<std::size_t>& slice_of);
  Vec3 viewpoint(std::size_t j) const;
  void lift(std::size_t j, const Line2& l2, const Vec3& view);
};

void LineLifting::index_slices(const std::vector<std::size_t>& slice_of) {
  if (slice_of.size() != points.size())
    throw std::invalid_argument("subcloud_lines: slice_of and points differ in size");
  std::size_t at = 0;
  for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j) {
    const ScanSlice& sl = in.slices[j];
    const std::size_t n = sl.point_index.size();
    if (at + n > points.size() || (n > 0 && (slice_of[at] != j || slice_of[at + n - 1] != j)))
      throw std::invalid_argument(
          "subcloud_lines: points are not the sub-cloud's (use subcloud_points)");
    offset.push_back(at);
    CrossSums s;
    for (std::size_t k = 0; k < n; ++k) {
      const Vec3& p = in.vehicle.points[sl.point_index[k]];
      const Vec3& q = points[at + k];
      s.n += 1;
      s.p += p;
      s.q += q;
      s.qp += q * p.transpose();
    }
    sums.push_back(s);
    at += n;
  }
  if (at != points.size())
    throw std::invalid_argument("subcloud_lines: more points than the sub-cloud's slices hold");
}

// The sensor during slice j in the sub-cloud's frame: its vehicle-frame viewpoint moved by
// the rigid transform that takes the vehicle-frame points of slices j +- kViewWindow onto
// the sub-cloud's (Kabsch; the transform changes by millimetres over those scans).
Vec3 LineLifting::viewpoint(std::size_t j) const {
  const std::size_t r = j - sub.first_slice;
  const std::size_t a = r >= kViewWindow ? r - kViewWindow : 0;
  const std::size_t b = std::min(sums.size() - 1, r + kViewWindow);
  CrossSums s;
  for (std::size_t k = a; k <= b; ++k) s.add(sums[k]);
  const Vec3 pm = s.p / s.n, qm = s.q / s.n;
  const Eigen::Matrix3d H = s.qp - s.n * qm * pm.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  const Vec3& v = in.vehicle.viewpoints.empty()
                      ? Vec3::Zero().eval()
                      : in.vehicle.viewpoints[in.slices[j].point_index.front()];
  // Points along one line leave the rotation about it free: then only the shift is kept.
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(1) > 1e-6 * sv(0))) return qm + (v - pm);
  return qm + R * (v - pm);
}

// The line's inliers in 3D, refitted by total least squares (PCA); dropped if the 3D fit is
// worse than the 2D inlier band (motion and the nod within one sweep bend a line by
// millimetres: more means a bad lift).
void LineLifting::lift(std::size_t j, const Line2& l2, const Vec3& view) {
  Line3 l;
  l.slice = j;
  l.viewpoint = view;
  l.points.reserve(l2.inliers.size());
  const std::size_t at = offset[j - sub.first_slice];
  Vec3 c = Vec3::Zero();
  for (std::size_t i : l2.inliers) {
    l.points.push_back(at + i);
    c += points[at + i];
  }
  if (l.points.size() < 2) return;
  c /= static_cast<double>(l.points.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (std::size_t i : l.points) S += (points[i] - c) * (points[i] - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S / static_cast<double>(l.points.size()));
  l.centroid = c;
  l.direction = es.eigenvectors().col(2).normalized();
  const Vec3& first = points[l.points.front()];
  const Vec3& last = points[l.points.back()];
  if (l.direction.dot(last - first) < 0) l.direction = -l.direction;
  l.start = c + (first - c).dot(l.direction) * l.direction;
  l.end = c + (last - c).dot(l.direction) * l.direction;
  l.rms_m = std::sqrt(std::max(0.0, es.eigenvalues()(0) + es.eigenvalues()(1)));
  if (l.rms_m > o.distance_m + o.distance_per_m * l2.centroid.norm()) return;
  out.push_back(std::move(l));
}

}  // namespace

std::vector<Line3> subcloud_lines(const MotionInput& input, const SubCloud& sub,
                                  const std::vector<Vec3>& points,
                                  const std::vector<std::size_t>& slice_of,
                                  const LineOptions& options) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  if (sub.end_slice > input.slices.size() || sub.first_slice > sub.end_slice)
    throw std::invalid_argument("subcloud_lines: the sub-cloud's slices are not in the input");
  LineLifting s(input, sub, points, options);
  s.index_slices(slice_of);
  for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j) {
    const ScanSlice& sl = input.slices[j];
    if (sl.points_2d.size() < options.min_points) continue;
    const std::vector<Line2> lines2 = extract_lines(sl.points_2d, options, &sl.beams);
    if (lines2.empty()) continue;
    const Vec3 view = s.viewpoint(j);
    for (const Line2& l2 : lines2) s.lift(j, l2, view);
  }
  return std::move(s.out);
}

}  // namespace chronoscan::laser
