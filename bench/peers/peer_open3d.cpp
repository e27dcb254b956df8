// Open3D (Debian libopen3d-dev 0.16) doing the benchmark's steps; threads via OpenMP
// (OMP_NUM_THREADS, set by run.sh). File I/O with peer_common.hpp, excluded from the time.
//
//   peer_open3d --step normals --in X.ply --out Y.ply [--k 30] [--fast 1]
//       PointCloud::EstimateNormals(KDTreeSearchParamKNN(k), fast) on a cloud without
//       normals (the kd-tree build is inside the call)
//   peer_open3d --step orient --in X_orient_in.ply --out Y.ply [--k 12]
//       PointCloud::OrientNormalsConsistentTangentPlane(k) on the given normals
#include <omp.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/utility/Logging.h>

#include <cstdio>
#include <string>

#include "peer_common.hpp"

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string step = args.str("step"), in = args.str("in"), out = args.str("out");
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  const peer::Cloud c = peer::read_ply(in);
  const std::size_t n = c.size();
  open3d::geometry::PointCloud pc;
  pc.points_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    pc.points_[i] = {c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]};
  const int threads = omp_get_max_threads();
  const int k = static_cast<int>(args.num("k", step == "normals" ? 30 : 12));
  double s = 0;
  char extra[256];
  if (step == "normals") {
    const bool fast = args.num("fast", 1) != 0;
    s = peer::time_it([&] { pc.EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(k), fast); });
    std::snprintf(extra, sizeof extra, "\"k\":%d,\"fast_normal_computation\":%s", k,
                  fast ? "true" : "false");
  } else if (step == "orient") {
    if (c.nrm.size() != 3 * n) throw std::runtime_error(in + ": no normals");
    pc.normals_.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      pc.normals_[i] = {c.nrm[3 * i], c.nrm[3 * i + 1], c.nrm[3 * i + 2]};
    s = peer::time_it([&] { pc.OrientNormalsConsistentTangentPlane(static_cast<size_t>(k)); });
    std::snprintf(extra, sizeof extra, "\"k\":%d", k);
  } else {
    throw std::runtime_error("unknown --step " + step);
  }
  std::vector<double> nrm(3 * n);
  for (std::size_t i = 0; i < n && pc.normals_.size() == n; ++i)
    for (int d = 0; d < 3; ++d) nrm[3 * i + d] = pc.normals_[i][d];
  peer::write_ply(out, c.xyz, nrm);
  peer::report("open3d", step, s, threads, n, extra);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "peer_open3d: %s\n", e.what());
  return 1;
}
