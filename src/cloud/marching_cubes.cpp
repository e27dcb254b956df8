#include "chronoscan/cloud/marching_cubes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

// ---- the case table, generated from the cube's geometry ----------------------------

namespace mc_detail {

int edge_corner(int edge, int end) {
  const int a = edge / 4, u = (a + 1) % 3, v = (a + 2) % 3;
  return ((edge & 1) << u) | (((edge >> 1) & 1) << v) | ((end & 1) << a);
}

std::array<int, 2> edge_faces(int edge) {
  const int a = edge / 4, u = (a + 1) % 3, v = (a + 2) % 3;
  return {2 * u + (edge & 1), 2 * v + ((edge >> 1) & 1)};
}

namespace {

/// The edge joining corners c0 and c1 (which differ in exactly one bit).
int edge_between(int c0, int c1) {
  const int diff = c0 ^ c1;
  const int a = diff == 1 ? 0 : diff == 2 ? 1 : 2;
  const int u = (a + 1) % 3, v = (a + 2) % 3, base = c0 & c1;
  return 4 * a + ((base >> u) & 1) + 2 * ((base >> v) & 1);
}

/// Face f's corners in the canonical in-face order (u, v) = (0,0), (1,0), (1,1), (0,1):
/// counter-clockwise about +axis, and the same corners (up to the face's own bit) for the
/// two cells sharing the face.
std::array<int, 4> face_corners_canonical(int face) {
  const int a = face / 2, u = (a + 1) % 3, v = (a + 2) % 3, base = (face & 1) << a;
  return {base, base | (1 << u), base | (1 << u) | (1 << v), base | (1 << v)};
}

/// Face f's corners counter-clockwise seen from outside the cube.
std::array<int, 4> face_corners_outward(int face) {
  auto c = face_corners_canonical(face);
  if ((face & 1) == 0) std::swap(c[1], c[3]);  // low side: outward normal is -axis
  return c;
}

bool bad_diagonal(int e0, int e1) {
  // A diagonal between two vertices on edges of a common face would lie in that face
  // (and could coincide with the neighbour cell's diagonal or segment there).
  const auto f0 = edge_faces(e0), f1 = edge_faces(e1);
  return f0[0] == f1[0] || f0[0] == f1[1] || f0[1] == f1[0] || f0[1] == f1[1];
}

/// Triangulates a loop without diagonals lying in a cube face: interval dynamic programming
/// over the polygon's triangulations (n <= 12), preferring a fan from the lowest apex.
/// Returns false (emitting nothing) if no such triangulation exists.
bool triangulate(const std::uint8_t* loop, int n, CellPolygons* out) {
  auto emit = [&](int a, int b, int c) {
    out->triangles[out->triangle_count++] = {loop[a], loop[b], loop[c]};
  };
  auto chord_ok = [&](int i, int j) {  // a polygon side, or a diagonal through the interior
    return j - i == 1 || (i == 0 && j == n - 1) || !bad_diagonal(loop[i], loop[j]);
  };
  // Fans first: they are what a table would list.
  for (int k = 0; k < n; ++k) {
    bool ok = true;
    for (int j = 2; j <= n - 2 && ok; ++j) ok = !bad_diagonal(loop[k], loop[(k + j) % n]);
    if (!ok) continue;
    for (int j = 1; j + 1 < n; ++j) emit(k, (k + j) % n, (k + j + 1) % n);
    return true;
  }
  // split[i][j]: an apex k for the sub-polygon i..j, or -1 if it has no valid triangulation.
  int split[12][12] = {};
  for (int len = 1; len < n; ++len)
    for (int i = 0; i + len < n; ++i) {
      const int j = i + len;
      split[i][j] = -1;
      if (len == 1) {
        split[i][j] = i;  // a side: nothing to triangulate
        continue;
      }
      for (int k = i + 1; k < j && split[i][j] < 0; ++k)
        if (chord_ok(i, k) && chord_ok(k, j) && split[i][k] >= 0 && split[k][j] >= 0)
          split[i][j] = k;
    }
  if (split[0][n - 1] < 0) return false;
  std::vector<std::pair<int, int>> todo{{0, n - 1}};
  while (!todo.empty()) {
    const auto [i, j] = todo.back();
    todo.pop_back();
    if (j - i < 2) continue;
    const int k = split[i][j];
    emit(i, k, j);
    todo.emplace_back(i, k);
    todo.emplace_back(k, j);
  }
  return true;
}

CellPolygons build(unsigned signs, unsigned join) {
  CellPolygons p;
  auto pos = [&](int c) { return ((signs >> c) & 1u) != 0; };
  // On each face, walking counter-clockwise seen from outside, join each crossing that
  // leaves the positive region to an entering one: this keeps the positive region on the
  // left of every segment (seen from outside), so the loops are counter-clockwise seen from
  // the positive side and the two cells sharing a face traverse its segments in opposite
  // directions.
  std::array<int, 12> next;
  next.fill(-1);
  for (int f = 0; f < 6; ++f) {
    const auto c = face_corners_outward(f);
    int edges[4], leaves[4], n = 0;
    for (int i = 0; i < 4; ++i) {
      const int c0 = c[static_cast<std::size_t>(i)], c1 = c[static_cast<std::size_t>((i + 1) % 4)];
      if (pos(c0) == pos(c1)) continue;
      edges[n] = edge_between(c0, c1);
      leaves[n] = pos(c0) ? 1 : 0;
      ++n;
    }
    if (n == 2) {
      const int l = leaves[0] ? 0 : 1;
      next[static_cast<std::size_t>(edges[l])] = edges[1 - l];
    } else if (n == 4) {
      // Joined positives: a leaving crossing goes on to the next crossing (cutting off the
      // negative corner between them); separated: back to the previous one.
      const bool joined = ((join >> f) & 1u) != 0;
      for (int i = 0; i < 4; ++i)
        if (leaves[i]) next[static_cast<std::size_t>(edges[i])] = edges[(i + (joined ? 1 : 3)) % 4];
    }
  }
  std::array<bool, 12> seen{};
  int written = 0;
  for (int e = 0; e < 12; ++e) {
    if (next[static_cast<std::size_t>(e)] < 0 || seen[static_cast<std::size_t>(e)]) continue;
    const int start = written;
    for (int x = e; !seen[static_cast<std::size_t>(x)]; x = next[static_cast<std::size_t>(x)]) {
      seen[static_cast<std::size_t>(x)] = true;
      p.loop_edges[static_cast<std::size_t>(written++)] = static_cast<std::uint8_t>(x);
    }
    p.loop_length[p.loop_count++] = static_cast<std::uint8_t>(written - start);
    const int n = written - start;
    if (!triangulate(p.loop_edges.data() + start, n, &p)) {
      // Fan around an extra vertex inside the cell: every diagonal then crosses the interior.
      const int l = p.loop_count - 1;
      p.centre_loops |= static_cast<std::uint8_t>(1u << l);
      for (int i = 0; i < n; ++i)
        p.triangles[p.triangle_count++] = {
            p.loop_edges[static_cast<std::size_t>(start + i)],
            p.loop_edges[static_cast<std::size_t>(start + (i + 1) % n)],
            static_cast<std::uint8_t>(12 + l)};
    }
  }
  return p;
}

struct Table {
  std::vector<CellPolygons> entries;  // index signs | join << 8
  Table() : entries(256u << 6) {
    for (unsigned s = 0; s < 256; ++s) {
      unsigned amb = 0;
      for (int f = 0; f < 6; ++f)
        if (face_ambiguous(s, f)) amb |= 1u << f;
      for (unsigned j = 0; j < 64; ++j)
        if ((j & ~amb) == 0) entries[s | (j << 8)] = build(s, j);
    }
  }
};

const Table& table() {
  static const Table t;
  return t;
}

}  // namespace

bool face_ambiguous(unsigned signs, int face) {
  const auto c = face_corners_canonical(face);
  auto pos = [&](int i) { return ((signs >> c[static_cast<std::size_t>(i)]) & 1u) != 0; };
  return pos(0) == pos(2) && pos(1) == pos(3) && pos(0) != pos(1);
}

const CellPolygons& cell_polygons(unsigned signs, unsigned join) {
  signs &= 255u;
  unsigned amb = 0;
  for (int f = 0; f < 6; ++f)
    if (face_ambiguous(signs, f)) amb |= 1u << f;
  return table().entries[signs | ((join & amb) << 8)];
}

}  // namespace mc_detail

// ---- the sparse grid ---------------------------------------------------------------

namespace {

constexpr int kB = 8;  // cells per block edge
constexpr int kB3 = kB * kB * kB;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMinT = 1e-4;  // keeps vertices off grid corners, so none coincide
constexpr std::uint32_t kCentreFlag = 0x80000000u;  // a triangle's reference to a centre vertex

inline int local(int x, int y, int z) { return x + kB * (y + kB * z); }

struct Block {
  std::array<std::int64_t, 3> coord{};  // block coordinates relative to the grid base
  std::array<std::uint32_t, 27> nb{};   // neighbour ids, (dx+1) + 3 (dy+1) + 9 (dz+1)
  std::array<std::uint64_t, kB3 / 64> marked{}, active{};
  std::vector<double> value;       // corner values (NaN: undefined or not needed)
  std::vector<std::uint32_t> vid;  // per (corner, axis): local vertex index or kNone
  std::vector<Vec3> vertices;      // on cut edges owned by this block
  std::vector<Vec3> centres;       // extra vertices inside this block's cells
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::uint32_t vertex_base = 0, centre_base = 0;
  std::size_t visited = 0, with_surface = 0, undefined = 0, evaluations = 0;
};

inline bool bit(const std::array<std::uint64_t, kB3 / 64>& m, int i) {
  return (m[static_cast<std::size_t>(i >> 6)] >> (i & 63)) & 1u;
}
inline void set_bit(std::array<std::uint64_t, kB3 / 64>* m, int i) {
  (*m)[static_cast<std::size_t>(i >> 6)] |= std::uint64_t{1} << (i & 63);
}

struct Grid {
  std::vector<Block> blocks;
  double h = 0;
  std::array<std::int64_t, 3> base{};  // global cell index of relative cell 0

  /// Block and local index of relative position (x, y, z) in block b, each in [-1, kB].
  /// kNone if that block does not exist.
  std::pair<std::uint32_t, int> resolve(std::uint32_t b, int x, int y, int z) const {
    const int dx = x < 0 ? -1 : (x >= kB ? 1 : 0);
    const int dy = y < 0 ? -1 : (y >= kB ? 1 : 0);
    const int dz = z < 0 ? -1 : (z >= kB ? 1 : 0);
    const std::uint32_t id =
        blocks[b].nb[static_cast<std::size_t>((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))];
    return {id, local(x - dx * kB, y - dy * kB, z - dz * kB)};
  }
  bool marked(std::uint32_t b, int x, int y, int z) const {
    const auto [id, l] = resolve(b, x, y, z);
    return id != kNone && bit(blocks[id].marked, l);
  }
  bool active(std::uint32_t b, int x, int y, int z) const {
    const auto [id, l] = resolve(b, x, y, z);
    return id != kNone && bit(blocks[id].active, l);
  }
  double value(std::uint32_t b, int x, int y, int z) const {
    const auto [id, l] = resolve(b, x, y, z);
    return id == kNone || blocks[id].value.empty() ? kNaN
                                                   : blocks[id].value[static_cast<std::size_t>(l)];
  }
  /// World position of the corner at block-relative (x, y, z) in block b.
  Vec3 corner(std::uint32_t b, int x, int y, int z) const {
    const auto& c = blocks[b].coord;
    return Vec3(static_cast<double>(base[0] + c[0] * kB + x) * h,
                static_cast<double>(base[1] + c[1] * kB + y) * h,
                static_cast<double>(base[2] + c[2] * kB + z) * h);
  }
};

constexpr std::int64_t kMaxBlocksPerAxis = std::int64_t{1} << 21;

std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << 21) |
         (static_cast<std::uint64_t>(z) << 42);
}

/// The corners of block b that belong to a marked cell: a marked cell (x, y, z) has corners
/// (x + {0,1}, y + {0,1}, z + {0,1}), so the mask is the marked mask dilated by one towards
/// +x, +y and +z (with the marked cells of the -x, -y, -z neighbours). Word z holds
/// bits x + 8 y.
std::array<std::uint64_t, kB> needed_corners(const Grid& g, std::uint32_t b) {
  constexpr std::uint64_t kLow = 0x0101010101010101ull, kNotLow = ~kLow;
  auto words = [&](int dx, int dy, int dz) -> const std::array<std::uint64_t, kB3 / 64>* {
    const std::uint32_t id =
        g.blocks[b].nb[static_cast<std::size_t>((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))];
    return id == kNone ? nullptr : &g.blocks[id].marked;
  };
  // x then y dilation of the z-words of the blocks at (0, dy, dz), dy, dz in {-1, 0}.
  std::uint64_t yd[2][kB];  // [dz + 1][z]
  for (int dz = -1; dz <= 0; ++dz) {
    std::uint64_t xd[2][kB] = {};  // [dy + 1][z]
    for (int dy = -1; dy <= 0; ++dy) {
      const auto* m = words(0, dy, dz);
      const auto* mx = words(-1, dy, dz);
      for (int z = 0; z < kB; ++z) {
        const std::uint64_t w = m ? (*m)[static_cast<std::size_t>(z)] : 0;
        const std::uint64_t wx = mx ? (*mx)[static_cast<std::size_t>(z)] : 0;
        xd[dy + 1][z] = w | ((w << 1) & kNotLow) | ((wx >> 7) & kLow);
      }
    }
    for (int z = 0; z < kB; ++z) yd[dz + 1][z] = xd[1][z] | (xd[1][z] << 8) | (xd[0][z] >> 56);
  }
  std::array<std::uint64_t, kB> need{};
  for (int z = 0; z < kB; ++z)
    need[static_cast<std::size_t>(z)] = yd[1][z] | (z > 0 ? yd[1][z - 1] : yd[0][kB - 1]);
  return need;
}

std::int64_t floor_index(double x, double h) {
  return static_cast<std::int64_t>(std::floor(x / h));
}

bool gather(const Grid& g, std::uint32_t id, int x, int y, int z, double* v) {
  bool defined = true;
  for (int c = 0; c < 8; ++c) {
    v[c] = g.value(id, x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
    defined = defined && !std::isnan(v[c]);
  }
  return defined;
}

unsigned signs_of(const double* v) {
  unsigned s = 0;
  for (int c = 0; c < 8; ++c)
    if (v[c] >= 0) s |= 1u << c;
  return s;
}

/// One marching_cubes_batch run: the sparse grid of kB^3-cell blocks the seeds' bands
/// touch, filled stage by stage (each stage block by block, in parallel).
struct BatchRun {
  const BatchField& field;
  const std::vector<Vec3>& seeds;
  double h = 0, band = 0;
  unsigned threads = 0;
  Grid g;
  /// (block key, seed) for every block a seed's cell range (and its far corners) touches.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs;
  std::vector<std::size_t> first;  // CSR: block b's seeds are pairs[first[b] .. first[b+1])
  std::size_t vertex_total = 0, centre_total = 0;

  BatchRun(const BatchField& f, const std::vector<Vec3>& s, const MarchingCubesOptions& o)
      : field(f),
        seeds(s),
        h(o.voxel),
        band(o.band > 0 ? o.band : 2 * o.voxel),
        threads(o.threads) {
    g.h = h;
  }
  std::size_t blocks() const { return g.blocks.size(); }

  /// Runs `per_block(bi)` for every block in parallel.
  template <class PerBlock>
  void each_block(std::size_t grain, PerBlock per_block) {
    parallel_for(
        blocks(),
        [&](std::size_t b0, std::size_t b1) {
          for (std::size_t bi = b0; bi < b1; ++bi) per_block(bi);
        },
        threads, grain);
  }

  /// Grid base: one cell below the lowest cell any seed reaches.
  void place_grid() {
    for (int d = 0; d < 3; ++d)
      g.base[static_cast<std::size_t>(d)] = std::numeric_limits<std::int64_t>::max();
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      if (!seeds[i].allFinite())
        throw std::invalid_argument("marching_cubes: seed " + std::to_string(i) + " is not finite");
      for (int d = 0; d < 3; ++d) {
        auto& b = g.base[static_cast<std::size_t>(d)];
        b = std::min(b, floor_index(seeds[i][d] - band, h) - 1);
      }
    }
  }

  void collect_seed_blocks() {
    pairs.reserve(seeds.size() * 2);
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      std::int64_t lo[3], hi[3];
      for (int d = 0; d < 3; ++d) {
        lo[d] = (floor_index(seeds[i][d] - band, h) - g.base[static_cast<std::size_t>(d)]) / kB;
        hi[d] = (floor_index(seeds[i][d] + band, h) + 1 - g.base[static_cast<std::size_t>(d)]) / kB;
        if (hi[d] >= kMaxBlocksPerAxis - 1)
          throw std::invalid_argument("marching_cubes: grid too fine for the seeds' extent");
      }
      for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
        for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
          for (std::int64_t x = lo[0]; x <= hi[0]; ++x)
            pairs.emplace_back(pack(x, y, z), static_cast<std::uint32_t>(i));
    }
    std::sort(pairs.begin(), pairs.end());
  }

  /// The blocks, in key order, with their neighbour ids.
  void index_blocks() {
    std::unordered_map<std::uint64_t, std::uint32_t> ids;
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (i > 0 && pairs[i].first == pairs[i - 1].first) continue;
      const std::uint64_t k = pairs[i].first;
      ids.emplace(k, static_cast<std::uint32_t>(first.size()));
      first.push_back(i);
      Block b;
      b.coord = {static_cast<std::int64_t>(k & 0x1FFFFF),
                 static_cast<std::int64_t>((k >> 21) & 0x1FFFFF),
                 static_cast<std::int64_t>(k >> 42)};
      g.blocks.push_back(std::move(b));
    }
    first.push_back(pairs.size());
    for (auto& b : g.blocks) {
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const auto it = ids.find(pack(b.coord[0] + dx, b.coord[1] + dy, b.coord[2] + dz));
            b.nb[static_cast<std::size_t>((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))] =
                it == ids.end() ? kNone : it->second;
          }
    }
  }

  /// 1. Marks the cells whose box is within `band` of a seed.
  void mark_cells(std::size_t bi) {
    const double band2 = band * band;
    Block& b = g.blocks[bi];
    for (std::size_t p = first[bi]; p < first[bi + 1]; ++p) {
      const Vec3& s = seeds[pairs[p].second];
      int lo[3], hi[3];
      for (int d = 0; d < 3; ++d) {
        const std::int64_t off =
            g.base[static_cast<std::size_t>(d)] + b.coord[static_cast<std::size_t>(d)] * kB;
        lo[d] = static_cast<int>(std::max<std::int64_t>(floor_index(s[d] - band, h) - off, 0));
        hi[d] = static_cast<int>(std::min<std::int64_t>(floor_index(s[d] + band, h) - off, kB - 1));
      }
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int x = lo[0]; x <= hi[0]; ++x) {
            const Vec3 c0 = g.corner(static_cast<std::uint32_t>(bi), x, y, z);
            const Vec3 c1 = g.corner(static_cast<std::uint32_t>(bi), x + 1, y + 1, z + 1);
            double d2 = 0;
            for (int d = 0; d < 3; ++d) {
              const double e = std::max({0.0, c0[d] - s[d], s[d] - c1[d]});
              d2 += e * e;
            }
            if (d2 <= band2) set_bit(&b.marked, local(x, y, z));
          }
    }
  }

  /// Per-chunk buffers of evaluate_corners.
  struct Queries {
    std::vector<Vec3> q;
    std::vector<int> where;
    std::vector<double> out;
  };

  /// 2. Evaluates every corner of a marked cell once, in the block that owns it.
  void evaluate_corners(std::size_t bi, Queries* s) {
    const auto id = static_cast<std::uint32_t>(bi);
    s->q.clear();
    s->where.clear();
    const auto need = needed_corners(g, id);
    for (int z = 0; z < kB; ++z) {
      for (std::uint64_t w = need[static_cast<std::size_t>(z)]; w != 0; w &= w - 1) {
        const int l = 64 * z + __builtin_ctzll(w);
        s->q.push_back(g.corner(id, l % kB, (l / kB) % kB, z));
        s->where.push_back(l);
      }
    }
    Block& b = g.blocks[bi];
    if (s->q.empty()) return;
    s->out.assign(s->q.size(), kNaN);
    field(s->q.data(), s->q.size(), s->out.data());
    b.value.assign(kB3, kNaN);
    for (std::size_t j = 0; j < s->q.size(); ++j)
      b.value[static_cast<std::size_t>(s->where[j])] = s->out[j];
    b.evaluations = s->q.size();
  }

  /// 3. Active cells: marked, every corner defined, and a sign change.
  void find_active_cells(std::size_t bi) {
    double v[8];
    const auto id = static_cast<std::uint32_t>(bi);
    Block& b = g.blocks[bi];
    for (int l = 0; l < kB3; ++l) {
      if (!bit(b.marked, l)) continue;
      ++b.visited;
      const int x = l % kB, y = (l / kB) % kB, z = l / (kB * kB);
      if (!gather(g, id, x, y, z, v)) {
        ++b.undefined;
        continue;
      }
      const unsigned s = signs_of(v);
      if (s == 0 || s == 255) continue;
      ++b.with_surface;
      set_bit(&b.active, l);
    }
  }

  /// 4. One vertex per cut grid edge of an active cell, in the block owning the edge's
  /// lower corner.
  void place_vertices(std::size_t bi) {
    const auto id = static_cast<std::uint32_t>(bi);
    Block& b = g.blocks[bi];
    if (b.value.empty()) return;
    b.vid.assign(3 * kB3, kNone);
    for (int l = 0; l < kB3; ++l) {
      const double f0 = b.value[static_cast<std::size_t>(l)];
      if (std::isnan(f0)) continue;
      const int p[3] = {l % kB, (l / kB) % kB, l / (kB * kB)};
      for (int a = 0; a < 3; ++a) {
        int q[3] = {p[0], p[1], p[2]};
        ++q[a];
        const double f1 = g.value(id, q[0], q[1], q[2]);
        if (std::isnan(f1) || (f0 >= 0) == (f1 >= 0)) continue;
        const int u = (a + 1) % 3, w = (a + 2) % 3;
        bool used = false;
        for (int k = 0; k < 4 && !used; ++k) {
          int c[3] = {p[0], p[1], p[2]};
          c[u] -= k & 1;
          c[w] -= (k >> 1) & 1;
          used = g.active(id, c[0], c[1], c[2]);
        }
        if (!used) continue;
        const double t = std::clamp(f0 / (f0 - f1), kMinT, 1 - kMinT);  // linear interpolation
        Vec3 x = g.corner(id, p[0], p[1], p[2]);
        x[a] += t * h;
        b.vid[static_cast<std::size_t>(3 * l + a)] = static_cast<std::uint32_t>(b.vertices.size());
        b.vertices.push_back(x);
      }
    }
  }

  /// Global indices of the edge vertices: block by block.
  void number_vertices() {
    for (auto& b : g.blocks) {
      b.vertex_base = static_cast<std::uint32_t>(vertex_total);
      vertex_total += b.vertices.size();
      if (vertex_total >= kCentreFlag)
        throw std::invalid_argument("marching_cubes: more than 2^31 - 1 vertices");
    }
  }

  /// Global index (and position) of the vertex on edge e of cell (x, y, z) of block id.
  std::uint32_t edge_vertex(std::uint32_t id, int x, int y, int z, int e,
                            const Vec3** where) const {
    const int a = e / 4, u = (a + 1) % 3, w = (a + 2) % 3;
    int c[3] = {x, y, z};
    c[u] += e & 1;
    c[w] += (e >> 1) & 1;
    const auto [owner, ol] = g.resolve(id, c[0], c[1], c[2]);
    const Block& ob = g.blocks[owner];
    const std::uint32_t lv = ob.vid[static_cast<std::size_t>(3 * ol + a)];
    if (where) *where = &ob.vertices[lv];
    return ob.vertex_base + lv;
  }

  /// Which ambiguous faces of a cell with corner values v join its positive corners.
  static unsigned join_mask(const double* v, unsigned s) {
    unsigned join = 0;
    for (int f = 0; f < 6; ++f) {
      if (!mc_detail::face_ambiguous(s, f)) continue;
      // Asymptotic decider on the face's corners in the canonical in-face order
      // (identical for both cells sharing the face).
      const int a = f / 2, u = (a + 1) % 3, w = (a + 2) % 3, base = (f & 1) << a;
      const double f00 = v[base], f10 = v[base | (1 << u)], f11 = v[base | (1 << u) | (1 << w)],
                   f01 = v[base | (1 << w)];
      const double num = f00 * f11 - f10 * f01;
      const bool join_pos = f00 >= 0 ? num >= 0 : num <= 0;  // saddle value >= 0
      if (join_pos) join |= 1u << f;
    }
    return join;
  }

  /// The triangles of active cell l of block id, from the table.
  void triangulate_cell(std::uint32_t id, int l) {
    Block& b = g.blocks[id];
    double v[8];
    const int x = l % kB, y = (l / kB) % kB, z = l / (kB * kB);
    gather(g, id, x, y, z, v);
    const unsigned s = signs_of(v);
    const auto& poly = mc_detail::cell_polygons(s, join_mask(v, s));
    std::uint32_t centre[4] = {};
    if (poly.centre_loops) {
      std::size_t at = 0;
      for (int c = 0; c < poly.loop_count; ++c) {
        const int n = poly.loop_length[static_cast<std::size_t>(c)];
        if ((poly.centre_loops >> c) & 1u) {
          Vec3 sum = Vec3::Zero();
          for (int i = 0; i < n; ++i) {
            const Vec3* p = nullptr;
            edge_vertex(id, x, y, z, poly.loop_edges[at + static_cast<std::size_t>(i)], &p);
            sum += *p;
          }
          centre[c] = kCentreFlag | static_cast<std::uint32_t>(b.centres.size());
          b.centres.push_back(sum / n);
        }
        at += static_cast<std::size_t>(n);
      }
    }
    for (int t = 0; t < poly.triangle_count; ++t) {
      std::array<std::uint32_t, 3> tri{};
      for (int k = 0; k < 3; ++k) {
        const int e = poly.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)];
        tri[static_cast<std::size_t>(k)] =
            e < 12 ? edge_vertex(id, x, y, z, e, nullptr) : centre[e - 12];
      }
      b.triangles.push_back(tri);
    }
  }

  /// 5. Triangles of the active cells.
  void triangulate(std::size_t bi) {
    const auto id = static_cast<std::uint32_t>(bi);
    for (int l = 0; l < kB3; ++l)
      if (bit(g.blocks[bi].active, l)) triangulate_cell(id, l);
  }

  /// Centre vertices follow the edge vertices, block by block; triangles get their indices.
  void number_centres() {
    for (auto& b : g.blocks) {
      b.centre_base = static_cast<std::uint32_t>(vertex_total + centre_total);
      centre_total += b.centres.size();
      if (vertex_total + centre_total >= kCentreFlag)
        throw std::invalid_argument("marching_cubes: more than 2^31 - 1 vertices");
    }
    if (centre_total == 0) return;
    each_block(16, [this](std::size_t bi) {
      Block& b = g.blocks[bi];
      if (b.centres.empty()) return;
      for (auto& t : b.triangles)
        for (auto& v : t)
          if (v & kCentreFlag) v = b.centre_base + (v & ~kCentreFlag);
    });
  }

  /// The blocks' vertices, centres and triangles in block order; the counts in `summary`.
  TriangleMesh assemble(MarchingCubesSummary* summary) const {
    TriangleMesh mesh;
    mesh.vertices.reserve(vertex_total + centre_total);
    MarchingCubesSummary sum;
    for (auto& b : g.blocks)
      mesh.vertices.insert(mesh.vertices.end(), b.vertices.begin(), b.vertices.end());
    for (auto& b : g.blocks)
      mesh.vertices.insert(mesh.vertices.end(), b.centres.begin(), b.centres.end());
    for (auto& b : g.blocks) {
      mesh.triangles.insert(mesh.triangles.end(), b.triangles.begin(), b.triangles.end());
      sum.cells_visited += b.visited;
      sum.cells_with_surface += b.with_surface;
      sum.cells_undefined += b.undefined;
      sum.field_evaluations += b.evaluations;
      sum.centre_vertices += b.centres.size();
    }
    if (summary) {
      const std::size_t nb = blocks();
      sum.blocks = nb;
      sum.voxel = h;
      sum.band = band;
      sum.message = "marching cubes: voxel " + std::to_string(h) + " m, band " +
                    std::to_string(band) + " m, " + std::to_string(sum.cells_visited) +
                    " cells visited in " + std::to_string(nb) + " blocks, " +
                    std::to_string(sum.cells_with_surface) + " with surface, " +
                    std::to_string(sum.cells_undefined) + " undefined, " +
                    std::to_string(sum.field_evaluations) + " field evaluations, " +
                    std::to_string(mesh.vertices.size()) + " vertices, " +
                    std::to_string(mesh.triangles.size()) + " triangles";
      *summary = std::move(sum);
    }
    return mesh;
  }
};
}  // namespace

std::string MarchingCubesOptions::validate() const {
  if (!std::isfinite(voxel) || voxel < 0) return "voxel must be finite and >= 0";
  if (!std::isfinite(band) || band < 0) return "band must be finite and >= 0";
  return {};
}

TriangleMesh marching_cubes_batch(const BatchField& field, const std::vector<Vec3>& seeds,
                                  const MarchingCubesOptions& options,
                                  MarchingCubesSummary* summary) {
  if (const auto msg = options.validate(); !msg.empty())
    throw std::invalid_argument("marching_cubes: " + msg);
  if (!(options.voxel > 0)) throw std::invalid_argument("marching_cubes: voxel must be > 0");
  if (seeds.empty()) throw std::invalid_argument("marching_cubes: no seeds");
  if (!field) throw std::invalid_argument("marching_cubes: no field");
  BatchRun run(field, seeds, options);
  run.place_grid();
  run.collect_seed_blocks();
  run.index_blocks();
  run.each_block(4, [&run](std::size_t bi) { run.mark_cells(bi); });
  parallel_for(
      run.blocks(),
      [&run](std::size_t b0, std::size_t b1) {
        BatchRun::Queries scratch;
        for (std::size_t bi = b0; bi < b1; ++bi) run.evaluate_corners(bi, &scratch);
      },
      run.threads, 1);
  run.each_block(4, [&run](std::size_t bi) { run.find_active_cells(bi); });
  run.each_block(4, [&run](std::size_t bi) { run.place_vertices(bi); });
  run.number_vertices();
  run.each_block(4, [&run](std::size_t bi) { run.triangulate(bi); });
  run.number_centres();
  return run.assemble(summary);
}

TriangleMesh marching_cubes(const std::function<std::optional<double>(const Vec3&)>& field,
                            const std::vector<Vec3>& seeds, const MarchingCubesOptions& options,
                            MarchingCubesSummary* summary) {
  if (!field) throw std::invalid_argument("marching_cubes: no field");
  const BatchField batch = [&field](const Vec3* q, std::size_t n, double* out) {
    for (std::size_t j = 0; j < n; ++j) {
      const auto f = field(q[j]);
      out[j] = f ? *f : kNaN;
    }
  };
  return marching_cubes_batch(batch, seeds, options, summary);
}

TriangleMesh marching_cubes(const SignedDistance& sdf, const MarchingCubesOptions& options,
                            MarchingCubesSummary* summary) {
  if (const auto msg = options.validate(); !msg.empty())
    throw std::invalid_argument("marching_cubes: " + msg);
  MarchingCubesOptions o = options;
  if (o.voxel == 0) o.voxel = sdf.rho();
  if (o.band == 0) o.band = sdf.cutoff_radius();
  if (!(o.voxel > 0))
    throw std::invalid_argument("marching_cubes: voxel is 0 and so is the SDF's rho");
  const BatchField batch = [&sdf](const Vec3* q, std::size_t n, double* out) {
    sdf.evaluate(q, n, out);
  };
  return marching_cubes_batch(batch, sdf.centres(), o, summary);
}

}  // namespace chronoscan::cloud
