// Writes the benchmark's test clouds with their ground truth into a directory:
//
//   gen_scene --out DIR [--bunny data/cache/real/bunny00.off] [--seed 20100101]
//
// scene_<n>.ply              noisy points of a synthetic room with objects, with the sensor
//                            viewpoint of each point (n = 1m, 200k)
// scene_<n>_truth.ply        the same points with their true normals (facing the sensors:
//                            into the room for walls/floor/ceiling, outward for objects)
// scene_<n>_orient_in.ply    points, unoriented PCA normals (chronoscan, k = 30) with every
//                            sign scrambled by a fixed rule, viewpoints: orientation input
// scene_<n>_mesh_in.ply      points with their true (oriented) normals: meshing input
// scene_surface.ply          noise-free area-uniform samples of the true surface + normals
// bunny_scan*.ply            the same five files for a 6-view simulated scan of bunny00.off
//                            (chronoscan::cloud::simulate_vertex_scan, sigma 0.25 % diagonal)
//
// The room is 6 m x 5 m x 2.5 m (floor, ceiling, four walls) with 5 boxes and 5 cylinders
// standing on the floor and 5 spheres; 55 % of the samples on the room's planes, 45 % on the
// objects (each area-uniform), Gaussian noise of 3 mm per coordinate, four sensors in the
// room; a sample no sensor faces (cosine < 0.05) or inside another object is rejected.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/cloud/simulated_scan.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"
#include "peer_common.hpp"

namespace cc = chronoscan::cloud;
using cc::Vec3;

namespace {

struct Box {
  Vec3 lo, hi;
};
struct Cyl {
  Vec3 base;  // centre of the bottom, on the floor
  double r, h;
};
struct Ball {
  Vec3 c;
  double r;
};

struct Scene {
  Vec3 room{6.0, 5.0, 2.5};
  std::vector<Box> boxes;
  std::vector<Cyl> cyls;
  std::vector<Ball> balls;
  std::vector<Vec3> sensors{{1.5, 1.2, 1.5}, {4.5, 1.3, 1.2}, {1.4, 3.8, 1.0}, {4.6, 3.7, 1.7}};
};

Scene make_scene(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Scene s;
  for (int i = 0; i < 5; ++i) {
    const Vec3 size(0.3 + 0.6 * u(rng), 0.3 + 0.6 * u(rng), 0.3 + 0.9 * u(rng));
    const Vec3 lo(0.8 + 3.8 * u(rng), 0.8 + 2.8 * u(rng), 0.0);
    s.boxes.push_back({lo, lo + size});
  }
  for (int i = 0; i < 5; ++i)
    s.cyls.push_back({Vec3(0.9 + 4.2 * u(rng), 0.9 + 3.2 * u(rng), 0.0), 0.1 + 0.25 * u(rng),
                      0.4 + 1.2 * u(rng)});
  for (int i = 0; i < 5; ++i) {
    const double r = 0.15 + 0.3 * u(rng);
    s.balls.push_back({Vec3(1.0 + 4.0 * u(rng), 1.0 + 3.0 * u(rng), r + 1.2 * u(rng)), r});
  }
  return s;
}

bool inside_any(const Scene& s, const Vec3& p, double eps) {
  for (const auto& b : s.boxes)
    if ((p.array() > b.lo.array() + eps).all() && (p.array() < b.hi.array() - eps).all() && true)
      return true;
  for (const auto& c : s.cyls) {
    const double dx = p.x() - c.base.x(), dy = p.y() - c.base.y();
    if (dx * dx + dy * dy < (c.r - eps) * (c.r - eps) && p.z() > eps && p.z() < c.h - eps)
      return true;
  }
  for (const auto& b : s.balls)
    if ((p - b.c).norm() < b.r - eps) return true;
  return p.z() < -eps;  // under the floor
}

// One surface patch sampler: area and a function drawing a point and its normal.
struct Patch {
  double area;
  std::function<void(std::mt19937_64&, Vec3*, Vec3*)> draw;
  int surface = 0;  // connected surface: 0 = the room with everything standing on its floor
};

std::vector<Patch> room_patches(const Scene& s) {
  std::vector<Patch> out;
  const Vec3 R = s.room;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      out.push_back({R[a] * R[b], [=](std::mt19937_64& g, Vec3* p, Vec3* n) {
                       std::uniform_real_distribution<double> u(0, 1);
                       *p = Vec3::Zero();
                       (*p)[a] = R[a] * u(g);
                       (*p)[b] = R[b] * u(g);
                       (*p)[axis] = side ? R[axis] : 0.0;
                       *n = Vec3::Zero();
                       (*n)[axis] = side ? -1.0 : 1.0;  // into the room
                     }});
    }
  return out;
}

std::vector<Patch> object_patches(const Scene& s) {
  std::vector<Patch> out;
  for (const auto& bx : s.boxes) {
    const Vec3 lo = bx.lo, hi = bx.hi, d = hi - lo;
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) {
        if (axis == 2 && side == 0) continue;  // standing on the floor
        const int a = (axis + 1) % 3, b = (axis + 2) % 3;
        out.push_back({d[a] * d[b], [=](std::mt19937_64& g, Vec3* p, Vec3* n) {
                         std::uniform_real_distribution<double> u(0, 1);
                         *p = lo;
                         (*p)[a] += d[a] * u(g);
                         (*p)[b] += d[b] * u(g);
                         (*p)[axis] = side ? hi[axis] : lo[axis];
                         *n = Vec3::Zero();
                         (*n)[axis] = side ? 1.0 : -1.0;
                       }});
      }
  }
  for (const auto& c : s.cyls) {
    out.push_back({2 * M_PI * c.r * c.h, [=](std::mt19937_64& g, Vec3* p, Vec3* n) {
                     std::uniform_real_distribution<double> u(0, 1);
                     const double t = 2 * M_PI * u(g);
                     *n = Vec3(std::cos(t), std::sin(t), 0);
                     *p = c.base + c.r * *n + Vec3(0, 0, c.h * u(g));
                   }});
    out.push_back({M_PI * c.r * c.r, [=](std::mt19937_64& g, Vec3* p, Vec3* n) {
                     std::uniform_real_distribution<double> u(0, 1);
                     const double t = 2 * M_PI * u(g), rr = c.r * std::sqrt(u(g));
                     *p = c.base + Vec3(rr * std::cos(t), rr * std::sin(t), c.h);
                     *n = Vec3(0, 0, 1);
                   }});
  }
  int ball = 0;
  for (const auto& b : s.balls)
    out.push_back({4 * M_PI * b.r * b.r,
                   [=](std::mt19937_64& g, Vec3* p, Vec3* n) {
                     std::normal_distribution<double> gn(0, 1);
                     *n = Vec3(gn(g), gn(g), gn(g)).normalized();
                     *p = b.c + b.r * *n;
                   },
                   ++ball});
  return out;
}

const Patch& pick(const std::vector<Patch>& ps, std::mt19937_64& g) {
  double total = 0;
  for (const auto& p : ps) total += p.area;
  double x = std::uniform_real_distribution<double>(0, total)(g);
  for (const auto& p : ps) {
    if (x < p.area) return p;
    x -= p.area;
  }
  return ps.back();
}

struct Truthed {
  cc::PointCloud cloud;  // noisy points + viewpoints
  std::vector<Vec3> normals;
  std::vector<double> surface;  // Patch::surface of each point
};

// n samples: noisy (sigma per coordinate) when noise > 0, with viewpoints; object_share < 0
// samples the whole surface area-uniformly.
Truthed sample_scene(const Scene& s, std::size_t n, double noise, double object_share,
                     std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> gn(0, 1);
  const auto room = room_patches(s), objs = object_patches(s);
  auto all = room;
  all.insert(all.end(), objs.begin(), objs.end());
  Truthed t;
  while (t.cloud.size() < n) {
    const Patch& patch = pick(object_share < 0 ? all : u(g) < object_share ? objs : room, g);
    Vec3 p, nn;
    patch.draw(g, &p, &nn);
    if (inside_any(s, p, 1e-9)) continue;
    double best_cos = -2;
    Vec3 best = s.sensors[0];
    for (const auto& v : s.sensors) {
      const double c = nn.dot((v - p).normalized());
      if (c > best_cos) best_cos = c, best = v;
    }
    if (best_cos < 0.05) continue;
    if (noise > 0) p += noise * Vec3(gn(g), gn(g), gn(g));
    t.cloud.points.push_back(p);
    t.cloud.viewpoints.push_back(best);
    t.normals.push_back(nn);
    t.surface.push_back(patch.surface);
  }
  return t;
}

void write_set(const std::string& dir, const std::string& name, const cc::PointCloud& scan,
               const std::vector<Vec3>& truth, const std::vector<double>& surface = {}) {
  cc::PointCloud in;
  in.points = scan.points;
  in.viewpoints = scan.viewpoints;
  cc::write_ply(dir + "/" + name + ".ply", in);
  cc::PointCloud tr;
  tr.points = scan.points;
  tr.normals = truth;
  cc::write_ply(dir + "/" + name + "_mesh_in.ply", tr);
  // The truth also says which connected surface each point is on (for the consistency
  // score: one sign per connected surface is all an orientation without viewpoints can get).
  if (!surface.empty()) tr.extra.push_back({"surface", "uchar", surface});
  cc::write_ply(dir + "/" + name + "_truth.ply", tr);
  // Orientation input: PCA normals (k = 30) at the raw points, signs scrambled.
  const cc::KdTree tree(scan.points);
  cc::NormalOptions no;
  no.k = 30;
  no.threads = 2;
  auto planes = cc::estimate_tangent_planes(scan.points, tree, no);
  cc::PointCloud oi;
  oi.points = scan.points;
  oi.normals = planes.normals;
  for (std::size_t i = 0; i < oi.normals.size(); ++i)
    if (peer::scramble_bit(i)) oi.normals[i] = -oi.normals[i];
  oi.viewpoints = scan.viewpoints;
  cc::write_ply(dir + "/" + name + "_orient_in.ply", oi);
  std::printf("{\"file\":\"%s\",\"points\":%zu}\n", name.c_str(), scan.size());
}

}  // namespace

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string dir = args.str("out");
  const std::string bunny = args.str("bunny", "-");
  const auto seed = static_cast<std::uint64_t>(args.num("seed", 20100101));
  std::mt19937_64 rng(seed);
  const Scene s = make_scene(rng);
  for (const auto& [name, n] :
       {std::pair<std::string, std::size_t>{"scene_1m", 1000000}, {"scene_200k", 200000}}) {
    const auto t = sample_scene(s, n, 0.003, 0.45, seed + n);
    write_set(dir, name, t.cloud, t.normals, t.surface);
  }
  {
    // The true surface for the mesh scores: 1 M noise-free area-uniform samples of the part
    // of the surface the sensors face (the same rule as the scans), with the true normals.
    const auto t = sample_scene(s, 1000000, 0.0, -1.0, seed + 7);
    cc::PointCloud surf;
    surf.points = t.cloud.points;
    surf.normals = t.normals;
    cc::write_ply(dir + "/scene_surface.ply", surf);
  }
  if (bunny != "-") {
    const auto mesh = cc::read_mesh(bunny);
    const double diag = cc::bounding_box(mesh.vertices).diagonal();
    cc::ScanSimulationOptions so;
    so.noise_sigma = 0.0025 * diag;
    so.seed = seed;
    const auto scan = cc::simulate_vertex_scan(mesh, cc::axis_viewpoints(mesh), so);
    write_set(dir, "bunny_scan", scan.cloud, scan.true_normals);
    cc::write_mesh_ply(dir + "/bunny_truth_mesh.ply", mesh);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "gen_scene: %s\n", e.what());
  return 1;
}
