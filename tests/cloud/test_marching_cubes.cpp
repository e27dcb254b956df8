// Marching cubes: the generated case table (all 256 sign configurations and every choice
// on ambiguous faces), analytic fields (sphere, torus) with exact oracles, sparse visiting
// against a brute-force count, undefined corners, and Hoppe reconstructions end to end,
// including the honeycomb of Fig. 2.11 with and without the sec. 2.5 cutoff.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <tuple>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/marching_cubes.hpp"
#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/signed_distance.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"

namespace cc = chronoscan::cloud;
namespace md = chronoscan::cloud::mc_detail;

namespace {

// The test's own cube model: corner c at (c & 1, c >> 1 & 1, c >> 2 & 1).
cc::Vec3 corner_pos(int c) { return cc::Vec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

// Faces as (axis, side): the set of corners with that coordinate.
bool corner_on_face(int c, int face) { return ((c >> (face / 2)) & 1) == (face & 1); }
bool edge_on_face(int e, int face) {
  return corner_on_face(md::edge_corner(e, 0), face) && corner_on_face(md::edge_corner(e, 1), face);
}

std::vector<cc::Vec3> fibonacci_sphere(std::size_t n, const cc::Vec3& c, double r) {
  std::vector<cc::Vec3> p;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double rr = std::sqrt(1 - z * z), phi = golden * static_cast<double>(i);
    p.push_back(c + r * cc::Vec3(rr * std::cos(phi), rr * std::sin(phi), z));
  }
  return p;
}

long euler(const cc::MeshTopology& t) {
  return static_cast<long>(t.vertices) - static_cast<long>(t.edges) +
         static_cast<long>(t.triangles);
}

}  // namespace

// ---- the table ----------------------------------------------------------------------

TEST(MarchingCubesTable, EdgeConventions) {
  std::set<std::pair<int, int>> seen;
  for (int e = 0; e < 12; ++e) {
    const int a = md::edge_corner(e, 0), b = md::edge_corner(e, 1);
    ASSERT_EQ((corner_pos(b) - corner_pos(a)).norm(), 1.0) << "edge " << e;
    ASSERT_TRUE(seen.insert({std::min(a, b), std::max(a, b)}).second) << "edge " << e;
    const auto f = md::edge_faces(e);
    ASSERT_NE(f[0], f[1]);
    for (int face = 0; face < 6; ++face)
      EXPECT_EQ(edge_on_face(e, face), face == f[0] || face == f[1])
          << "edge " << e << " face " << face;
  }
}

TEST(MarchingCubesTable, AllCasesGiveClosedConsistentLoops) {
  std::size_t configs = 0, triangles = 0, with_centre = 0;
  for (unsigned s = 0; s < 256; ++s) {
    auto pos = [&](int c) { return ((s >> c) & 1u) != 0; };
    unsigned amb = 0;
    for (int f = 0; f < 6; ++f)
      if (md::face_ambiguous(s, f)) amb |= 1u << f;
    for (unsigned join = 0; join < 64; ++join) {
      if ((join & ~amb) != 0) continue;
      ++configs;
      const auto& p = md::cell_polygons(s, join);
      if (p.centre_loops) ++with_centre;
      // Every cut edge in exactly one loop, exactly once; no other edge anywhere.
      int use[12] = {};
      std::size_t at = 0, cut = 0;
      for (int e = 0; e < 12; ++e) cut += pos(md::edge_corner(e, 0)) != pos(md::edge_corner(e, 1));
      std::map<std::pair<int, int>, int> segment_face;  // directed segment -> its face
      for (int l = 0; l < p.loop_count; ++l) {
        const int n = p.loop_length[static_cast<std::size_t>(l)];
        ASSERT_GE(n, 3) << "signs " << s << " join " << join;
        for (int i = 0; i < n; ++i) {
          const int e0 = p.loop_edges[at + static_cast<std::size_t>(i)];
          const int e1 = p.loop_edges[at + static_cast<std::size_t>((i + 1) % n)];
          ++use[e0];
          // Consecutive vertices (the loop closing through its last -> first) lie on one face.
          int face = -1;
          for (int f = 0; f < 6; ++f)
            if (edge_on_face(e0, f) && edge_on_face(e1, f)) face = f;
          ASSERT_GE(face, 0) << "signs " << s << " join " << join << " edges " << e0 << "," << e1;
          segment_face[{e0, e1}] = face;
        }
        at += static_cast<std::size_t>(n);
      }
      EXPECT_EQ(at, cut) << "signs " << s << " join " << join;  // one loop vertex per cut edge
      for (int e = 0; e < 12; ++e) {
        const bool is_cut = pos(md::edge_corner(e, 0)) != pos(md::edge_corner(e, 1));
        ASSERT_EQ(use[e], is_cut ? 1 : 0) << "signs " << s << " join " << join << " edge " << e;
      }
      // Each face carries (cuts on it) / 2 segments, and the positive corners are on the left
      // of each segment seen from outside: the face normal . ((e1 - e0) x (positive corner
      // side)) check, done with edge midpoints.
      for (int f = 0; f < 6; ++f) {
        int cuts = 0, segs = 0;
        for (int e = 0; e < 12; ++e)
          cuts += edge_on_face(e, f) && pos(md::edge_corner(e, 0)) != pos(md::edge_corner(e, 1));
        cc::Vec3 normal = cc::Vec3::Zero();
        normal[f / 2] = (f & 1) ? 1 : -1;
        for (const auto& [seg, face] : segment_face) {
          if (face != f) continue;
          ++segs;
          auto mid = [](int e) -> cc::Vec3 {
            return 0.5 * (corner_pos(md::edge_corner(e, 0)) + corner_pos(md::edge_corner(e, 1)));
          };
          const cc::Vec3 a = mid(seg.first), b = mid(seg.second);
          const cc::Vec3 left = normal.cross(b - a);
          // Positive corners on the left of the segment, negative on its right: all corners
          // of the face when it has 2 cuts, the corner the segment cuts off when it has 4.
          int nearest = -1;
          double nearest_d = 1e9;
          for (int c = 0; c < 8; ++c) {
            if (!corner_on_face(c, f)) continue;
            const double d = (corner_pos(c) - 0.5 * (a + b)).norm();
            if (d < nearest_d) nearest_d = d, nearest = c;
            if (cuts == 2) {
              ASSERT_EQ(pos(c), (corner_pos(c) - a).dot(left) > 0)
                  << "signs " << s << " join " << join << " face " << f << " corner " << c;
            }
          }
          ASSERT_EQ(pos(nearest), (corner_pos(nearest) - a).dot(left) > 0)
              << "signs " << s << " join " << join << " face " << f;
        }
        ASSERT_EQ(segs * 2, cuts) << "signs " << s << " join " << join << " face " << f;
      }
      // The neighbour across each face sees the same corner signs there and the same
      // decision; it must traverse the same segments in the opposite direction.
      for (int f = 0; f < 6; ++f) {
        const int a = f / 2;
        unsigned ns = 0;  // neighbour: mirror across the face
        for (int c = 0; c < 8; ++c)
          if (pos(c)) ns |= 1u << (c ^ (1 << a));
        const int nf = f ^ 1;
        const unsigned njoin = ((join >> f) & 1u) << nf;
        const auto& q = md::cell_polygons(ns, njoin);
        auto mirror = [&](int e) {  // the neighbour's index of our edge e
          const int c0 = md::edge_corner(e, 0) ^ (1 << a), c1 = md::edge_corner(e, 1) ^ (1 << a);
          for (int x = 0; x < 12; ++x)
            if ((md::edge_corner(x, 0) == c0 && md::edge_corner(x, 1) == c1) ||
                (md::edge_corner(x, 0) == c1 && md::edge_corner(x, 1) == c0))
              return x;
          return -1;
        };
        std::set<std::pair<int, int>> ours, theirs;
        for (const auto& [seg, face] : segment_face)
          if (face == f) ours.insert({mirror(seg.second), mirror(seg.first)});  // reversed
        std::size_t qat = 0;
        for (int l = 0; l < q.loop_count; ++l) {
          const int n = q.loop_length[static_cast<std::size_t>(l)];
          for (int i = 0; i < n; ++i) {
            const int e0 = q.loop_edges[qat + static_cast<std::size_t>(i)];
            const int e1 = q.loop_edges[qat + static_cast<std::size_t>((i + 1) % n)];
            if (edge_on_face(e0, nf) && edge_on_face(e1, nf)) theirs.insert({e0, e1});
          }
          qat += static_cast<std::size_t>(n);
        }
        ASSERT_EQ(ours, theirs) << "signs " << s << " join " << join << " face " << f;
      }
      // Triangles: loop length - 2 per loop (loop length when fanned around an inner
      // vertex), only loop vertices, no diagonal lying in a face, and orientation following the
      // loops: as directed edges, every loop segment is used once in its direction and every
      // other edge once in each direction (each loop becomes an oriented disc).
      std::size_t want_tris = 0;
      for (int l = 0; l < p.loop_count; ++l)
        want_tris +=
            p.loop_length[static_cast<std::size_t>(l)] - ((p.centre_loops >> l) & 1u ? 0u : 2u);
      ASSERT_EQ(p.triangle_count, want_tris) << "signs " << s << " join " << join;
      triangles += p.triangle_count;
      std::map<std::pair<int, int>, int> directed;
      for (int t = 0; t < p.triangle_count; ++t) {
        const auto& tri = p.triangles[static_cast<std::size_t>(t)];
        for (int k = 0; k < 3; ++k) {
          const int e0 = tri[static_cast<std::size_t>(k)],
                    e1 = tri[static_cast<std::size_t>((k + 1) % 3)];
          ++directed[{e0, e1}];
          if (e0 >= 12) {
            ASSERT_TRUE((p.centre_loops >> (e0 - 12)) & 1u) << "signs " << s << " join " << join;
            continue;
          }
          ASSERT_EQ(use[e0], 1) << "signs " << s << " join " << join;
          if (e1 < 12 && !segment_face.count({e0, e1})) {
            for (int f = 0; f < 6; ++f)
              ASSERT_FALSE(edge_on_face(e0, f) && edge_on_face(e1, f))
                  << "signs " << s << " join " << join << ": a diagonal in face " << f;
          }
        }
      }
      for (const auto& [e, count] : directed) {
        ASSERT_EQ(count, 1) << "signs " << s << " join " << join;
        const bool boundary = segment_face.count(e) > 0;
        ASSERT_EQ(directed.count({e.second, e.first}), boundary ? 0u : 1u)
            << "signs " << s << " join " << join << " edge " << e.first << "-" << e.second;
      }
      for (const auto& [seg, face] : segment_face) ASSERT_EQ(directed.count(seg), 1u);
    }
  }
  EXPECT_EQ(md::cell_polygons(0, 0).triangle_count, 0);
  EXPECT_EQ(md::cell_polygons(255, 0).triangle_count, 0);
  std::printf(
      "[ table    ] %zu configurations (256 sign cases x ambiguous-face choices), %zu triangles, "
      "%zu with a loop fanned around an inner vertex\n",
      configs, triangles, with_centre);
}

// ---- analytic fields -----------------------------------------------------------------

namespace {

struct Checked {
  cc::TriangleMesh mesh;
  cc::MeshTopology topo;
  cc::MarchingCubesSummary summary;
};

Checked mesh_field(const std::function<std::optional<double>(const cc::Vec3&)>& f,
                   const std::vector<cc::Vec3>& seeds, double voxel, double band,
                   unsigned threads = 2) {
  Checked c;
  cc::MarchingCubesOptions o;
  o.voxel = voxel;
  o.band = band;
  o.threads = threads;
  c.mesh = cc::marching_cubes(f, seeds, o, &c.summary);
  c.topo = cc::mesh_topology(c.mesh);
  return c;
}

}  // namespace

TEST(MarchingCubes, SphereIsWatertightOutwardAndAccurate) {
  const cc::Vec3 centre(0.013, -0.021, 0.007);
  const double r = 1.0;
  auto f = [&](const cc::Vec3& q) -> std::optional<double> { return (q - centre).norm() - r; };
  for (double h : {0.2, 0.05, 0.0173}) {
    const auto seeds = fibonacci_sphere(4000, centre, r);
    const auto c = mesh_field(f, seeds, h, 0);
    SCOPED_TRACE("voxel " + std::to_string(h));
    EXPECT_EQ(c.mesh.validate(), "");
    EXPECT_TRUE(c.topo.watertight()) << c.topo.boundary_edges << " boundary, "
                                     << c.topo.non_manifold_edges << " non-manifold edges";
    EXPECT_EQ(c.topo.components, 1u);
    EXPECT_EQ(c.topo.duplicate_vertices, 0u);
    EXPECT_EQ(c.topo.unreferenced_vertices, 0u);
    EXPECT_EQ(euler(c.topo), 2);
    double worst = 0;
    for (const auto& v : c.mesh.vertices)
      worst = std::max(worst, std::abs((v - centre).norm() - r));
    EXPECT_LT(worst, h / 2);
    std::size_t inward = 0;
    for (const auto& t : c.mesh.triangles) {
      const auto &a = c.mesh.vertices[t[0]], &b = c.mesh.vertices[t[1]], &d = c.mesh.vertices[t[2]];
      if ((b - a).cross(d - a).dot((a + b + d) / 3 - centre) <= 0) ++inward;
    }
    EXPECT_EQ(inward, 0u);
    std::printf(
        "[ sphere   ] voxel %.4f: %zu vertices %zu triangles, max |dist| %.2e (%.4f voxel), chi "
        "%ld\n",
        h, c.topo.vertices, c.topo.triangles, worst, worst / h, euler(c.topo));
  }
}

TEST(MarchingCubes, TorusHasGenusOne) {
  const double R = 1.0, rr = 0.35;
  const cc::Vec3 off(0.011, 0.003, -0.017);
  auto f = [&](const cc::Vec3& p) -> std::optional<double> {
    const cc::Vec3 q = p - off;
    return std::hypot(std::hypot(q.x(), q.y()) - R, q.z()) - rr;
  };
  std::vector<cc::Vec3> seeds;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 60; ++j) {
      const double u = 2 * M_PI * i / 200, v = 2 * M_PI * j / 60;
      seeds.push_back(off + cc::Vec3((R + rr * std::cos(v)) * std::cos(u),
                                     (R + rr * std::cos(v)) * std::sin(u), rr * std::sin(v)));
    }
  for (double h : {0.1, 0.04}) {
    SCOPED_TRACE("voxel " + std::to_string(h));
    const auto c = mesh_field(f, seeds, h, 0);
    EXPECT_TRUE(c.topo.watertight());
    EXPECT_EQ(c.topo.components, 1u);
    EXPECT_EQ(c.topo.duplicate_vertices, 0u);
    EXPECT_EQ(euler(c.topo), 0);
  }
}

TEST(MarchingCubes, VisitsOnlyCellsNearSeeds) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<cc::Vec3> seeds;
  for (int i = 0; i < 6; ++i) seeds.emplace_back(u(rng), u(rng), u(rng));
  const double h = 0.1, band = 0.23;
  std::size_t calls = 0;
  std::mutex m;
  auto f = [&](const cc::Vec3& q) -> std::optional<double> {
    std::lock_guard<std::mutex> lock(m);
    ++calls;
    return q.z() - 0.3137;
  };
  const auto c = mesh_field(f, seeds, h, band);
  // Brute force: cells [i h, (i+1) h]^3 whose box is within band of a seed.
  std::set<std::tuple<long, long, long>> cells, corners;
  for (const auto& s : seeds) {
    for (long i = -20; i <= 20; ++i)
      for (long j = -20; j <= 20; ++j)
        for (long k = -20; k <= 20; ++k) {
          const cc::Vec3 lo(i * h, j * h, k * h), hi((i + 1) * h, (j + 1) * h, (k + 1) * h);
          double d2 = 0;
          for (int d = 0; d < 3; ++d) {
            const double e = std::max({0.0, lo[d] - s[d], s[d] - hi[d]});
            d2 += e * e;
          }
          if (d2 <= band * band && cells.insert({i, j, k}).second)
            for (int c8 = 0; c8 < 8; ++c8)
              corners.insert({i + (c8 & 1), j + ((c8 >> 1) & 1), k + ((c8 >> 2) & 1)});
        }
  }
  EXPECT_EQ(c.summary.cells_visited, cells.size());
  EXPECT_EQ(c.summary.field_evaluations, corners.size());
  EXPECT_EQ(calls, corners.size());
  for (const auto& v : c.mesh.vertices) EXPECT_NEAR(v.z(), 0.3137, 1e-12);
  std::printf("[ sparse   ] %zu cells visited (brute force %zu), %zu corners evaluated once each\n",
              c.summary.cells_visited, cells.size(), c.summary.field_evaluations);
}

TEST(MarchingCubes, UndefinedCornersProduceNoTriangles) {
  const cc::Vec3 centre(0.01, 0.02, -0.03);
  auto f = [&](const cc::Vec3& q) -> std::optional<double> {
    if (q.x() > 0.5) return std::nullopt;
    return (q - centre).norm() - 1.0;
  };
  const auto c = mesh_field(f, fibonacci_sphere(3000, centre, 1.0), 0.05, 0);
  EXPECT_GT(c.summary.cells_undefined, 0u);
  for (const auto& v : c.mesh.vertices) ASSERT_LE(v.x(), 0.5 + 1e-12);
  EXPECT_GT(c.topo.boundary_edges, 0u);
  EXPECT_EQ(c.topo.non_manifold_edges, 0u);
  EXPECT_EQ(c.topo.components, 1u);
}

TEST(MarchingCubes, SameMeshForAnyThreadCount) {
  const cc::Vec3 centre(0.1, 0.2, 0.3);
  auto f = [&](const cc::Vec3& q) -> std::optional<double> { return (q - centre).norm() - 0.7; };
  const auto seeds = fibonacci_sphere(2000, centre, 0.7);
  const auto a = mesh_field(f, seeds, 0.03, 0, 1), b = mesh_field(f, seeds, 0.03, 0, 2);
  ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
  ASSERT_EQ(a.mesh.triangles, b.mesh.triangles);
  for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
    ASSERT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]);
}

TEST(MarchingCubes, RejectsBadInput) {
  auto f = [](const cc::Vec3& q) -> std::optional<double> { return q.z(); };
  cc::MarchingCubesOptions o;
  EXPECT_THROW(cc::marching_cubes(f, {cc::Vec3::Zero()}, o), std::invalid_argument);  // voxel 0
  o.voxel = 0.1;
  EXPECT_THROW(cc::marching_cubes(f, {}, o), std::invalid_argument);
  EXPECT_THROW(cc::marching_cubes(f, {cc::Vec3(NAN, 0, 0)}, o), std::invalid_argument);
  o.band = -1;
  EXPECT_NE(o.validate(), "");
  EXPECT_THROW(cc::marching_cubes(f, {cc::Vec3::Zero()}, o), std::invalid_argument);
  o.band = 0;
  o.voxel = 1e-9;
  EXPECT_THROW(cc::marching_cubes(f, {cc::Vec3::Zero(), cc::Vec3(100, 0, 0)}, o),
               std::invalid_argument);
}

// ---- Hoppe's method end to end ---------------------------------------------------------

namespace {

struct Hoppe {
  cc::TriangleMesh mesh;
  cc::MeshTopology topo;
  cc::MarchingCubesSummary summary;
  cc::DensityNoise dn;
  double seconds = 0;
};

Hoppe hoppe(const std::vector<cc::Vec3>& centres, const std::vector<cc::Vec3>& normals, bool cutoff,
            double band = 0, double voxel = 0, unsigned threads = 2) {
  Hoppe h;
  const cc::KdTree tree(centres);
  h.dn = cc::estimate_density_noise(centres, normals, centres, tree, threads);
  const cc::SignedDistance sdf(centres, normals, {0, 0, cutoff}, h.dn);
  cc::MarchingCubesOptions o;
  o.band = band;
  o.voxel = voxel;
  o.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  h.mesh = cc::marching_cubes(sdf, o, &h.summary);
  h.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  h.topo = cc::mesh_topology(h.mesh);
  return h;
}

// Distance from every vertex to the nearest sample.
std::vector<double> vertex_to_sample(const cc::TriangleMesh& m,
                                     const std::vector<cc::Vec3>& samples) {
  const cc::KdTree tree(samples);
  std::vector<double> d;
  for (const auto& v : m.vertices) {
    double d2 = 0;
    tree.nearest(v, &d2);
    d.push_back(std::sqrt(d2));
  }
  return d;
}

}  // namespace

TEST(MarchingCubes, HoppeSphereFromSamplesMatchesTheAnalyticSphere) {
  const cc::Vec3 centre(0.021, -0.013, 0.008);
  for (int kind = 0; kind < 2; ++kind) {  // 0: Fibonacci (quasi-uniform), 1: uniform random
    std::vector<cc::Vec3> samples = fibonacci_sphere(20000, centre, 1.0);
    if (kind == 1) {
      std::mt19937_64 rng(2024);
      std::normal_distribution<double> g(0, 1);
      for (auto& s : samples) s = centre + cc::Vec3(g(rng), g(rng), g(rng)).normalized();
    }
    std::vector<cc::Vec3> normals;
    for (const auto& s : samples) normals.push_back((s - centre).normalized());
    const auto h = hoppe(samples, normals, true);
    SCOPED_TRACE(std::string(kind == 0 ? "fibonacci" : "random seed 2024"));
    // The reconstruction against the analytic sphere: dense samples of both.
    std::vector<cc::Vec3> truth;
    std::mt19937_64 rng(77);
    std::normal_distribution<double> g(0, 1);
    for (int i = 0; i < 200000; ++i)
      truth.push_back(centre + cc::Vec3(g(rng), g(rng), g(rng)).normalized());
    const auto pts = cc::sample_surface(h.mesh, 200000, 5);
    const auto c = cc::compare_surfaces(pts, {}, truth, {}, 2);
    double worst = 0, exact = 0;
    for (const auto& v : h.mesh.vertices)
      worst = std::max(worst, std::abs((v - centre).norm() - 1.0));
    for (const auto& p : pts)
      exact += std::abs((p - centre).norm() - 1.0) / static_cast<double>(pts.size());
    std::printf(
        "[ hoppe    ] %s 20k samples: rho %.4f voxel %.4f: %zu vertices, watertight %d (%zu "
        "boundary edges), "
        "%zu components, chi %ld; Chamfer %.2e (%.3f voxel; sampled), mesh-to-sphere exact mean "
        "%.2e, "
        "Hausdorff %.2e, max vertex error %.2e\n",
        kind == 0 ? "fibonacci" : "random   ", h.dn.rho, h.summary.voxel, h.topo.vertices,
        h.topo.watertight(), h.topo.boundary_edges, h.topo.components, euler(h.topo),
        c.chamfer_mean, c.chamfer_mean / h.summary.voxel, exact, c.hausdorff, worst);
    EXPECT_LT(c.chamfer_mean, 0.5 * h.summary.voxel);
    EXPECT_EQ(h.topo.non_manifold_edges, 0u);
    EXPECT_EQ(h.topo.duplicate_vertices, 0u);
    if (kind == 0) {
      EXPECT_TRUE(h.topo.watertight());
      EXPECT_EQ(h.topo.components, 1u);
      EXPECT_EQ(euler(h.topo), 2);
    }
  }
}

TEST(MarchingCubes, HoppePlanePatchWithCutoffIsBoundedWithBoundary) {
  std::vector<cc::Vec3> samples, normals;
  const double s = 0.02, z0 = 0.0031;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      samples.emplace_back(i * s + 0.0007, j * s - 0.0011, z0);
      normals.emplace_back(0, 0, 1);
    }
  const auto h = hoppe(samples, normals, true);
  const double reach = h.dn.rho + h.dn.delta + std::sqrt(3.0) * h.summary.voxel;
  EXPECT_GT(h.topo.boundary_edges, 0u);
  EXPECT_EQ(h.topo.non_manifold_edges, 0u);
  EXPECT_EQ(h.topo.components, 1u);
  EXPECT_EQ(euler(h.topo), 1);  // a disc
  for (const auto& v : h.mesh.vertices) {
    ASSERT_NEAR(v.z(), z0, 1e-12);
    ASSERT_GT(v.x(), 0.0007 - reach);
    ASSERT_LT(v.x(), 39 * s + 0.0007 + reach);
  }
  // And without the cutoff the zero set runs on to the edge of the band.
  const auto open = hoppe(samples, normals, false, 0.2);
  double far = 0;
  for (double d : vertex_to_sample(open.mesh, samples)) far = std::max(far, d);
  EXPECT_GT(far, 0.15);
}

TEST(MarchingCubes, HoneycombOfBadNormalsIsConfinedByTheCutoff) {
  // Fig. 2.11: a patch whose normals are random (as in trees). Without the cutoff the zero
  // set follows the Voronoi boundaries between inconsistent planes far from the samples;
  // with it, the surface stays within rho + delta (+ the cell diagonal the grid adds).
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 0.6);
  std::vector<cc::Vec3> samples, normals;
  for (int i = 0; i < 900; ++i) {
    samples.emplace_back(u(rng), u(rng), 0.02 * g(rng));
    normals.push_back(cc::Vec3(g(rng), g(rng), g(rng)).normalized());
  }
  const cc::KdTree tree(samples);
  const auto dn = cc::estimate_density_noise(samples, normals, samples, tree);
  const double R = dn.rho + dn.delta;
  const double band = 4 * R;  // the same generous band for both runs
  const auto off = hoppe(samples, normals, false, band);
  const auto on = hoppe(samples, normals, true, band);
  const auto on_default = hoppe(samples, normals, true);  // band = rho + delta
  const double h = on.summary.voxel, diag = std::sqrt(3.0) * h;
  auto count_beyond = [&](const cc::TriangleMesh& m, double limit) {
    std::size_t n = 0;
    for (double d : vertex_to_sample(m, samples)) n += d > limit;
    return n;
  };
  const std::size_t off_far = count_beyond(off.mesh, R), off_far_h = count_beyond(off.mesh, R + h);
  const std::size_t on_far = count_beyond(on.mesh, R), on_far_h = count_beyond(on.mesh, R + h);
  const std::size_t def_far_diag = count_beyond(on_default.mesh, R + diag);
  std::printf(
      "[ honeycomb] rho %.4f delta %.4f (R = rho + delta %.4f), voxel %.4f, band %.4f (seed 11)\n",
      dn.rho, dn.delta, R, h, band);
  std::printf(
      "[ honeycomb] cutoff off: %zu vertices, %zu farther than R from the nearest sample, %zu "
      "farther than R + voxel\n",
      off.topo.vertices, off_far, off_far_h);
  std::printf(
      "[ honeycomb] cutoff on : %zu vertices, %zu farther than R, %zu farther than R + voxel\n",
      on.topo.vertices, on_far, on_far_h);
  std::printf(
      "[ honeycomb] cutoff on, default band R: %zu vertices, %zu farther than R + cell diagonal\n",
      on_default.topo.vertices, def_far_diag);
  EXPECT_GT(off_far_h, 100u);
  // The cut-off bounds how far a corner lies from its plane's centre along the plane, not
  // across it: in a band four times wider than R, corners in front of one plane and behind
  // its neighbour can still meet a little beyond R. Nearly all the honeycomb goes (with
  // seed 11: 8 of 1334 vertices beyond R + voxel remained, against 3638 of 5623 without
  // the cut-off), and with the default band none is left.
  EXPECT_LT(on_far_h * 50, off_far_h);
  EXPECT_EQ(def_far_diag, 0u);
  EXPECT_EQ(on.topo.non_manifold_edges, 0u);
  EXPECT_EQ(off.topo.non_manifold_edges, 0u);
}

TEST(MarchingCubes, HoppeTiming100kSamples) {
  const cc::Vec3 centre(0.01, 0.02, 0.03);
  const auto samples = fibonacci_sphere(100000, centre, 1.0);
  std::vector<cc::Vec3> normals;
  for (const auto& s : samples) normals.push_back((s - centre).normalized());
  const auto h = hoppe(samples, normals, true, 0, 0, 2);
  std::printf("[ timing   ] 100k samples, voxel %.4f (= rho), 2 threads: %.3f s meshing; %s\n",
              h.summary.voxel, h.seconds, h.summary.message.c_str());
  EXPECT_TRUE(h.topo.watertight());
  EXPECT_EQ(euler(h.topo), 2);
}
