// locate_target_in_laser's options, the crop box text, the assignment of the k-means
// directions to the target's planes (thesis sec. 4.2.3: "trivially assigned ... based on
// their relative orientation") and the classified cloud.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/calib/target_laser.hpp"
#include "chronoscan/common/text.hpp"
#include "target_laser_stages.hpp"

namespace chronoscan::calib {

namespace {

constexpr double kDegToRad = M_PI / 180.0;
/// An inclined side's normal lies 10-85 deg from the front's (the default model: 45, 53).
constexpr double kSideMinDeg = 10, kSideMaxDeg = 85;
/// A side's cluster lies within this of the model's angle between that side and the front.
constexpr double kSideToleranceDeg = 12;

bool finite(const Vec3& v) { return v.allFinite(); }

}  // namespace

CropBox parse_crop_box(const std::string& text, const std::string& field) {
  std::vector<double> v;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    double x = 0;
    const std::string token = text.substr(pos, comma - pos);
    if (common::parse_real(token, &x) != common::NumberStatus::kOk)
      throw std::invalid_argument(field + ": '" + token + "' is not a finite number (expected " +
                                  "xmin,ymin,zmin,xmax,ymax,zmax in metres)");
    v.push_back(x);
    pos = comma + 1;
  }
  if (v.size() != 6)
    throw std::invalid_argument(field +
                                ": expected 6 numbers xmin,ymin,zmin,xmax,ymax,zmax, found " +
                                std::to_string(v.size()));
  CropBox box;
  box.min = Vec3(v[0], v[1], v[2]);
  box.max = Vec3(v[3], v[4], v[5]);
  if (!(box.min.array() < box.max.array()).all())
    throw std::invalid_argument(field + ": each minimum must be < its maximum");
  return box;
}

std::string TargetLaserOptions::validate() const {
  const std::string p = "TargetLaserOptions.";
  if (!finite(crop.min) || !finite(crop.max) || !(crop.min.array() < crop.max.array()).all())
    return p + "crop must be finite with min < max componentwise";
  if (!finite(sensor_origin)) return p + "sensor_origin must be finite";
  const std::string r = ransac.validate();
  if (!r.empty()) return p + "ransac: " + r;
  if (normal_neighbours < 3 || normal_neighbours > 65535)
    return p + "normal_neighbours must be in [3, 65535]";
  if (!std::isfinite(gate_deg) || !(gate_deg > 0 && gate_deg < 90))
    return p + "gate_deg must be in (0, 90)";
  if (kmeans_max_iterations < 1) return p + "kmeans_max_iterations must be >= 1";
  if (min_plane_points < 3) return p + "min_plane_points must be >= 3";
  if (min_gated_points < 3) return p + "min_gated_points must be >= 3";
  if (refine_rounds < 0) return p + "refine_rounds must be >= 0";
  if (!std::isfinite(refine_sigmas) || !(refine_sigmas > 0)) return p + "refine_sigmas must be > 0";
  if (!std::isfinite(edge_margin_m) || !(edge_margin_m >= 0))
    return p + "edge_margin_m must be >= 0";
  if (!std::isfinite(max_rms_m) || !(max_rms_m > 0)) return p + "max_rms_m must be > 0";
  if (max_iterations < 1) return p + "max_iterations must be >= 1";
  if (!std::isfinite(merge_deg) || !(merge_deg >= 0 && merge_deg < 90))
    return p + "merge_deg must be in [0, 90)";
  if (!finite(up_hint) || !(up_hint.norm() > 0)) return p + "up_hint must be finite and non-zero";
  return {};
}

namespace detail {

std::array<Vec3, 4> Locator::model_sides(const Vec3& front) const {
  Vec3 up = options.up_hint - options.up_hint.dot(front) * front;
  if (!(up.norm() > 1e-6)) up = front.unitOrthogonal();
  Eigen::Matrix3d R;
  R.col(2) = front;
  R.col(1) = up.normalized();
  R.col(0) = R.col(1).cross(R.col(2));
  const auto p = target_planes(model);
  std::array<Vec3, 4> out;
  for (int k = 0; k < 4; ++k) out[k] = R * p[static_cast<int>(kSideRoles[k])].normal;
  return out;
}

void Locator::complete_seeds(std::vector<Vec3>& seeds,
                             const std::vector<std::size_t>& support) const {
  const double match_cos = std::cos(15 * kDegToRad), other_cos = std::cos(20 * kDegToRad);
  int best = -1;
  std::size_t best_score = 0;
  for (std::size_t f = 0; f < seeds.size(); ++f) {
    // The front and back planes hold the most points (the board is large) and the model's
    // sides should be among the other directions.
    std::size_t matched = 0;
    for (const Vec3& side : model_sides(seeds[f]))
      for (std::size_t s = 0; s < seeds.size(); ++s)
        if (s != f && side.dot(seeds[s]) > match_cos) ++matched;
    const std::size_t score = support[f] * (1 + matched);
    if (best < 0 || score > best_score) best = static_cast<int>(f), best_score = score;
  }
  if (best < 0) return;
  // The front/back direction, each side as RANSAC saw it (or as the model predicts it), then
  // the other scene planes RANSAC found (a floor, a wall) so that they keep their points.
  std::vector<Vec3> out = {seeds[best]};
  for (const Vec3& side : model_sides(seeds[best])) {
    Vec3 seed = side;
    double closest = match_cos;
    for (const Vec3& s : seeds)
      if (side.dot(s) > closest) closest = side.dot(s), seed = s;
    out.push_back(seed);
  }
  for (const Vec3& s : seeds) {
    bool near = false;
    for (std::size_t i = 0; i < 5; ++i) near = near || s.dot(out[i]) > other_cos;
    if (!near) out.push_back(s);
  }
  seeds.swap(out);
}

// For each candidate front/back direction f, the inclined sides are the clusters 10-85 deg
// from it; projected onto the plane across f, the top one points along the up hint, the
// bottom one against it, the right one along up x f (the target's x = y x z), the left one
// against that. The candidate filling the most roles (then holding the most points) wins.
bool Locator::assign_roles() {
  const int k = static_cast<int>(kmeans.centres.size());
  const double cos45 = std::cos(45 * kDegToRad);
  const double side_lo = std::cos(kSideMaxDeg * kDegToRad),
               side_hi = std::cos(kSideMinDeg * kDegToRad);
  // Each side's angle from the front normal in the model (top/bottom 37 deg, left/right 45
  // deg by default): a cluster further from it than kSideToleranceDeg is not that side (the
  // normals of neighbourhoods along one scan line scatter round the line's axis).
  const auto planes = target_planes(model);
  std::array<double, 4> side_angle{};
  for (int role = 0; role < 4; ++role)
    side_angle[role] = std::acos(std::clamp(
        planes[static_cast<int>(kSideRoles[role])].normal.dot(Vec3::UnitZ()), -1.0, 1.0));
  int best_found = -1;
  std::size_t best_points = 0;
  std::size_t populated = 0;
  for (int c = 0; c < k; ++c) populated += counts[c] >= options.min_gated_points ? 1 : 0;
  for (int f = 0; f < k; ++f) {
    if (counts[f] < 2 * options.min_gated_points) continue;
    const Vec3& n = kmeans.centres[f];
    Vec3 up = options.up_hint - options.up_hint.dot(n) * n;
    if (!(up.norm() > 0.2 * options.up_hint.norm())) continue;  // facing along the up hint
    up.normalize();
    const Vec3 right = up.cross(n);
    Roles roles_f;
    roles_f.front = f;
    std::array<std::size_t, 4> held{};
    for (int c = 0; c < k; ++c) {
      const double cf = kmeans.centres[c].dot(n);
      if (c == f || counts[c] < options.min_gated_points || cf < side_lo || cf > side_hi) continue;
      const Vec3 across = (kmeans.centres[c] - cf * n).normalized();
      const double along[4] = {across.dot(up), -across.dot(up), -across.dot(right),
                               across.dot(right)};
      for (int role = 0; role < 4; ++role)
        if (along[role] > cos45 && counts[c] > held[role] &&
            std::abs(std::acos(std::clamp(cf, -1.0, 1.0)) - side_angle[role]) <
                kSideToleranceDeg * kDegToRad) {
          held[role] = counts[c];
          roles_f.side[role] = c;
        }
    }
    int found = 0;
    std::size_t total = counts[f];
    for (int role = 0; role < 4; ++role)
      if (roles_f.side[role] >= 0) ++found, total += held[role];
    // The front/back direction holds the most points (the board is large); among candidates
    // with a vertical and a horizontal side, the largest wins.
    const bool usable = (roles_f.side[0] >= 0 || roles_f.side[1] >= 0) &&
                        (roles_f.side[2] >= 0 || roles_f.side[3] >= 0);
    const bool best_usable = best_found >= 0 && (roles.side[0] >= 0 || roles.side[1] >= 0) &&
                             (roles.side[2] >= 0 || roles.side[3] >= 0);
    (void)total;
    if (best_found < 0 || (usable && !best_usable) ||
        (usable == best_usable && counts[f] > best_points)) {
      best_found = found;
      best_points = counts[f];
      roles = roles_f;
    }
  }
  const std::size_t directions = best_found < 0 ? std::min<std::size_t>(populated, 4)
                                                : static_cast<std::size_t>(best_found) + 1;
  // The thesis asks for all 5. Our relaxation: the front/back direction, one of top and bottom
  // and one of left and right fix the first fit's rotation and translation; the refinement
  // then finds the missing side's points from the fitted model.
  const bool enough = best_found >= 0 && (roles.side[0] >= 0 || roles.side[1] >= 0) &&
                      (roles.side[2] >= 0 || roles.side[3] >= 0);
  if (!enough)
    return fail("target seen edge-on: only " + std::to_string(directions) +
                " of 5 plane directions found");
  common::note(log, "target-laser: " + std::to_string(directions) + " of 5 plane directions found");
  return true;
}

}  // namespace detail

cloud::PointCloud classified_cloud(const TargetLaserResult& result) {
  static const cloud::Rgb kColours[kTargetPlanes] = {
      {220, 30, 30}, {30, 60, 220}, {30, 180, 60}, {230, 200, 30}, {200, 40, 200}, {30, 200, 220}};
  cloud::PointCloud c;
  c.points = result.points;
  c.colors.reserve(c.points.size());
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const int label = i < result.labels.size() ? result.labels[i] : -1;
    c.colors.push_back(label >= 0 && label < kTargetPlanes ? kColours[label]
                                                           : cloud::Rgb{128, 128, 128});
  }
  return c;
}

}  // namespace chronoscan::calib
