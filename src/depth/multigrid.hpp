// Internal to chronoscan::depth: a geometric multigrid V-cycle on a W x H pixel grid, used
// as the preconditioner of conjugate gradients for the MRF's system A r = b (mrf.cpp).
//
// Coarse grids halve each side; prolongation P is bilinear interpolation (cubic was tried:
// 7 % fewer iterations, 2.5x the time per iteration from denser coarse operators), restriction its
// transpose, and the coarse operators are Galerkin products A_c = P^T A P, so the colour
// weights (edges) carry down to every level without re-discretising. Smoothing is
// symmetric Gauss-Seidel (forward before the coarse correction, backward after), so the
// V-cycle is a symmetric positive definite preconditioner. The coarsest level is solved
// exactly by a sparse LDL^T.
#pragma once

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <memory>
#include <vector>

namespace chronoscan::depth::detail {

using RowMat = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;

struct MultigridOptions {
  int pre_sweeps = 2;           ///< forward Gauss-Seidel sweeps before the coarse correction
  int post_sweeps = 2;          ///< backward sweeps after it
  std::size_t coarsest = 4000;  ///< stop coarsening at or below this many unknowns
};

class Multigrid {
 public:
  /// Builds the hierarchy for A (w * h unknowns, row-major pixels). A must be SPD.
  void setup(const RowMat& A, int w, int h, const MultigridOptions& o);
  /// z = one V-cycle applied to r (z = M^-1 r).
  void apply(const Eigen::VectorXd& r, Eigen::VectorXd* z) const;
  int levels() const { return static_cast<int>(levels_.size()); }
  std::size_t nonzeros() const;  ///< over all levels' operators and prolongations

 private:
  struct Level {
    int w = 0, h = 0;
    RowMat A;  ///< this level's operator
    RowMat P;  ///< prolongation from the next coarser level to this one (empty on the last)
    Eigen::VectorXd diag;
  };
  void cycle(std::size_t l, const Eigen::VectorXd& b, Eigen::VectorXd* x) const;
  std::vector<Level> levels_;
  MultigridOptions o_;
  std::unique_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> coarse_;
  mutable std::vector<Eigen::VectorXd> r_, bc_, xc_;
};

/// Preconditioned CG from *x (warm start) to |A x - b| <= tol |b| or max_it iterations.
/// Returns the iterations; *rel is the final relative residual.
int pcg(const RowMat& A, const Eigen::VectorXd& b, Eigen::VectorXd* x, const Multigrid& M,
        double tol, int max_it, double* rel);

}  // namespace chronoscan::depth::detail
