// Tangent planes and normal orientation (thesis sec. 2.3) on a synthetic scene of planes and
// spheres with noise, generated with a fixed seed. Multi-threaded runs report wall time.
//
//   build/bin/chronoscan-bench-cloud --benchmark_filter=BM_Normals
//   build/bin/chronoscan-bench-cloud --benchmark_filter=BM_Orient
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/cloud/orientation.hpp"

namespace cc = chronoscan::cloud;

namespace {

struct Scene {
  std::vector<cc::Vec3> points;
  std::vector<cc::Vec3> truth;  // true normals, facing the sensors
  std::vector<cc::Vec3> views;  // the sensor that saw each point
};

// A 10 m x 8 m x 3 m room (floor, ceiling, four walls) and 12 spheres inside it; 60 % of
// the points on the planes. Noise 3 mm along the normal. Sensors at four places in the room.
const Scene& scene(std::size_t n) {
  static std::map<std::size_t, Scene> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Scene s;
  std::mt19937_64 rng(20100101);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  const cc::Vec3 size(10, 8, 3);
  const std::vector<cc::Vec3> sensors = {cc::Vec3(2.5, 2, 1.5), cc::Vec3(7.5, 2, 1.2),
                                         cc::Vec3(2.5, 6, 1.0), cc::Vec3(7.5, 6, 1.7)};
  std::vector<std::pair<cc::Vec3, double>> balls;
  for (int b = 0; b < 12; ++b)
    balls.emplace_back(cc::Vec3(1 + 8 * u(rng), 1 + 6 * u(rng), 0.5 + 2 * u(rng)),
                       0.2 + 0.4 * u(rng));
  const double noise = 0.003;
  for (std::size_t i = 0; i < n; ++i) {
    cc::Vec3 p, nn;
    if (u(rng) < 0.6) {
      const int face = static_cast<int>(6 * u(rng));
      const int axis = face / 2;
      p = cc::Vec3(u(rng), u(rng), u(rng)).cwiseProduct(size);
      p[axis] = face % 2 ? size[axis] : 0.0;
      nn = cc::Vec3::Zero();
      nn[axis] = face % 2 ? -1.0 : 1.0;  // facing into the room
    } else {
      const auto& [c, r] = balls[static_cast<std::size_t>(12 * u(rng)) % 12];
      nn = cc::Vec3(g(rng), g(rng), g(rng)).normalized();
      p = c + r * nn;
    }
    p += noise * g(rng) * nn;
    cc::Vec3 best = sensors[0];
    double best_cos = -2;
    for (const auto& v : sensors) {
      const double cs = nn.dot((v - p).normalized());
      if (cs > best_cos) best_cos = cs, best = v;
    }
    s.points.push_back(p);
    s.truth.push_back(nn);
    s.views.push_back(best);
  }
  return cache.emplace(n, std::move(s)).first->second;
}

void BM_KdTreeBuild(benchmark::State& state) {
  const auto& s = scene(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    cc::KdTree tree(s.points);
    benchmark::DoNotOptimize(tree.size());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void BM_KnnGraph(benchmark::State& state) {
  const auto& s = scene(static_cast<std::size_t>(state.range(0)));
  const cc::KdTree tree(s.points);
  for (auto _ : state) {
    auto g = tree.knn_graph(static_cast<std::size_t>(state.range(1)), 2);
    benchmark::DoNotOptimize(g.indices.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// args: points, k, adaptive, threads, include the kd-tree build
void BM_Normals(benchmark::State& state) {
  const auto& s = scene(static_cast<std::size_t>(state.range(0)));
  cc::NormalOptions o;
  o.k = static_cast<std::size_t>(state.range(1));
  o.adaptive = state.range(2) != 0;
  o.k_max = 2 * o.k;
  o.threads = static_cast<unsigned>(state.range(3));
  const bool build = state.range(4) != 0;
  std::unique_ptr<cc::KdTree> tree;
  if (!build) tree = std::make_unique<cc::KdTree>(s.points);
  double k_mean = 0;
  for (auto _ : state) {
    if (build) tree = std::make_unique<cc::KdTree>(s.points);
    const auto t = cc::estimate_tangent_planes(s.points, *tree, o);
    benchmark::DoNotOptimize(t.normals.data());
    k_mean = 0;
    for (auto k : t.k_used) k_mean += k;
    k_mean /= static_cast<double>(t.k_used.size());
  }
  state.counters["k_mean"] = k_mean;
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// args: points, mode (2 = kMst, 3 = kMstViewpoints)
void BM_Orient(benchmark::State& state) {
  const auto& s = scene(static_cast<std::size_t>(state.range(0)));
  const cc::KdTree tree(s.points);
  cc::NormalOptions no;
  no.k = 20;
  no.threads = 2;
  const auto planes = cc::estimate_tangent_planes(s.points, tree, no);
  std::mt19937_64 rng(7);
  std::vector<cc::Vec3> scrambled = planes.normals;
  for (auto& n : scrambled)
    if (rng() & 1) n = -n;
  cc::OrientOptions o;
  o.mode = static_cast<cc::OrientMode>(state.range(1));
  o.threads = 2;
  const std::vector<cc::Vec3> none;
  const auto& views = o.mode == cc::OrientMode::kMstViewpoints ? s.views : none;
  double consistent = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto normals = scrambled;
    state.ResumeTiming();
    const auto sum = cc::orient_normals(planes.centres, &normals, views, o);
    benchmark::DoNotOptimize(sum.tree_cost);
    std::size_t ok = 0;
    for (std::size_t i = 0; i < normals.size(); ++i) ok += normals[i].dot(s.truth[i]) > 0;
    consistent = static_cast<double>(ok) / static_cast<double>(normals.size());
  }
  // Consistency with the true normals up to one global sign per run (no seed is right in a
  // room seen from inside under Hoppe's +z rule).
  state.counters["consistent"] = std::max(consistent, 1 - consistent);
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

}  // namespace

BENCHMARK(BM_KdTreeBuild)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KnnGraph)
    ->Args({1000000, 30})
    ->Args({200000, 12})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Normals)
    ->ArgNames({"n", "k", "adaptive", "threads", "build"})
    ->Args({1000000, 30, 0, 2, 0})
    ->Args({1000000, 30, 0, 2, 1})
    ->Args({1000000, 30, 0, 1, 0})
    ->Args({1000000, 30, 1, 2, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Orient)
    ->ArgNames({"n", "mode"})
    ->Args({200000, 2})
    ->Args({200000, 3})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
