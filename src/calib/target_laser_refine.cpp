// The refinement of the located target (our addition, not the thesis's): after the thesis's
// classification (sec. 4.2.3) and the first fit of eq. (4.12), every cropped point is
// re-assigned to the model face of the fitted pose that it lies on -- inside the face's
// polygon by at least TargetLaserOptions::edge_margin_m and within refine_sigmas fit RMS of
// its plane -- and the model refitted, until the labels settle. The normals' gate drops most
// of a small face's points at the density of a nodding laser (their neighbourhoods straddle
// an edge or are too noisy for 5 deg); the re-assignment uses every good point instead, and
// the margin keeps out the points whose footprint straddles an edge (mixed returns at the
// board's rim, fig. 4.9).
#include <algorithm>
#include <cmath>
#include <limits>

#include "target_fit.hpp"
#include "target_laser_stages.hpp"

namespace chronoscan::calib::detail {

namespace {

/// Smallest inward distance of q (on the face's plane) to the edges of the convex polygon
/// `face` with normal n: negative outside.
double inside_distance(const std::array<Vec3, 4>& face, const Vec3& n, const Vec3& q) {
  const Vec3 centre = 0.25 * (face[0] + face[1] + face[2] + face[3]);
  double inside = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) {
    const Vec3& a = face[k];
    Vec3 e = n.cross(face[(k + 1) % 4] - a).normalized();
    if (e.dot(centre - a) < 0) e = -e;
    inside = std::min(inside, e.dot(q - a));
  }
  return inside;
}

}  // namespace

FaceGeometry::FaceGeometry(const TargetModel& model)
    : faces(target_faces(model)), planes(target_planes(model)) {
  const auto c = target_corners(model);
  base = {c[4], c[5], c[6], c[7]};
}

int FaceGeometry::face_of(const Vec3& p_target, double max_distance_m, double margin_m) const {
  int best = -1;
  double best_distance = max_distance_m;
  for (int i = 0; i < kTargetPlanes; ++i) {
    const Vec3& n = planes[i].normal;
    const double d = std::abs(n.dot(p_target - planes[i].point));
    if (d > best_distance) continue;
    const Vec3 q = p_target - n.dot(p_target - planes[i].point) * n;
    if (inside_distance(faces[i], n, q) < margin_m) continue;
    // The back board is hidden where the pyramid stands on it.
    if (i == static_cast<int>(TargetPlane::kBack) && inside_distance(base, n, q) > -margin_m)
      continue;
    best = i;
    best_distance = d;
  }
  return best;
}

bool Locator::refine() {
  const FaceGeometry geometry(model);
  std::size_t changed = 0;
  int round = 0;
  for (; round < options.refine_rounds; ++round) {
    const Isometry3 T_target_laser = result.T_laser_target.inverse();
    const double max_distance = options.refine_sigmas * std::max(result.rms_m, kMinSigmaM);
    std::vector<int> next(points.size(), -1);
    for (std::size_t j = 0; j < points.size(); ++j)
      next[j] = geometry.face_of(T_target_laser * points[j], max_distance, options.edge_margin_m);
    changed = 0;
    for (std::size_t j = 0; j < points.size(); ++j) changed += next[j] != labels[j] ? 1 : 0;
    if (changed == 0) break;
    labels.swap(next);
    if (!fit(result.T_laser_target)) return false;
  }
  common::note(log, "target-laser: refinement: " + std::to_string(round) + " rounds of " +
                        "re-assignment to the fitted model's faces (" + std::to_string(changed) +
                        " labels changed in the last), rms " + std::to_string(1000 * result.rms_m) +
                        " mm");
  return true;
}

std::size_t Locator::assigned() const {
  std::size_t n = 0;
  for (int label : labels) n += label >= 0 ? 1 : 0;
  return n;
}

bool Locator::board_start() {
  if (planes.empty()) return fail("no plane found in the crop box (RANSAC)");
  const PlaneFit& board = planes.front();  // the best supported
  Vec3 n = board.normal;
  double offset = board.offset;
  Vec3 centroid = Vec3::Zero();
  for (std::size_t i : board.inliers) centroid += points[i];
  centroid /= static_cast<double>(board.inliers.size());
  if (n.dot(options.sensor_origin - centroid) < 0) n = -n, offset = -offset;
  // The pyramid: the points between the board and the front plane.
  Vec3 pyramid = Vec3::Zero();
  std::size_t count = 0;
  for (const Vec3& p : points) {
    const double height = n.dot(p) - offset;
    if (height > 0.25 * model.depth_m && height < model.depth_m + 0.05) pyramid += p, ++count;
  }
  if (count < options.min_gated_points)
    return fail("target seen edge-on: " + std::to_string(count) + " points in front of the board");
  pyramid /= static_cast<double>(count);
  Vec3 up = options.up_hint - options.up_hint.dot(n) * n;
  if (!(up.norm() > 1e-6)) up = n.unitOrthogonal();
  Isometry3 T = Isometry3::Identity();
  T.linear().col(2) = n;
  T.linear().col(1) = up.normalized();
  T.linear().col(0) = T.linear().col(1).cross(n);
  T.translation() = pyramid - (n.dot(pyramid) - offset) * n;
  result.T_laser_target = T;
  result.rms_m = kStartSigmaM;
  labels.assign(points.size(), -1);
  common::note(log, "target-laser: board start: " + std::to_string(count) +
                        " points in front of the board plane");
  return true;
}

}  // namespace chronoscan::calib::detail
