#include "chronoscan/cloud/orientation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

namespace {

constexpr std::uint32_t kNoNode = std::numeric_limits<std::uint32_t>::max();

std::uint32_t float_key(double cost) {
  // Non-negative floats order as their bit patterns.
  const float f = static_cast<float>(cost);
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

// Stable LSD radix sort of 64-bit items by their upper 32 bits (11 + 11 + 10 bit digits).
void radix_sort_by_high(std::vector<std::uint64_t>* items) {
  std::vector<std::uint64_t> tmp(items->size());
  std::uint64_t* src = items->data();
  std::uint64_t* dst = tmp.data();
  const std::size_t n = items->size();
  for (int shift = 32; shift < 64; shift += 11) {
    std::size_t count[2048 + 1] = {};
    for (std::size_t i = 0; i < n; ++i) ++count[((src[i] >> shift) & 2047) + 1];
    for (int d = 0; d < 2048; ++d) count[d + 1] += count[d];
    for (std::size_t i = 0; i < n; ++i) dst[count[(src[i] >> shift) & 2047]++] = src[i];
    std::swap(src, dst);
  }
  if (src != items->data()) std::memcpy(items->data(), src, n * sizeof(std::uint64_t));
}

struct UnionFind {
  std::vector<std::uint32_t> parent;
  std::vector<std::uint32_t> rank;
  explicit UnionFind(std::size_t n) : parent(n), rank(n, 0) {
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];  // path halving
      x = parent[x];
    }
    return x;
  }
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (rank[a] < rank[b]) std::swap(a, b);
    parent[b] = a;
    if (rank[a] == rank[b]) ++rank[a];
    return true;
  }
};

bool contains(const NeighbourGraph& g, std::size_t i, std::uint32_t x) {
  const std::uint32_t* nb = g.neighbours(i);
  for (std::uint32_t c = 0; c < g.count[i]; ++c)
    if (nb[c] == x) return true;
  return false;
}

void check_sizes(const std::vector<Vec3>& centres, const std::vector<Vec3>* normals,
                 const std::vector<Vec3>& viewpoints, const OrientOptions& options) {
  if (auto m = options.validate(); !m.empty()) throw std::invalid_argument("orient_normals: " + m);
  if (normals == nullptr) throw std::invalid_argument("orient_normals: normals is null");
  const std::size_t n = centres.size();
  if (normals->size() != n)
    throw std::invalid_argument("orient_normals: " + std::to_string(normals->size()) +
                                " normals for " + std::to_string(n) + " centres");
  if (!viewpoints.empty() && viewpoints.size() != 1 && viewpoints.size() != n)
    throw std::invalid_argument("orient_normals: viewpoints must be empty, one, or one per point");
  if (options.mode == OrientMode::kViewpoint && viewpoints.empty())
    throw std::invalid_argument("orient_normals: kViewpoint needs viewpoints");
}

}  // namespace

std::string OrientOptions::validate() const {
  if (mode != OrientMode::kNone && mode != OrientMode::kViewpoint && mode != OrientMode::kMst &&
      mode != OrientMode::kMstViewpoints)
    return "mode is not an OrientMode";
  if (k < 1) return "k must be >= 1";
  if (!(viewpoint_weight >= 0) || !std::isfinite(viewpoint_weight))
    return "viewpoint_weight must be finite and >= 0";
  if (!(cross_edge_weight >= 0) || !std::isfinite(cross_edge_weight))
    return "cross_edge_weight must be finite and >= 0";
  if (!(conflict_weight >= 0) || !std::isfinite(conflict_weight))
    return "conflict_weight must be finite and >= 0";
  return {};
}

double riemannian_edge_cost(const Vec3& oi, const Vec3& ni, const Vec3& oj, const Vec3& nj,
                            const OrientOptions& options, const Vec3* vi, const Vec3* vj) {
  const double ninj = ni.dot(nj);
  double c = 1.0 - std::abs(ninj);  // Hoppe's c_ij (sec. 2.3.3)
  if (!(c >= 0)) c = std::isnan(c) ? 1.0 : 0.0;
  if (options.cross_edge_weight > 0) {
    const Vec3 d = oj - oi;
    const double len2 = d.squaredNorm();
    if (len2 > 0) {
      const double x = std::abs(ni.dot(d)) * std::abs(nj.dot(d)) / len2;
      if (x > 0) c += options.cross_edge_weight * std::min(x, 1.0);
    }
  }
  if (options.conflict_weight > 0 && vi != nullptr && vj != nullptr && vi->allFinite() &&
      vj->allFinite()) {
    const Vec3 di = *vi - oi, dj = *vj - oj;
    const double li = di.norm(), lj = dj.norm();
    if (li > 0 && lj > 0) {
      const double ci = ni.dot(di) / li, cj = nj.dot(dj) / lj;
      const double x = ninj * ci * cj;
      if (x < 0) c += options.conflict_weight * std::min(std::abs(ci * cj), 1.0);
    }
  }
  return c;
}

double viewpoint_edge_cost(const Vec3& oi, const Vec3& ni, const Vec3& v, double viewpoint_weight) {
  if (!v.allFinite()) return -1;
  const Vec3 d = v - oi;
  const double len = d.norm();
  if (!(len > 0)) return -1;
  double c = 1.0 - std::abs(d.dot(ni)) / len;  // eq. (2.3)
  if (!(c >= 0)) c = std::isnan(c) ? 1.0 : 0.0;
  return viewpoint_weight * std::min(c, 1.0);
}

OrientSummary orient_normals(const std::vector<Vec3>& centres, std::vector<Vec3>* normals,
                             const std::vector<Vec3>& viewpoints, const OrientOptions& options) {
  check_sizes(centres, normals, viewpoints, options);
  if (options.mode != OrientMode::kMst && options.mode != OrientMode::kMstViewpoints)
    return orient_normals(centres, normals, viewpoints, options, nullptr);
  const KdTree tree(centres);
  const NeighbourGraph g = tree.knn_graph(options.k, options.threads);
  return orient_normals(centres, normals, viewpoints, options, &g);
}

namespace {

/// Eq. (2.2): each normal turned towards its viewpoint (OrientMode::kViewpoint).
void orient_towards_viewpoints(const std::vector<Vec3>& centres, std::vector<Vec3>* normals,
                               const std::vector<Vec3>& viewpoints, OrientSummary* sum) {
  auto& nor = *normals;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Vec3& v = viewpoints.size() == 1 ? viewpoints[0] : viewpoints[i];
    if (!v.allFinite()) continue;
    ++sum->seeded_by_viewpoint;
    if (nor[i].dot(v - centres[i]) < 0) {  // eq. (2.2)
      nor[i] = -nor[i];
      ++sum->flipped;
    }
  }
}

/// Orientation along a minimum spanning forest of the Riemannian graph (sec. 2.3.3), with
/// the viewpoints as pseudo-nodes joined in one root (eq. 2.3) when use_views.
struct MstOrientation {
  const std::vector<Vec3>& centres;
  std::vector<Vec3>& nor;
  const std::vector<Vec3>& viewpoints;
  const OrientOptions& options;
  const NeighbourGraph& g;
  const bool use_views;
  OrientSummary& sum;
  const std::size_t n = centres.size(), K = g.k;
  const std::size_t slots = n * K + (use_views ? n : 0);
  const std::uint32_t root = static_cast<std::uint32_t>(n);  // all viewpoints, zero-cost
  std::vector<float> cost;                                   // per slot; -1 = no edge
  UnionFind uf{n + 1};
  std::vector<std::uint32_t> ea, eb;       // the forest's edges
  std::vector<std::uint32_t> offset, adj;  // its adjacency (CSR)
  std::vector<std::uint8_t> seen, flipped;
  std::vector<std::uint32_t> queue;

  MstOrientation(const std::vector<Vec3>& c, std::vector<Vec3>& nr, const std::vector<Vec3>& v,
                 const OrientOptions& o, const NeighbourGraph& graph, bool views, OrientSummary& s)
      : centres(c), nor(nr), viewpoints(v), options(o), g(graph), use_views(views), sum(s) {}

  const Vec3& view(std::size_t i) const {
    return viewpoints.size() == 1 ? viewpoints[0] : viewpoints[i];
  }

  // Edge costs per slot: (i, c) for point i's c-th neighbour, n*K + i for i's viewpoint.
  // Each undirected point edge is kept once (from its smaller end when mutual). -1 = none.
  void edge_costs() {
    cost.assign(slots, -1.0f);
    parallel_for(
        n,
        [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) {
            const std::uint32_t* nb = g.neighbours(i);
            for (std::uint32_t c = 0; c < g.count[i]; ++c) {
              const std::uint32_t j = nb[c];
              if (j == i || j >= n) continue;
              if (j < i && contains(g, j, static_cast<std::uint32_t>(i))) continue;
              cost[i * K + c] = static_cast<float>(
                  use_views
                      ? riemannian_edge_cost(centres[i], nor[i], centres[j], nor[j], options,
                                             &view(i), &view(j))
                      : riemannian_edge_cost(centres[i], nor[i], centres[j], nor[j], options));
            }
            if (use_views)
              cost[n * K + i] = static_cast<float>(
                  viewpoint_edge_cost(centres[i], nor[i], view(i), options.viewpoint_weight));
          }
        },
        options.threads, 2048);
  }

  // Kruskal (app. C gives Prim; both give a minimum spanning forest).
  void spanning_forest() {
    std::vector<std::uint64_t> items;
    items.reserve(slots);
    for (std::size_t s = 0; s < slots; ++s)
      if (cost[s] >= 0) items.push_back((std::uint64_t{float_key(cost[s])} << 32) | s);
    radix_sort_by_high(&items);
    ea.reserve(n);
    eb.reserve(n);
    for (const std::uint64_t it : items) {
      const std::size_t s = static_cast<std::uint32_t>(it);
      std::uint32_t a, b;
      if (s < n * K) {
        a = static_cast<std::uint32_t>(s / K);
        b = g.indices[s];
      } else {
        a = static_cast<std::uint32_t>(s - n * K);
        b = root;
      }
      if (!uf.unite(a, b)) continue;
      ea.push_back(a);
      eb.push_back(b);
      sum.tree_cost += cost[s];
      if (ea.size() == n) break;  // spanning tree of n + 1 nodes complete
    }
  }

  void tree_adjacency() {
    offset.assign(n + 2, 0);
    for (std::size_t e = 0; e < ea.size(); ++e) {
      ++offset[ea[e] + 1];
      ++offset[eb[e] + 1];
    }
    for (std::size_t v = 0; v <= n; ++v) offset[v + 1] += offset[v];
    adj.resize(offset[n + 1]);
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t e = 0; e < ea.size(); ++e) {
      adj[fill[ea[e]]++] = eb[e];
      adj[fill[eb[e]]++] = ea[e];
    }
    seen.assign(n + 1, 0);
    flipped.assign(n, 0);
    queue.resize(n + 1);
  }

  void flip(std::uint32_t v) {
    nor[v] = -nor[v];
    flipped[v] ^= 1;
  }

  /// Breadth-first from `seed`, each normal turned like its parent's.
  void walk(std::uint32_t seed) {
    std::size_t head = 0, tail = 0;
    queue[tail++] = seed;
    seen[seed] = 1;
    while (head < tail) {
      const std::uint32_t p = queue[head++];
      for (std::uint32_t a = offset[p]; a < offset[p + 1]; ++a) {
        const std::uint32_t c = adj[a];
        if (seen[c]) continue;
        seen[c] = 1;
        queue[tail++] = c;
        if (p == root) {
          ++sum.seeded_by_viewpoint;
          if (nor[c].dot(view(c) - centres[c]) < 0) flip(c);  // eq. (2.2) on a reliable edge
        } else if (nor[p].dot(nor[c]) < 0) {
          flip(c);
        }
      }
    }
  }

  /// The viewpoints' tree from the root; every other tree from Hoppe's seed, its point of
  /// largest z, normal turned to +z.
  void walk_forest() {
    if (offset[root + 1] > offset[root]) {
      walk(root);
      ++sum.components;
    }
    std::vector<std::uint32_t> best(n + 1, kNoNode);
    for (std::uint32_t i = 0; i < n; ++i) {
      if (seen[i]) continue;
      const std::uint32_t r = uf.find(i);
      if (best[r] == kNoNode || centres[i].z() > centres[best[r]].z()) best[r] = i;
    }
    for (std::uint32_t i = 0; i < n; ++i) {
      if (seen[i] || best[uf.find(i)] != i) continue;
      if (nor[i].z() < 0) flip(i);
      walk(i);
      ++sum.components;
      ++sum.seeded_arbitrarily;
    }
    for (std::size_t i = 0; i < n; ++i) sum.flipped += flipped[i];
  }
};

}  // namespace

OrientSummary orient_normals(const std::vector<Vec3>& centres, std::vector<Vec3>* normals,
                             const std::vector<Vec3>& viewpoints, const OrientOptions& options,
                             const NeighbourGraph* graph) {
  check_sizes(centres, normals, viewpoints, options);
  OrientSummary sum;
  const std::size_t n = centres.size();
  if (options.mode == OrientMode::kNone || n == 0) return sum;
  if (options.mode == OrientMode::kViewpoint) {
    orient_towards_viewpoints(centres, normals, viewpoints, &sum);
    return sum;
  }
  bool use_views = options.mode == OrientMode::kMstViewpoints;
  if (use_views && viewpoints.empty()) {
    use_views = false;
    sum.message = "no viewpoints: oriented by MST with Hoppe's +z seeds";
  }
  if (graph == nullptr) throw std::invalid_argument("orient_normals: no neighbour graph");
  const NeighbourGraph& g = *graph;
  if (g.size() != n || g.indices.size() < n * g.k)
    throw std::invalid_argument("orient_normals: neighbour graph does not match the centres");
  const std::size_t slots = n * g.k + (use_views ? n : 0);
  if (slots >= kNoNode || n + 1 >= kNoNode)
    throw std::invalid_argument("orient_normals: too many points or neighbours");
  MstOrientation mst(centres, *normals, viewpoints, options, g, use_views, sum);
  mst.edge_costs();
  mst.spanning_forest();
  mst.tree_adjacency();
  mst.walk_forest();
  return sum;
}

namespace {
struct OrientModeName {
  OrientMode mode;
  const char* name;
};
constexpr OrientModeName kOrientModeNames[] = {{OrientMode::kNone, "none"},
                                               {OrientMode::kViewpoint, "viewpoint"},
                                               {OrientMode::kMst, "mst"},
                                               {OrientMode::kMstViewpoints, "mst+viewpoints"}};
}  // namespace

const char* orient_mode_name(OrientMode mode) {
  for (const auto& n : kOrientModeNames)
    if (n.mode == mode) return n.name;
  return "?";
}

std::optional<OrientMode> parse_orient_mode(std::string_view name) {
  for (const auto& n : kOrientModeNames)
    if (name == n.name) return n.mode;
  return std::nullopt;
}

}  // namespace chronoscan::cloud
