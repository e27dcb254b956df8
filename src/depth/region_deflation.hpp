// Internal to chronoscan::depth: a region coarse space for the MRF's system A r = b (used with
// the stencil multigrid, stencil_mg.hpp, MrfSolver::kMultigrid).
//
// The colour edges nearly cut the prior's couplings, so each region they enclose carries the
// prior's near-null space (functions with zero second differences along rows and columns:
// 1, x, y, xy), held only by the few measurements in it and the weak anchor. A geometric
// V-cycle resolves those modes poorly near the edges. Here the pixels are grouped into regions
// by union-find over the 4-neighbour edges whose colour weight exceeds a threshold, each
// region is split into square tiles, and every tile contributes the polynomial basis
// (orthonormalised on the tile; dependent columns of thin tiles dropped). Z is that sparse
// basis, E = Z^T A Z is factorised by a sparse LDL^T, and Q = Z E^-1 Z^T (Q A is the
// A-orthogonal projection on span Z) deflates stencil_pcg's start and corrects each V-cycle
// (the A-DEF2 preconditioner). Regions smaller than twice the basis join the neighbour
// across their strongest edge, so texture does not make one column per pixel.
#pragma once

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <array>
#include <cstddef>
#include <vector>

namespace chronoscan::depth::detail {

struct BandOperator;

struct DeflationOptions {
  double threshold = 0.5;  ///< edges with colour weight above this join regions
  int tile = 32;           ///< regions are split into tiles of tile x tile pixels
  int basis = 4;           ///< per tile: 1 (constant), 3 (1, x, y), 4 (+ xy), 6 (+ x^2, y^2)
};

class RegionDeflation {
 public:
  /// Builds Z for the grid of A (w x h) from the edge weights wx[p], wy[p] of the edges
  /// (p, p+1), (p, p+w), and factorises E = Z^T A Z.
  void setup(const BandOperator& A, const float* wx, const float* wy, const DeflationOptions& o);
  /// y = Z E^-1 Z^T r (y may not alias r); both have w * h entries.
  void apply(const double* r, double* y) const;
  std::size_t columns() const { return columns_; }
  std::size_t tiles() const { return tiles_.size(); }
  std::size_t memory_bytes() const;

 private:
  struct Tile {
    double cx = 0, cy = 0, s = 1;  // monomials in u = (x - cx) / s, v = (y - cy) / s
    int first = 0, count = 0;      // columns first .. first + count - 1
    std::array<double, 36> t{};    // column k = sum_j t[k * 6 + j] monomial_j
  };
  void basis_at(const Tile& T, int x, int y, double* z) const;  // count values
  // setup()'s stages.
  void assign_tiles(const std::vector<int>& region, int tile);
  void build_tile_bases(int tile);
  void fill_basis_values();
  Eigen::SparseMatrix<double> coarse_matrix(const BandOperator& A) const;
  int w_ = 0, h_ = 0, nmono_ = 4;
  unsigned threads_ = 1;
  std::vector<float> z_;      // per pixel, nmono_ basis values (first count used)
  std::vector<int> tile_of_;  // per pixel
  std::vector<Tile> tiles_;
  std::size_t columns_ = 0, factor_nnz_ = 0;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> e_;
  mutable Eigen::VectorXd c_, d_;
  mutable std::vector<Eigen::VectorXd> part_;  // per-thread partial Z^T r
};

}  // namespace chronoscan::depth::detail
