// Locating the truncated-pyramid target in nodding-laser data (thesis sec. 4.2.3): crop,
// iterative RANSAC, normals flipped towards the sensor, spherical k-means (Algorithm 7, app.
// E) seeded from the RANSAC planes, the gate, the plane assignment and the front/back split,
// then the model fit of eq. (4.12) (target_fit.cpp). Each stage is a member of Locator.
#include "chronoscan/calib/target_laser.hpp"

#include <cmath>
#include <stdexcept>

#include "chronoscan/calib/spherical_kmeans.hpp"
#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "target_fit.hpp"
#include "target_laser_stages.hpp"

namespace chronoscan::calib {

namespace {

using detail::Locator;

constexpr double kDegToRad = M_PI / 180.0;

}  // namespace

namespace detail {

bool Locator::fail(const std::string& message) {
  result.ok = false;
  result.message = message;
  common::note(log, "target-laser: " + message);
  return false;
}

bool Locator::crop(const cloud::PointCloud& cloud_laser) {
  for (const Vec3& p : cloud_laser.points)
    if (p.allFinite() && options.crop.contains(p)) points.push_back(p);
  result.cropped_points = points.size();
  common::note(log, "target-laser: crop: " + std::to_string(points.size()) + " of " +
                        std::to_string(cloud_laser.size()) + " points in the box");
  const std::size_t need = kTargetPlanes * options.min_plane_points;
  if (points.empty()) return fail("crop box holds 0 points");
  if (points.size() < need)
    return fail("crop box holds " + std::to_string(points.size()) + " points, fewer than the " +
                std::to_string(need) + " a target needs (6 planes x min_plane_points)");
  return true;
}

bool Locator::ransac() {
  RansacPlaneOptions o = options.ransac;
  o.seed = options.seed;
  planes = extract_planes(points, o);
  result.ransac_planes = planes.size();
  std::string sizes;
  for (const PlaneFit& p : planes) sizes += " " + std::to_string(p.inliers.size());
  common::note(log, "target-laser: RANSAC: " + std::to_string(planes.size()) + " planes (inliers" +
                        sizes + ")");
  if (planes.empty()) return fail("no plane found in the crop box (RANSAC)");
  return true;
}

bool Locator::estimate_normals() {
  cloud::NormalOptions no;
  no.k = std::min<std::size_t>(static_cast<std::size_t>(options.normal_neighbours), points.size());
  no.threads = 1;
  const cloud::KdTree tree(points);
  const cloud::TangentPlanes tp = cloud::estimate_tangent_planes(points, tree, no);
  normals = tp.normals;
  // Sec. 4.2.3: a normal pointing away from the sensor (negative dot product with the
  // direction to it) is reversed.
  for (std::size_t j = 0; j < points.size(); ++j)
    if (normals[j].dot(options.sensor_origin - points[j]) < 0) normals[j] = -normals[j];
  common::note(log, "target-laser: normals: k = " + std::to_string(no.k) + ", flipped towards " +
                        "the sensor");
  return true;
}

bool Locator::cluster() {
  // Seeds: the RANSAC planes' normals turned towards the sensor, merged when closer than
  // merge_deg (the front and back planes share a direction), completed by the model's
  // directions where RANSAC missed a side (sec. 4.2.3 notes it can miss planes).
  const double merge_cos = std::cos(options.merge_deg * kDegToRad);
  std::vector<Vec3> seeds;
  std::vector<std::size_t> support;
  for (const PlaneFit& p : planes) {
    Vec3 centroid = Vec3::Zero();
    for (std::size_t i : p.inliers) centroid += points[i];
    centroid /= static_cast<double>(p.inliers.size());
    Vec3 n = p.normal;
    if (n.dot(options.sensor_origin - centroid) < 0) n = -n;
    bool merged = false;
    for (std::size_t s = 0; s < seeds.size() && !merged; ++s)
      if (seeds[s].dot(n) > merge_cos) merged = true, support[s] += p.inliers.size();
    if (!merged) seeds.push_back(n), support.push_back(p.inliers.size());
  }
  const std::size_t from_ransac = seeds.size();
  complete_seeds(seeds, support);
  kmeans = spherical_kmeans(normals, seeds, options.kmeans_max_iterations);
  common::note(log, "target-laser: spherical k-means: " + std::to_string(seeds.size()) +
                        " seeds from " + std::to_string(from_ransac) + " RANSAC directions and " +
                        "the model, " + std::to_string(kmeans.iterations) + " iterations" +
                        (kmeans.converged ? "" : " (not converged)"));
  return true;
}

bool Locator::gate() {
  const double gate_cos = std::cos(options.gate_deg * kDegToRad);
  cluster_of.assign(points.size(), -1);
  counts.assign(kmeans.centres.size(), 0);
  for (std::size_t j = 0; j < points.size(); ++j) {
    const int c = kmeans.assignment[j];
    if (normals[j].dot(kmeans.centres[c]) >= gate_cos) {
      cluster_of[j] = c;
      ++counts[c];
    } else {
      ++result.gated_out;
    }
  }
  std::string sizes;
  for (std::size_t c = 0; c < counts.size(); ++c) {
    const Vec3& m = kmeans.centres[c];
    sizes += " " + std::to_string(counts[c]) + " (" + std::to_string(m.x()).substr(0, 5) + "," +
             std::to_string(m.y()).substr(0, 5) + "," + std::to_string(m.z()).substr(0, 5) + ")";
  }
  common::note(log, "target-laser: gate: " + std::to_string(result.gated_out) +
                        " normals further than " + std::to_string(options.gate_deg) +
                        " deg from their centre dropped; clusters:" + sizes);
  return true;
}

bool Locator::split_front_back() {
  std::vector<std::size_t> pool;
  for (std::size_t j = 0; j < points.size(); ++j)
    if (cluster_of[j] == roles.front) pool.push_back(j);
  RansacPlaneOptions o = options.ransac;
  o.min_inliers = options.min_gated_points;
  o.seed = options.seed + 1;
  const std::optional<PlaneFit> a = ransac_plane(points, pool, o);
  if (!a) return fail("target seen edge-on: no plane among the front/back points (RANSAC)");
  std::vector<char> in_a(points.size(), 0);
  for (std::size_t i : a->inliers) in_a[i] = 1;
  std::vector<std::size_t> rest;
  for (std::size_t j : pool)
    if (!in_a[j]) rest.push_back(j);
  o.seed = options.seed + 2;
  const std::optional<PlaneFit> b = rest.size() >= 3 ? ransac_plane(points, rest, o) : std::nullopt;
  // The front is nearer the sensor along the shared normal (which points at the sensor).
  const Vec3 f = kmeans.centres[roles.front];
  auto mean_height = [&](const std::vector<std::size_t>& indices) {
    double s = 0;
    for (std::size_t i : indices) s += f.dot(points[i]);
    return s / static_cast<double>(std::max<std::size_t>(indices.size(), 1));
  };
  bool a_front = false;
  if (b) {
    a_front = mean_height(a->inliers) > mean_height(b->inliers);
  } else {
    // Our addition: the small front plane often keeps too few normals through the gate. One
    // plane is the front if the sides' points lie behind it, else the back; the fit and the
    // refinement find the other from the model.
    std::vector<std::size_t> sides;
    for (std::size_t j = 0; j < points.size(); ++j)
      if (cluster_of[j] >= 0 && cluster_of[j] != roles.front) sides.push_back(j);
    if (sides.empty())
      return fail("target seen edge-on: only one of the front and back planes found (" +
                  std::to_string(rest.size()) + " points off the first)");
    a_front = mean_height(sides) < mean_height(a->inliers);
  }
  labels.assign(points.size(), -1);
  const TargetPlane a_plane = a_front ? TargetPlane::kFront : TargetPlane::kBack;
  const TargetPlane b_plane = a_front ? TargetPlane::kBack : TargetPlane::kFront;
  for (std::size_t i : a->inliers) labels[i] = static_cast<int>(a_plane);
  if (b)
    for (std::size_t i : b->inliers) labels[i] = static_cast<int>(b_plane);
  for (int k = 0; k < 4; ++k)
    for (std::size_t j = 0; j < points.size(); ++j)
      if (roles.side[k] >= 0 && cluster_of[j] == roles.side[k])
        labels[j] = static_cast<int>(kSideRoles[k]);
  common::note(log, "target-laser: classified:" + plane_counts());
  return true;
}

bool Locator::first_fit() {
  PlanePoints by_plane;
  for (std::size_t j = 0; j < points.size(); ++j)
    if (labels[j] >= 0) by_plane[labels[j]].push_back(points[j]);
  // The rotation from the directions found (front/back and the sides that have points).
  const auto planes = target_planes(model);
  std::vector<Vec3> model_normals = {planes[static_cast<int>(TargetPlane::kFront)].normal};
  std::vector<Vec3> found = {kmeans.centres[roles.front]};
  std::vector<double> weights = {static_cast<double>(counts[roles.front])};
  for (int k = 0; k < 4; ++k)
    if (roles.side[k] >= 0) {
      model_normals.push_back(planes[static_cast<int>(kSideRoles[k])].normal);
      found.push_back(kmeans.centres[roles.side[k]]);
      weights.push_back(static_cast<double>(counts[roles.side[k]]));
    }
  return fit(
      initial_pose(model, by_plane, rotation_from_directions(model_normals, found, weights)));
}

bool Locator::fit(const Isometry3& start) {
  PlanePoints by_plane;
  for (std::size_t j = 0; j < points.size(); ++j)
    if (labels[j] >= 0) by_plane[labels[j]].push_back(points[j]);
  const ModelFit f = fit_model(model, by_plane, start, options.max_iterations);
  result.iterations = f.iterations;
  result.rms_m = f.rms_m;
  common::note(log, "target-laser: model fit: rms " + std::to_string(1000 * f.rms_m) + " mm, " +
                        std::to_string(f.iterations) + " iterations");
  if (!f.converged) return fail(f.message);
  result.T_laser_target = f.T_laser_target;
  result.covariance = f.covariance;
  return true;
}

std::string Locator::plane_counts() {
  result.plane_points = {};
  for (std::size_t j = 0; j < points.size(); ++j)
    if (labels[j] >= 0) ++result.plane_points[labels[j]];
  std::string text;
  for (int i = 0; i < kTargetPlanes; ++i)
    text += std::string(" ") + target_plane_name(static_cast<TargetPlane>(i)) + " " +
            std::to_string(result.plane_points[i]);
  return text;
}

bool Locator::finish() {
  common::note(log, "target-laser: planes:" + plane_counts());
  for (int i = 0; i < kTargetPlanes; ++i)
    if (result.plane_points[i] < options.min_plane_points)
      return fail(std::string("target seen edge-on: the ") +
                  target_plane_name(static_cast<TargetPlane>(i)) + " plane has " +
                  std::to_string(result.plane_points[i]) + " points (min_plane_points " +
                  std::to_string(options.min_plane_points) + ")");
  if (result.rms_m > options.max_rms_m)
    return fail("the model fits the target's points badly: rms " +
                std::to_string(1000 * result.rms_m).substr(0, 5) + " mm > max_rms_m");
  const auto corners = target_corners(model);
  for (int i = 0; i < kTargetCorners; ++i)
    result.corners_laser[i] = result.T_laser_target * corners[i];
  result.ok = true;
  return true;
}

}  // namespace detail

TargetLaserResult locate_target_in_laser(const cloud::PointCloud& cloud_laser,
                                         const TargetModel& model,
                                         const TargetLaserOptions& options, common::LogSink* log) {
  std::string problem = options.validate();
  if (problem.empty()) problem = model.validate();
  if (!problem.empty()) throw std::invalid_argument(problem);
  Locator L{model, options, log};
  if (L.crop(cloud_laser) && L.ransac()) {
    const bool thesis = L.estimate_normals() && L.cluster() && L.gate() && L.assign_roles() &&
                        L.split_front_back() && L.first_fit() && L.refine() && L.finish();
    // Our addition: the same refinement started from the board plane (target_laser_refine.cpp);
    // the start whose fit holds more points wins, and the thesis's refusal stands when both
    // fail.
    Locator B{model, options, log};
    B.points = L.points;
    B.planes = L.planes;
    B.result.cropped_points = L.result.cropped_points;
    B.result.ransac_planes = L.result.ransac_planes;
    const bool board = B.board_start() && B.refine() && B.finish();
    if (board && (!thesis || B.assigned() > L.assigned())) {
      B.result.gated_out = L.result.gated_out;
      L.result = B.result;
      L.labels = B.labels;
      common::note(log, "target-laser: the fit started from the board plane holds more points");
    }
  }
  L.result.points = L.points;
  L.result.labels = L.labels;
  L.result.labels.resize(L.points.size(), -1);
  return L.result;
}

}  // namespace chronoscan::calib
