#include "chronoscan/cloud/reconstruction.hpp"

#include <chrono>
#include <stdexcept>

#include "chronoscan/cloud/kdtree.hpp"

namespace chronoscan::cloud {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
template <class T>
std::vector<T> keep_only(const std::vector<T>& v, const std::vector<bool>& keep) {
  std::vector<T> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    if (keep[i]) out.push_back(v[i]);
  return out;
}
}  // namespace

std::string ReconstructionOptions::validate() const {
  if (auto m = normals.validate(); !m.empty()) return "normals: " + m;
  if (auto m = orientation.validate(); !m.empty()) return "orientation: " + m;
  if (auto m = sdf.validate(); !m.empty()) return "signed distance: " + m;
  if (auto m = marching_cubes.validate(); !m.empty()) return "marching cubes: " + m;
  return {};
}

ReconstructionResult reconstruct_surface(const PointCloud& cloud,
                                         const ReconstructionOptions& options,
                                         const std::function<void(const std::string&)>& progress) {
  if (auto m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  if (auto m = cloud.validate(); !m.empty()) throw std::invalid_argument("cloud: " + m);
  if (cloud.empty()) throw std::invalid_argument("cloud: no points");
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  ReconstructionResult r;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<Vec3> viewpoints = cloud.viewpoints;
  if (options.use_input_normals) {
    if (!cloud.has_normals()) throw std::invalid_argument("use_input_normals: the cloud has none");
    r.planes.centres = cloud.points;
    r.planes.normals = cloud.normals;
    r.planes.variation.assign(cloud.size(), 0.0f);
    r.planes.k_used.assign(cloud.size(), 0);
    r.planes.status.assign(cloud.size(), 0);
  } else {
    say("tangent planes");
    const KdTree tree(cloud.points);
    r.planes = estimate_tangent_planes(cloud.points, tree, options.normals, cloud.viewpoints);
    const std::vector<bool> keep = keep_mask(r.planes);
    if (r.planes.dropped > 0) {
      r.planes.centres = keep_only(r.planes.centres, keep);
      r.planes.normals = keep_only(r.planes.normals, keep);
      r.planes.variation = keep_only(r.planes.variation, keep);
      r.planes.k_used = keep_only(r.planes.k_used, keep);
      r.planes.status = keep_only(r.planes.status, keep);
      if (viewpoints.size() == cloud.size()) viewpoints = keep_only(viewpoints, keep);
    }
    r.seconds_normals = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    if (options.orientation.mode != OrientMode::kNone) {
      say("orientation");
      r.orientation =
          orient_normals(r.planes.centres, &r.planes.normals, viewpoints, options.orientation);
    }
    r.seconds_orientation = seconds_since(t0);
  }
  if (r.planes.centres.empty()) throw std::invalid_argument("cloud: every point was dropped");
  t0 = std::chrono::steady_clock::now();
  say("signed distance");
  const KdTree centre_tree(r.planes.centres);
  DensityNoise dn{options.sdf.rho, options.sdf.delta};
  if (!(dn.rho > 0) || !(dn.delta > 0)) {
    const DensityNoise est =
        estimate_density_noise(r.planes.centres, r.planes.normals, cloud.points, centre_tree);
    if (!(dn.rho > 0)) dn.rho = est.rho;
    if (!(dn.delta > 0)) dn.delta = est.delta;
  }
  r.density_noise = dn;
  const SignedDistance sdf(r.planes.centres, r.planes.normals, options.sdf, dn);
  say("marching cubes");
  r.mesh = marching_cubes(sdf, options.marching_cubes, &r.marching_cubes);
  r.seconds_mesh = seconds_since(t0);
  return r;
}

}  // namespace chronoscan::cloud
