#include "multigrid.hpp"

#include <cmath>
#include <stdexcept>

namespace chronoscan::depth::detail {

namespace {

// Prolongation from a ceil(w/2) x ceil(h/2) grid (coarse node (I, J) sits on fine node
// (2I, 2J)) to the w x h grid, a tensor product of 1-D rules: an even fine node copies its
// coarse node; an odd one between coarse nodes i and i+1 takes the cubic midpoint rule
// (-1, 9, 9, -1)/16 of nodes i-1..i+2 where they exist, else the linear (1, 1)/2; one past
// the last coarse node copies it. Cubic interpolation (order 4) with its transpose as
// restriction satisfies m_P + m_R > 2m for the fourth-order operator (m = 2), which the
// bilinear rule does not; it halves the iterations here.
constexpr bool kCubic = false;
void taps_1d(int x, int nc, std::vector<std::pair<int, double>>* t) {
  t->clear();
  if (x % 2 == 0) {
    t->emplace_back(x / 2, 1.0);
    return;
  }
  const int i = (x - 1) / 2;
  if (i + 1 >= nc) {
    t->emplace_back(i, 1.0);
  } else if (kCubic && i - 1 >= 0 && i + 2 < nc) {
    t->emplace_back(i - 1, -1.0 / 16);
    t->emplace_back(i, 9.0 / 16);
    t->emplace_back(i + 1, 9.0 / 16);
    t->emplace_back(i + 2, -1.0 / 16);
  } else {
    t->emplace_back(i, 0.5);
    t->emplace_back(i + 1, 0.5);
  }
}

RowMat prolongation(int w, int h, int wc, int hc) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(w) * h * 16);
  std::vector<std::pair<int, double>> tx, ty;
  for (int y = 0; y < h; ++y) {
    taps_1d(y, hc, &ty);
    for (int x = 0; x < w; ++x) {
      taps_1d(x, wc, &tx);
      const int row = y * w + x;
      for (const auto& [j, v] : ty)
        for (const auto& [i, u] : tx) t.emplace_back(row, j * wc + i, u * v);
    }
  }
  RowMat P(w * h, wc * hc);
  P.setFromTriplets(t.begin(), t.end());
  return P;
}

// Gauss-Seidel sweep on A x = b, forward or backward.
void gauss_seidel(const RowMat& A, const Eigen::VectorXd& diag, const Eigen::VectorXd& b,
                  Eigen::VectorXd* x, bool forward) {
  const int n = static_cast<int>(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  double* xv = x->data();
  auto row = [&](int i) {
    double s = b[i];
    for (int k = outer[i]; k < outer[i + 1]; ++k) s -= val[k] * xv[inner[k]];
    xv[i] += s / diag[i];
  };
  if (forward) {
    for (int i = 0; i < n; ++i) row(i);
  } else {
    for (int i = n - 1; i >= 0; --i) row(i);
  }
}

}  // namespace

void Multigrid::setup(const RowMat& A, int w, int h, const MultigridOptions& o) {
  if (A.rows() != static_cast<Eigen::Index>(w) * h || A.cols() != A.rows())
    throw std::invalid_argument("Multigrid: matrix size does not match the grid");
  o_ = o;
  levels_.clear();
  levels_.push_back({w, h, A, {}, A.diagonal()});
  while (static_cast<std::size_t>(levels_.back().w) * levels_.back().h > o.coarsest &&
         levels_.back().w > 2 && levels_.back().h > 2) {
    Level& f = levels_.back();
    const int wc = (f.w + 1) / 2, hc = (f.h + 1) / 2;
    f.P = prolongation(f.w, f.h, wc, hc);
    const RowMat AP = f.A * f.P;
    RowMat Ac = RowMat(f.P.transpose()) * AP;
    Ac.prune(0.0);
    Eigen::VectorXd d = Ac.diagonal();
    levels_.push_back({wc, hc, std::move(Ac), {}, std::move(d)});
  }
  coarse_ = std::make_unique<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>();
  coarse_->compute(Eigen::SparseMatrix<double>(levels_.back().A));
  if (coarse_->info() != Eigen::Success)
    throw std::runtime_error("Multigrid: the coarsest system could not be factorised");
  r_.resize(levels_.size());
  bc_.resize(levels_.size());
  xc_.resize(levels_.size());
}

std::size_t Multigrid::nonzeros() const {
  std::size_t n = 0;
  for (const auto& l : levels_) n += static_cast<std::size_t>(l.A.nonZeros() + l.P.nonZeros());
  return n;
}

void Multigrid::cycle(std::size_t l, const Eigen::VectorXd& b, Eigen::VectorXd* x) const {
  const Level& L = levels_[l];
  if (l + 1 == levels_.size()) {
    *x = coarse_->solve(b);
    return;
  }
  x->setZero(b.size());
  for (int s = 0; s < o_.pre_sweeps; ++s) gauss_seidel(L.A, L.diag, b, x, true);
  r_[l] = b - L.A * (*x);
  bc_[l] = L.P.transpose() * r_[l];
  cycle(l + 1, bc_[l], &xc_[l]);
  *x += L.P * xc_[l];
  for (int s = 0; s < o_.post_sweeps; ++s) gauss_seidel(L.A, L.diag, b, x, false);
}

void Multigrid::apply(const Eigen::VectorXd& r, Eigen::VectorXd* z) const { cycle(0, r, z); }

int pcg(const RowMat& A, const Eigen::VectorXd& b, Eigen::VectorXd* x, const Multigrid& M,
        double tol, int max_it, double* rel) {
  Eigen::VectorXd r = b - A * (*x), z, p, q;
  const double bn = b.norm() > 0 ? b.norm() : 1.0;
  double rn = r.norm();
  int it = 0;
  if (rn <= tol * bn) {
    *rel = rn / bn;
    return 0;
  }
  M.apply(r, &z);
  p = z;
  double rz = r.dot(z);
  while (it < max_it) {
    q = A * p;
    const double alpha = rz / p.dot(q);
    *x += alpha * p;
    r -= alpha * q;
    ++it;
    rn = r.norm();
    if (rn <= tol * bn) break;
    M.apply(r, &z);
    const double rz2 = r.dot(z);
    p = z + (rz2 / rz) * p;
    rz = rz2;
  }
  *rel = rn / bn;
  return it;
}

}  // namespace chronoscan::depth::detail
