// chronoscan::cloud doing the benchmark's steps, timed like the peers (file I/O excluded):
//
//   ours --step normals --in X.ply --out Y.ply [--k 30] [--threads 2]
//        kd-tree build + tangent planes (PCA, fixed k); writes the points with the normals
//   ours --step orient --in X_orient_in.ply --out Y.ply [--k 12] [--mode mst|mst_vp|vp]
//        [--cross-edge-weight 1] [--conflict-weight 1]
//        orient_normals on the points and their given normals (mst_vp/vp use the viewpoints)
//   ours --step mesh --in X_mesh_in.ply --out Y.ply [--voxel 0] [--cutoff 0]
//        Hoppe's surface from the given oriented points+normals: rho/delta estimate (unless
//        --cutoff, used as rho with delta 0), signed distance, marching cubes at --voxel
//        (0 = rho, the library default)
#include <cstdio>
#include <string>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/marching_cubes.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/cloud/orientation.hpp"
#include "chronoscan/cloud/signed_distance.hpp"
#include "peer_common.hpp"

namespace cc = chronoscan::cloud;

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string step = args.str("step"), in = args.str("in"), out = args.str("out");
  const unsigned threads = static_cast<unsigned>(args.num("threads", 2));
  cc::PointCloud cloud = cc::read_point_cloud(in);
  const std::size_t n = cloud.size();
  char extra[512];
  if (step == "normals") {
    cc::NormalOptions o;
    o.k = static_cast<std::size_t>(args.num("k", 30));
    o.threads = threads;
    cc::TangentPlanes planes;
    const double s = peer::time_it([&] {
      const cc::KdTree tree(cloud.points);
      planes = cc::estimate_tangent_planes(cloud.points, tree, o);
    });
    cc::PointCloud res;
    res.points = cloud.points;
    res.normals = planes.normals;
    cc::write_ply(out, res);
    std::snprintf(extra, sizeof extra, "\"k\":%zu", o.k);
    peer::report("ours", "normals", s, static_cast<int>(threads), n, extra);
  } else if (step == "orient") {
    cc::OrientOptions o;
    o.k = static_cast<std::size_t>(args.num("k", 12));
    o.threads = threads;
    o.cross_edge_weight = args.num("cross-edge-weight", o.cross_edge_weight);
    o.conflict_weight = args.num("conflict-weight", o.conflict_weight);
    const std::string mode = args.str("mode", "mst_vp");
    o.mode = mode == "mst"  ? cc::OrientMode::kMst
             : mode == "vp" ? cc::OrientMode::kViewpoint
                            : cc::OrientMode::kMstViewpoints;
    const std::vector<cc::Vec3> none;
    const auto& views = mode == "mst" ? none : cloud.viewpoints;
    auto normals = cloud.normals;
    cc::OrientSummary sum;
    const double s =
        peer::time_it([&] { sum = cc::orient_normals(cloud.points, &normals, views, o); });
    cc::PointCloud res;
    res.points = cloud.points;
    res.normals = normals;
    cc::write_ply(out, res);
    std::snprintf(extra, sizeof extra, "\"k\":%zu,\"mode\":\"%s\",\"components\":%zu", o.k,
                  mode.c_str(), sum.components);
    peer::report("ours", "orient_" + mode, s, static_cast<int>(threads), n, extra);
  } else if (step == "mesh") {
    const double cutoff = args.num("cutoff", 0);
    cc::MarchingCubesOptions mo;
    mo.voxel = args.num("voxel", 0);
    mo.threads = threads;
    cc::TriangleMesh mesh;
    cc::MarchingCubesSummary sum;
    cc::DensityNoise dn{cutoff, 0};
    const double s = peer::time_it([&] {
      const cc::KdTree tree(cloud.points);
      if (!(cutoff > 0))
        dn = cc::estimate_density_noise(cloud.points, cloud.normals, cloud.points, tree, threads);
      cc::SdfOptions so;
      so.rho = dn.rho;
      so.delta = dn.delta;
      const cc::SignedDistance sdf(cloud.points, cloud.normals, so, dn);
      mesh = cc::marching_cubes(sdf, mo, &sum);
    });
    cc::write_mesh_ply(out, mesh);
    std::snprintf(extra, sizeof extra,
                  "\"voxel\":%.9g,\"band\":%.9g,\"cutoff\":%.9g,\"rho\":%.9g,\"delta\":%.9g,"
                  "\"triangles\":%zu,\"vertices\":%zu,\"field_evaluations\":%zu",
                  sum.voxel, sum.band, dn.rho + dn.delta, dn.rho, dn.delta, mesh.triangle_count(),
                  mesh.vertex_count(), sum.field_evaluations);
    peer::report("ours", "mesh", s, static_cast<int>(threads), n, extra);
  } else {
    throw std::runtime_error("unknown --step " + step);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "ours: %s\n", e.what());
  return 1;
}
