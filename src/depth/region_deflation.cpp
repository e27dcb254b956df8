#include "region_deflation.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include "chronoscan/cloud/parallel.hpp"
#include "stencil_mg.hpp"

namespace chronoscan::depth::detail {

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];
      a = parent[a];
    }
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// One pass: regions too small to hold the basis join the neighbour across their strongest
// edge. False when no region was merged.
bool merge_small_regions(UnionFind& uf, int w, int h, const float* wx, const float* wy,
                         std::size_t min_size) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<std::uint32_t> size(n, 0);
  for (std::size_t p = 0; p < n; ++p) ++size[uf.find(static_cast<int>(p))];
  std::vector<float> best_w(n, -1.0f);
  std::vector<int> best_to(n, -1);
  auto consider = [&](std::size_t p, std::size_t q, float wgt) {
    const int a = uf.find(static_cast<int>(p)), b = uf.find(static_cast<int>(q));
    if (a == b) return;
    if (size[a] < min_size && wgt > best_w[a]) {
      best_w[a] = wgt;
      best_to[a] = b;
    }
    if (size[b] < min_size && wgt > best_w[b]) {
      best_w[b] = wgt;
      best_to[b] = a;
    }
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w + x;
      if (x + 1 < w) consider(p, p + 1, wx[p]);
      if (y + 1 < h) consider(p, p + w, wy[p]);
    }
  bool any = false;
  for (std::size_t a = 0; a < n; ++a)
    if (best_to[a] >= 0) {
      uf.unite(static_cast<int>(a), best_to[a]);
      any = true;
    }
  return any;
}

// Regions: union-find over the edges the colours leave (nearly) intact; regions too small to
// hold the basis then join a neighbour (a few passes), so textured areas do not make one
// column per pixel. Returns each pixel's region (its root).
std::vector<int> colour_regions(int w, int h, const float* wx, const float* wy,
                                const DeflationOptions& o) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  UnionFind uf(n);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w + x;
      if (x + 1 < w && wx[p] > o.threshold) uf.unite(static_cast<int>(p), static_cast<int>(p + 1));
      if (y + 1 < h && wy[p] > o.threshold) uf.unite(static_cast<int>(p), static_cast<int>(p + w));
    }
  const std::size_t min_size = static_cast<std::size_t>(std::max(4, 2 * o.basis));
  for (int pass = 0; pass < 3; ++pass)
    if (!merge_small_regions(uf, w, h, wx, wy, min_size)) break;
  std::vector<int> region(n);
  for (std::size_t p = 0; p < n; ++p) region[p] = uf.find(static_cast<int>(p));
  return region;
}

}  // namespace

void RegionDeflation::basis_at(const Tile& T, int x, int y, double* z) const {
  const double u = (x - T.cx) / T.s, v = (y - T.cy) / T.s;
  const double m[6] = {1, u, v, u * v, u * u, v * v};
  for (int k = 0; k < T.count; ++k) {
    double s = 0;
    for (int j = 0; j < nmono_; ++j) s += T.t[k * 6 + j] * m[j];
    z[k] = s;
  }
}

void RegionDeflation::setup(const BandOperator& A, const float* wx, const float* wy,
                            const DeflationOptions& o) {
  if (o.basis != 1 && o.basis != 3 && o.basis != 4 && o.basis != 6)
    throw std::invalid_argument("RegionDeflation: basis must be 1, 3, 4 or 6");
  if (o.tile < 2) throw std::invalid_argument("RegionDeflation: tile must be >= 2");
  w_ = A.w;
  h_ = A.h;
  nmono_ = o.basis;
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  assign_tiles(colour_regions(w_, h_, wx, wy, o), o.tile);
  build_tile_bases(o.tile);
  fill_basis_values();
  const Eigen::SparseMatrix<double> e = coarse_matrix(A);
  e_.compute(e);
  if (e_.info() != Eigen::Success)
    throw std::runtime_error("RegionDeflation: Z^T A Z could not be factorised");
  factor_nnz_ = static_cast<std::size_t>(e_.matrixL().nestedExpression().nonZeros());
  const int m = static_cast<int>(columns_);
  c_.resize(m);
  d_.resize(m);
  threads_ = std::max(1u, cloud::thread_count(A.threads));
  if (n < 20000) threads_ = 1;
  part_.assign(threads_, Eigen::VectorXd::Zero(m));
}

// Tiles: (region, tile cell) pairs.
void RegionDeflation::assign_tiles(const std::vector<int>& region, int tile) {
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  const int tw = (w_ + tile - 1) / tile;
  tile_of_.assign(n, 0);
  tiles_.clear();
  std::unordered_map<std::uint64_t, int> id;
  id.reserve(n / 64 + 16);
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w_ + x;
      const std::uint64_t cell = static_cast<std::uint64_t>(y / tile) * tw + x / tile;
      const std::uint64_t key = static_cast<std::uint64_t>(region[p]) * (n + 1) + cell;
      auto [it, fresh] = id.emplace(key, static_cast<int>(tiles_.size()));
      if (fresh) tiles_.emplace_back();
      tile_of_[p] = it->second;
    }
}

// Per tile: centroid, then an orthonormal basis of the monomials on its pixels.
void RegionDeflation::build_tile_bases(int tile) {
  const std::size_t nt = tiles_.size();
  std::vector<double> cnt(nt, 0);
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      Tile& T = tiles_[tile_of_[static_cast<std::size_t>(y) * w_ + x]];
      T.cx += x;
      T.cy += y;
      cnt[tile_of_[static_cast<std::size_t>(y) * w_ + x]] += 1;
    }
  for (std::size_t t = 0; t < nt; ++t) {
    tiles_[t].cx /= cnt[t];
    tiles_[t].cy /= cnt[t];
    tiles_[t].s = 0.5 * tile;
  }
  std::vector<Eigen::Matrix<double, 6, 6>> gram(nt, Eigen::Matrix<double, 6, 6>::Zero());
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const int t = tile_of_[static_cast<std::size_t>(y) * w_ + x];
      const Tile& T = tiles_[t];
      const double u = (x - T.cx) / T.s, v = (y - T.cy) / T.s;
      Eigen::Matrix<double, 6, 1> m;
      m << 1, u, v, u * v, u * u, v * v;
      gram[t].noalias() += m * m.transpose();
    }
  columns_ = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    Tile& T = tiles_[t];
    const Eigen::MatrixXd g = gram[t].topLeftCorner(nmono_, nmono_);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(g);
    const double top = es.eigenvalues().maxCoeff();
    T.first = static_cast<int>(columns_);
    T.count = 0;
    T.t.fill(0);
    for (int k = nmono_ - 1; k >= 0; --k) {
      const double l = es.eigenvalues()[k];
      if (!(l > 1e-8 * top)) continue;
      for (int j = 0; j < nmono_; ++j)
        T.t[T.count * 6 + j] = es.eigenvectors()(j, k) / std::sqrt(l);
      ++T.count;
    }
    columns_ += static_cast<std::size_t>(T.count);
  }
}

// Each pixel's basis values, z_[p * nmono_ + k].
void RegionDeflation::fill_basis_values() {
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  z_.assign(n * static_cast<std::size_t>(nmono_), 0.0f);
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w_ + x;
      double zz[6];
      basis_at(tiles_[tile_of_[p]], x, y, zz);
      for (int k = 0; k < tiles_[tile_of_[p]].count; ++k)
        z_[p * nmono_ + k] = static_cast<float>(zz[k]);
    }
}

// E = Z^T A Z, tile block by tile block.
Eigen::SparseMatrix<double> RegionDeflation::coarse_matrix(const BandOperator& A) const {
  const std::size_t nt = tiles_.size();
  const std::vector<float>& z = z_;
  std::vector<std::vector<std::pair<int, std::size_t>>> adj(nt);  // (tile, block offset)
  std::vector<std::vector<double>> blocks(nt);
  for (int y = 0; y < h_; ++y)
    for (int x = 0; x < w_; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * w_ + x;
      const int a = tile_of_[p];
      const Tile& Ta = tiles_[a];
      const float* zp = z.data() + p * nmono_;
      auto& list = adj[a];
      for (std::size_t k = 0; k < A.offsets.size(); ++k) {
        const double v = A.bands[k][p];
        if (v == 0) continue;
        const int xx = x + A.offsets[k][0], yy = y + A.offsets[k][1];
        if (xx < 0 || xx >= w_ || yy < 0 || yy >= h_) continue;
        const std::size_t q = static_cast<std::size_t>(yy) * w_ + xx;
        const int b = tile_of_[q];
        const Tile& Tb = tiles_[b];
        std::size_t off = 0;
        bool found = false;
        for (const auto& [bb, o2] : list)
          if (bb == b) {
            off = o2;
            found = true;
            break;
          }
        if (!found) {
          off = blocks[a].size();
          blocks[a].resize(off + static_cast<std::size_t>(Ta.count) * Tb.count, 0.0);
          list.emplace_back(b, off);
        }
        const float* zq = z.data() + q * nmono_;
        double* blk = blocks[a].data() + off;
        for (int i = 0; i < Ta.count; ++i) {
          const double vi = v * zp[i];
          for (int j = 0; j < Tb.count; ++j) blk[i * Tb.count + j] += vi * zq[j];
        }
      }
    }
  std::vector<Eigen::Triplet<double>> trip;
  for (std::size_t a = 0; a < nt; ++a) {
    const Tile& Ta = tiles_[a];
    for (const auto& [b, off] : adj[a]) {
      const Tile& Tb = tiles_[b];
      for (int i = 0; i < Ta.count; ++i)
        for (int j = 0; j < Tb.count; ++j) {
          const double v = blocks[a][off + static_cast<std::size_t>(i) * Tb.count + j];
          // symmetrise: E = (B + B^T) / 2, each side contributes half
          trip.emplace_back(Ta.first + i, Tb.first + j, 0.5 * v);
          trip.emplace_back(Tb.first + j, Ta.first + i, 0.5 * v);
        }
    }
  }
  const int m = static_cast<int>(columns_);
  Eigen::SparseMatrix<double> e(m, m);
  e.setFromTriplets(trip.begin(), trip.end());
  return e;
}

void RegionDeflation::apply(const double* r, double* y) const {
  const int nm = nmono_;
  const unsigned t = threads_;
  cloud::parallel_for(
      t,
      [&](std::size_t t0, std::size_t t1) {
        for (std::size_t k = t0; k < t1; ++k) {
          Eigen::VectorXd& c = part_[k];
          c.setZero();
          const std::size_t a = k * tile_of_.size() / t, b = (k + 1) * tile_of_.size() / t;
          for (std::size_t p = a; p < b; ++p) {
            const Tile& T = tiles_[tile_of_[p]];
            const float* z = z_.data() + p * nm;
            double* cc = c.data() + T.first;
            for (int j = 0; j < T.count; ++j) cc[j] += z[j] * r[p];
          }
        }
      },
      t, 1);
  c_ = part_[0];
  for (unsigned k = 1; k < t; ++k) c_ += part_[k];
  d_ = e_.solve(c_);
  cloud::parallel_for(
      tile_of_.size(),
      [&](std::size_t a, std::size_t b) {
        for (std::size_t p = a; p < b; ++p) {
          const Tile& T = tiles_[tile_of_[p]];
          const float* z = z_.data() + p * nm;
          const double* d = d_.data() + T.first;
          double s = 0;
          for (int j = 0; j < T.count; ++j) s += z[j] * d[j];
          y[p] = s;
        }
      },
      t, 16384);
}

std::size_t RegionDeflation::memory_bytes() const {
  return tile_of_.size() * sizeof(int) + z_.size() * sizeof(float) + tiles_.size() * sizeof(Tile) +
         factor_nnz_ * (sizeof(double) + sizeof(int)) + 2 * columns_ * sizeof(double);
}

}  // namespace chronoscan::depth::detail
