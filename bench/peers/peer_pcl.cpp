// PCL (Debian libpcl-dev 1.13) doing the benchmark's steps. File I/O with peer_common.hpp,
// excluded from the time.
//
//   peer_pcl --step normals --in X.ply --out Y.ply [--k 30] [--threads 2]
//       NormalEstimationOMP<PointXYZ, Normal>(threads), setKSearch(k), KdTreeFLANN search;
//       kd-tree build included (it happens in compute())
//   peer_pcl --step mesh --in X_mesh_in.ply --out M.ply --voxel V [--cutoff R]
//       MarchingCubesHoppe<PointNormal> on the given oriented points+normals, iso level 0.
//       PCL's grid spans the points' bounding box grown by setPercentageExtendGrid(p) and
//       has res cells per axis, so its cell is extent * (1 + p) / res: p is chosen to leave
//       at least two cells of margin on the thinnest axis (PCL skips the outermost layer of
//       cells) and res = ceil(extent * (1 + p) / V), which gives cells of at most V (the
//       sizes used are reported). --cutoff R: grid points farther than R from every input
//       point are undefined (setDistanceIgnore, which PCL 1.13 compares with the *squared*
//       nearest distance, so R * R is passed). MarchingCubes is single-threaded in PCL.
#include <pcl/common/common.h>
#include <pcl/conversions.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/marching_cubes_hoppe.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "peer_common.hpp"

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string step = args.str("step"), in = args.str("in"), out = args.str("out");
  const peer::Cloud c = peer::read_ply(in);
  const std::size_t n = c.size();
  char extra[512];
  if (step == "normals") {
    const int k = static_cast<int>(args.num("k", 30));
    const int threads = static_cast<int>(args.num("threads", 2));
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->resize(n);
    for (std::size_t i = 0; i < n; ++i)
      (*cloud)[i] =
          pcl::PointXYZ(static_cast<float>(c.xyz[3 * i]), static_cast<float>(c.xyz[3 * i + 1]),
                        static_cast<float>(c.xyz[3 * i + 2]));
    pcl::PointCloud<pcl::Normal> normals;
    const double s = peer::time_it([&] {
      pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(static_cast<unsigned>(threads));
      ne.setInputCloud(cloud);
      ne.setSearchMethod(
          pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
      ne.setKSearch(k);
      ne.compute(normals);
    });
    std::vector<double> nrm(3 * n);
    std::size_t nan = 0;
    for (std::size_t i = 0; i < n; ++i) {
      nan += !std::isfinite(normals[i].normal_x);
      for (int d = 0; d < 3; ++d) nrm[3 * i + d] = normals[i].normal[d];
    }
    peer::write_ply(out, c.xyz, nrm);
    std::snprintf(extra, sizeof extra, "\"k\":%d,\"nan_normals\":%zu", k, nan);
    peer::report("pcl", "normals", s, threads, n, extra);
  } else if (step == "mesh") {
    if (c.nrm.size() != 3 * n) throw std::runtime_error(in + ": no normals");
    const double voxel = args.num("voxel", 0), cutoff = args.num("cutoff", 0);
    if (!(voxel > 0)) throw std::runtime_error("--voxel must be > 0");
    pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>);
    cloud->resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      auto& p = (*cloud)[i];
      p.x = static_cast<float>(c.xyz[3 * i]);
      p.y = static_cast<float>(c.xyz[3 * i + 1]);
      p.z = static_cast<float>(c.xyz[3 * i + 2]);
      p.normal_x = static_cast<float>(c.nrm[3 * i]);
      p.normal_y = static_cast<float>(c.nrm[3 * i + 1]);
      p.normal_z = static_cast<float>(c.nrm[3 * i + 2]);
    }
    pcl::PointNormal lo, hi;
    pcl::getMinMax3D(*cloud, lo, hi);
    const Eigen::Array3d ext = (hi.getArray3fMap() - lo.getArray3fMap()).cast<double>();
    const double p = 4.0 * voxel / ext.minCoeff();
    int res[3];
    double cell[3];
    for (int d = 0; d < 3; ++d) {
      res[d] = static_cast<int>(std::ceil(ext[d] * (1 + p) / voxel));
      cell[d] = ext[d] * (1 + p) / res[d];
    }
    pcl::PolygonMesh mesh;
    const double s = peer::time_it([&] {
      pcl::MarchingCubesHoppe<pcl::PointNormal> mc;
      mc.setInputCloud(cloud);
      mc.setSearchMethod(
          pcl::search::KdTree<pcl::PointNormal>::Ptr(new pcl::search::KdTree<pcl::PointNormal>));
      mc.setIsoLevel(0.0f);
      mc.setGridResolution(res[0], res[1], res[2]);
      mc.setPercentageExtendGrid(static_cast<float>(p));
      if (cutoff > 0) mc.setDistanceIgnore(static_cast<float>(cutoff * cutoff));
      mc.reconstruct(mesh);
    });
    pcl::PointCloud<pcl::PointXYZ> verts;
    pcl::fromPCLPointCloud2(mesh.cloud, verts);
    std::vector<float> xyz(3 * verts.size());
    for (std::size_t i = 0; i < verts.size(); ++i)
      for (int d = 0; d < 3; ++d) xyz[3 * i + d] = verts[i].data[d];
    std::vector<std::int32_t> tri;
    tri.reserve(3 * mesh.polygons.size());
    for (const auto& poly : mesh.polygons) {
      if (poly.vertices.size() != 3) continue;
      const auto a = poly.vertices[0], b = poly.vertices[1], cc = poly.vertices[2];
      // PCL emits a triangle soup; drop zero-area ones (repeated positions), which a mesh
      // reader rejects as degenerate.
      const Eigen::Vector3f pa = verts[a].getVector3fMap(), pb = verts[b].getVector3fMap(),
                            pc = verts[cc].getVector3fMap();
      if ((pb - pa).cross(pc - pa).squaredNorm() == 0.0f) continue;
      tri.push_back(static_cast<std::int32_t>(a));
      tri.push_back(static_cast<std::int32_t>(b));
      tri.push_back(static_cast<std::int32_t>(cc));
    }
    peer::write_mesh_ply(out, xyz, tri);
    std::snprintf(extra, sizeof extra,
                  "\"voxel\":%.9g,\"cell\":[%.9g,%.9g,%.9g],\"grid\":[%d,%d,%d],"
                  "\"percentage_extend\":%.6g,\"cutoff\":%.9g,\"triangles\":%zu,"
                  "\"vertices\":%zu",
                  voxel, cell[0], cell[1], cell[2], res[0], res[1], res[2], p, cutoff,
                  mesh.polygons.size(), verts.size());
    peer::report("pcl", "mesh", s, 1, n, extra);
  } else {
    throw std::runtime_error("unknown --step " + step);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "peer_pcl: %s\n", e.what());
  return 1;
}
