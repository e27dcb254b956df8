// The MRF of thesis ch. 5: a range for every pixel minimising
//   E = Psi + Phi_1st + Phi_2nd                                          (eq. 5.12)
//   Psi     = l_dat * sum_i sigma_i^2 (r_i - z_i)^2 over measured pixels   (eqs. 5.8, 5.21)
//   Phi_1st = l_1st * sum over 4-neighbour pairs w_ij (r_i - r_j)^2        (eqs. 5.9, 5.10)
//   Phi_2nd = l_2nd * sum_i sum over the horizontal and vertical direction
//             (sum_k w_k (r*_k - r_i))^2,  k = interpolation, left, right   (eqs. 5.13-5.19)
// with w_ij = exp(-|C_i - C_j|^2 / sigma_c^2) (eq. 5.10) on the image colours. Setting the
// gradient to zero gives the sparse SPD system A r = b (eqs. 5.30-5.35).
//
// Two readings of the thesis are made explicit here:
//  - eq. (5.19) as printed weights left extrapolation by the edges on the right and vice
//    versa; the extrapolation that uses nodes i-2, i-1 is weighted here by the edges
//    w_{i-2,i-1} w_{i-1,i} between those nodes, as the text and Fig. 5.12 describe.
//  - the three weights of eq. (5.18) need not sum to one, and r*_i - r_i with r*_i =
//    sum_k w_k r*_k would then penalise the range itself (pulling it towards 0 where every
//    weight is small). The residual used is sum_k w_k (r*_k - r_i), which is zero on any
//    plane (affine case) whatever the weights, and vanishes where no information may flow.
//
// Projective cameras (sec. 5.5.1): the predictions r*_k become eqs. (5.36)-(5.41), linear in
// the ranges once the coefficients alpha, beta, gamma are frozen at the previous solution;
// the system is re-solved with refreshed coefficients (eqs. 5.42-5.43) until the largest
// change falls below a tolerance. The sparsity pattern does not change between iterations,
// so the factorisation's symbolic analysis is done once.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

enum class MrfSolver {
  kAuto,       ///< kCholesky up to auto_cholesky_max unknowns, kMultigrid above (docs/depth.md)
  kCholesky,   ///< sparse Cholesky, symbolic analysis once per pattern
  kCg,         ///< conjugate gradients, Jacobi-preconditioned, warm-started
  kMgCg,       ///< conjugate gradients preconditioned by a multigrid V-cycle, warm-started
  kMultigrid,  ///< CG preconditioned by a stencil multigrid V-cycle on the pixel grid
               ///< (colour-steered prolongation, strip Gauss-Seidel), warm-started
};

struct MrfOptions {
  double lambda_data = 0.7;   ///< l_dat, eq. (5.8)
  double lambda_1st = 0.075;  ///< l_1st, eq. (5.9); 0 = no first-order term
  double lambda_2nd = 45.0;   ///< l_2nd, eq. (5.13); 0 = Diebel and Thrun's MRF
  double sigma_c = 22.36;     ///< colour scale of eq. (5.10), in grey levels of a 0-255 image
                              ///< (not the colour standard deviations of NrcOptions/LicOptions)
  // Laser sensor model, eq. (5.44): sigma_i = 1 - eta exp(-rho_i^2 / (2 sigma_l^2)), rho_i the
  // pixel distance from measured node i to the nearest image edge. eta = 0 turns it off.
  double eta = 0.0;      ///< in [0, 1]. The thesis's footnote gives eta = 0.1 "to almost
                         ///< completely ignore" nodes on edges, which in this formula is
                         ///< eta = 0.9 (sigma_i = 0.1 on an edge)
  double sigma_l = 1.0;  ///< pixels
  double edge_low = 0.1, edge_high = 0.25;  ///< Canny hysteresis, fractions of the largest
                                            ///< gradient magnitude (see edges.hpp)
  // Projective model (sec. 5.5.1), used when a camera is given.
  int max_projective_iterations = 5;   ///< re-solves after the affine solution
  double projective_tolerance = 1e-4;  ///< stop when max |r_m - r_{m-1}| / r < this
  double anchor_weight = 1e-4;  ///< pull towards the nearest measured range, as a fraction of
                                ///< lambda_data, on every pixel: keeps A positive definite
                                ///< where edges isolate a region from every measurement
  // Solver.
  MrfSolver solver = MrfSolver::kAuto;
  std::size_t auto_cholesky_max = 20000;  ///< kAuto: largest problem factorised, pixels
  double cg_tolerance = 1e-6;             ///< CG solvers: stop at |A r - b| <= this * |b|
  int cg_max_iterations = 20000;          ///< kCg
  // Threads are not an option of the model: solve_mrf() takes them as an argument, as the
  // interpolators do, and densify() passes DensifyParams::threads, the one setting.
  // kMultigrid's region coarse space (src/depth/region_deflation.hpp): the pixels split into
  // regions by the colour edges, the regions into square tiles, each tile contributing a
  // polynomial basis (1, x, y, xy: the 2nd-order prior's null space); its Galerkin solve
  // deflates CG and corrects each V-cycle (A-DEF2). Same minimiser; far fewer iterations
  // where edges isolate data-poor regions (docs/depth.md, Solver).
  int mg_deflation = 4;                 ///< basis per tile: 0 = off, 1, 3 (1, x, y), 4 (+xy), 6
  int mg_deflation_tile = 16;           ///< tile side, pixels (>= 2)
  double mg_deflation_threshold = 0.5;  ///< colour weights above this join regions, in [0, 1)

  /// Empty when usable; otherwise a message naming the first bad field.
  std::string validate() const;
};

struct MrfSummary {
  bool converged = false;                 ///< every linear solve reached its tolerance
  std::string solver;                     ///< "cholmod", "eigen-llt", "cg", "mg-cg" or "mg"
  std::size_t unknowns = 0;               ///< pixels
  std::size_t nonzeros = 0;               ///< of A (both triangles)
  std::size_t memory_bytes = 0;           ///< matrix + factor (or CG vectors), measured where known
  int linear_solves = 0;                  ///< 1 (affine) or 1 + projective iterations
  int cg_iterations = 0;                  ///< kCg, kMgCg, kMultigrid: total over all solves
  int multigrid_levels = 0;               ///< kMgCg, kMultigrid
  double residual = 0;                    ///< |A r - b| / |b| of the last solve
  std::vector<double> projective_change;  ///< max relative range change per re-solve
  double seconds_assemble = 0, seconds_factor = 0, seconds_solve = 0;
  std::string message;  ///< empty, or why a solve did not converge
};

struct MrfResult {
  Image range;  ///< one channel, metres; every pixel estimated (finite) when converged
  MrfSummary summary;
};

/// Solves the MRF for `image` (grey or RGB; its colours steer the weights) and the measured
/// nodes (same size). With `camera`, the projective model; without, the affine one.
/// Throws std::invalid_argument for invalid options, mismatched sizes, an empty image or no
/// measured node. `threads`: assembly, CG and multigrid; 0 = all cores.
MrfResult solve_mrf(const Image& image, const MeasuredNodes& nodes, const MrfOptions& options,
                    const PinholeCamera* camera = nullptr, unsigned threads = 0);

/// Confidence sigma_i of each measured node under the sensor model of eq. (5.44).
std::vector<double> sensor_model_confidence(const Image& image, const MeasuredNodes& nodes,
                                            const MrfOptions& options);

/// The MRF energy E (eq. 5.12) of a range image under the affine model; for tests.
double mrf_energy(const Image& image, const MeasuredNodes& nodes, const MrfOptions& options,
                  const Image& range);

}  // namespace chronoscan::depth
