#include "chronoscan/depth/mrf.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/cloud/parallel.hpp"
#include "chronoscan/depth/edges.hpp"
#include "chronoscan/depth/interpolation.hpp"
#include "multigrid.hpp"
#include "region_deflation.hpp"
#include "stencil_mg.hpp"

#ifdef CHRONOSCAN_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

namespace chronoscan::depth {

namespace {

using cloud::parallel_for;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A keeps A's pattern fixed: row p couples p with p + k*s for k in [-4, 4] along each axis
// (two second-order rows share at most a 5-node window on one axis). Band b in [0, 17):
// b = 0 the diagonal, 1..8 horizontal offsets -4..-1, 1..4, 9..16 vertical ones.
constexpr int kBands = 17;
constexpr std::array<int, kBands> kDx = {0, -4, -3, -2, -1, 1, 2, 3, 4, 0, 0, 0, 0, 0, 0, 0, 0};
constexpr std::array<int, kBands> kDy = {0, 0, 0, 0, 0, 0, 0, 0, 0, -4, -3, -2, -1, 1, 2, 3, 4};
int band_of(int d, bool vertical) {     // d in [-4, 4] \ {0}
  const int k = d < 0 ? d + 4 : d + 3;  // -4..-1 -> 0..3, 1..4 -> 4..7
  return 1 + (vertical ? 8 : 0) + k;
}

// One second-order row per pixel and direction: coefficients on the five nodes
// i-2s .. i+2s (index 2 = the pixel itself).
struct SecondOrderRows {
  std::vector<std::array<float, 5>> h, v;
};

struct Problem {
  int w = 0, h = 0;
  std::size_t n = 0;
  std::vector<float> wx, wy;        // colour weights of the edges (i, i+1) and (i, i+w), eq. (5.10)
  std::vector<double> data_weight;  // l_dat * sigma_i^2 per pixel (0 if unmeasured)
  std::vector<double> data_value;   // z_i
  std::vector<double> anchor;       // initial ranges
  bool projective = false;
  std::vector<Eigen::Vector3d> rays;
};

float colour_weight(const Image& img, std::size_t a, std::size_t b, double inv_s2) {
  double d2 = 0;
  for (int c = 0; c < img.channels; ++c) {
    const double d = static_cast<double>(img.data[a * img.channels + c]) -
                     static_cast<double>(img.data[b * img.channels + c]);
    d2 += d * d;
  }
  return static_cast<float>(std::exp(-d2 * inv_s2));
}

// Eq. (5.18)-(5.19) along one direction, with the projective predictions (5.36)-(5.41) when
// rays are given (coefficients frozen at `r`). Writes the five coefficients of
// sum_k w_k (r*_k - r_i) on nodes i-2s..i+2s; `ok[j]` says node i+(j-2)s exists.
void second_order_row(const float* wm, const float* wp, const bool* ok, const Eigen::Vector3d* n,
                      const double* r, std::array<float, 5>* out) {
  // wm[0] = w(i-2s, i-s), wm[1] = w(i-s, i); wp[0] = w(i, i+s), wp[1] = w(i+s, i+2s).
  std::array<double, 5> c = {0, 0, 0, 0, 0};
  const double wi = ok[1] && ok[3] ? static_cast<double>(wm[1]) * wp[0] : 0.0;
  const double wl = ok[0] && ok[1] ? static_cast<double>(wm[0]) * wm[1] * (1.0 - wi) : 0.0;
  const double wr = ok[3] && ok[4] ? static_cast<double>(wp[0]) * wp[1] * (1.0 - wi) : 0.0;
  // Coefficients of each prediction on its two nodes (affine: 1/2 1/2, -1 2, 2 -1).
  double ia = 0.5, ib = 0.5, la = -1.0, lb = 2.0, ra = 2.0, rb = -1.0;
  if (n != nullptr) {
    const Eigen::Vector3d& ni = n[2];
    auto point = [&](int j) -> Eigen::Vector3d { return r[j] * n[j]; };
    // Fraction t along the segment p -> q where it meets ray i: |p x n_i| / |(p - q) x n_i|
    // (eqs. 5.37, 5.39, 5.41); the predicted range is n_i . (p + t (q - p)).
    auto along = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q, double fallback) {
      const double den = (p - q).cross(ni).norm();
      const double t = p.cross(ni).norm() / den;
      return std::isfinite(t) && den > 0 ? t : fallback;
    };
    if (wi > 0) {  // eq. (5.36): from i-s (p) to i+s (q)
      const double a = std::clamp(along(point(1), point(3), 0.5), 0.0, 1.0);
      ia = (1 - a) * ni.dot(n[1]);
      ib = a * ni.dot(n[3]);
    }
    if (wl > 0) {  // eq. (5.38): from i-2s (p) through i-s (q), beta >= 1
      const double b = std::clamp(along(point(0), point(1), 2.0), 1.0, 10.0);
      la = (1 - b) * ni.dot(n[0]);
      lb = b * ni.dot(n[1]);
    }
    if (wr > 0) {  // eq. (5.40): from i+2s (p) through i+s (q)
      const double g = std::clamp(along(point(4), point(3), 2.0), 1.0, 10.0);
      ra = g * ni.dot(n[3]);
      rb = (1 - g) * ni.dot(n[4]);
    }
  }
  c[1] += wi * ia;
  c[3] += wi * ib;
  c[0] += wl * la;
  c[1] += wl * lb;
  c[3] += wr * ra;
  c[4] += wr * rb;
  c[2] -= wi + wl + wr;
  for (int j = 0; j < 5; ++j) (*out)[j] = static_cast<float>(c[j]);
}

void build_second_order(const Problem& P, const std::vector<double>* r, SecondOrderRows* rows,
                        unsigned threads) {
  rows->h.assign(P.n, {0, 0, 0, 0, 0});
  rows->v.assign(P.n, {0, 0, 0, 0, 0});
  parallel_for(
      static_cast<std::size_t>(P.h),
      [&](std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
          for (int x = 0; x < P.w; ++x) {
            const std::size_t i = static_cast<std::size_t>(y) * P.w + x;
            for (int dir = 0; dir < 2; ++dir) {
              const bool vert = dir == 1;
              const int pos = vert ? y : x, len = vert ? P.h : P.w;
              const std::ptrdiff_t s = vert ? P.w : 1;
              const std::vector<float>& we = vert ? P.wy : P.wx;
              bool ok[5];
              for (int j = 0; j < 5; ++j) ok[j] = pos + j - 2 >= 0 && pos + j - 2 < len;
              auto node = [&](int j) {
                return static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + (j - 2) * s);
              };
              // Edge weight between node j and j+1 of the window (0 if outside).
              auto edge = [&](int j) { return ok[j] && ok[j + 1] ? we[node(j)] : 0.0f; };
              const float wm[2] = {edge(0), edge(1)};
              const float wp[2] = {edge(2), edge(3)};
              std::array<float, 5>& out = vert ? rows->v[i] : rows->h[i];
              if (P.projective && r != nullptr) {
                Eigen::Vector3d nn[5];
                double rr[5];
                for (int j = 0; j < 5; ++j) {
                  const std::size_t q = ok[j] ? node(j) : i;
                  nn[j] = P.rays[q];
                  rr[j] = (*r)[q];
                }
                second_order_row(wm, wp, ok, nn, rr, &out);
              } else {
                second_order_row(wm, wp, ok, nullptr, nullptr, &out);
              }
            }
          }
        }
      },
      threads, 8);
}

// A in band form: band[b][p] = A(p, p + offset_b), gathered per row (race-free).
struct BandMatrix {
  int w = 0, h = 0;
  std::size_t n = 0;
  std::vector<double> band[kBands];
  std::vector<double> b;
};

void assemble(const Problem& P, const SecondOrderRows& rows, const MrfOptions& o, BandMatrix* A,
              unsigned threads) {
  A->w = P.w;
  A->h = P.h;
  A->n = P.n;
  for (auto& bd : A->band) bd.assign(P.n, 0.0);
  A->b.assign(P.n, 0.0);
  const double l1 = o.lambda_1st, l2 = o.lambda_2nd;
  parallel_for(
      static_cast<std::size_t>(P.h),
      [&](std::size_t y0, std::size_t y1) {
        for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
          for (int x = 0; x < P.w; ++x) {
            const std::size_t p = static_cast<std::size_t>(y) * P.w + x;
            // Data (eq. 5.21) and the anchor.
            // Weak pull towards the nearest-node ranges (options.anchor_weight): keeps A
            // positive definite where edges cut a region off from every measurement (the
            // colour weights are then ~1e-100, not 0) and gives such a region that range.
            const double anchor = o.anchor_weight * o.lambda_data;
            A->band[0][p] += P.data_weight[p] + anchor;
            A->b[p] += P.data_weight[p] * P.data_value[p] + anchor * P.anchor[p];
            // First order (eq. 5.9), each 4-neighbour edge once.
            if (l1 > 0) {
              if (x + 1 < P.w) {
                const double e = l1 * P.wx[p];
                A->band[0][p] += e;
                A->band[band_of(1, false)][p] -= e;
              }
              if (x > 0) {
                const double e = l1 * P.wx[p - 1];
                A->band[0][p] += e;
                A->band[band_of(-1, false)][p] -= e;
              }
              if (y + 1 < P.h) {
                const double e = l1 * P.wy[p];
                A->band[0][p] += e;
                A->band[band_of(1, true)][p] -= e;
              }
              if (y > 0) {
                const double e = l1 * P.wy[p - P.w];
                A->band[0][p] += e;
                A->band[band_of(-1, true)][p] -= e;
              }
            }
            // Second order (eq. 5.26): rows centred at c = p - 2s .. p + 2s that include p.
            if (l2 > 0) {
              for (int dir = 0; dir < 2; ++dir) {
                const bool vert = dir == 1;
                const int pos = vert ? y : x, len = vert ? P.h : P.w;
                const std::ptrdiff_t s = vert ? P.w : 1;
                const auto& R = vert ? rows.v : rows.h;
                for (int dc = -2; dc <= 2; ++dc) {
                  if (pos + dc < 0 || pos + dc >= len) continue;
                  const std::size_t c =
                      static_cast<std::size_t>(static_cast<std::ptrdiff_t>(p) + dc * s);
                  const auto& row = R[c];
                  const double cp = row[2 - dc];  // p is node (-dc) of the row centred at c
                  if (cp == 0) continue;
                  for (int j = 0; j < 5; ++j) {
                    const double cq = row[j];
                    if (cq == 0) continue;
                    const int d = dc + (j - 2);  // q = p + d*s
                    const double v = l2 * cp * cq;
                    if (d == 0)
                      A->band[0][p] += v;
                    else
                      A->band[band_of(d, vert)][p] += v;
                  }
                }
              }
            }
          }
        }
      },
      threads, 4);
}

void multiply(const BandMatrix& A, const std::vector<double>& x, std::vector<double>* y,
              unsigned threads) {
  y->resize(A.n);
  parallel_for(
      static_cast<std::size_t>(A.h),
      [&](std::size_t y0, std::size_t y1) {
        for (int yy = static_cast<int>(y0); yy < static_cast<int>(y1); ++yy) {
          for (int xx = 0; xx < A.w; ++xx) {
            const std::size_t p = static_cast<std::size_t>(yy) * A.w + xx;
            double s = A.band[0][p] * x[p];
            for (int b = 1; b < kBands; ++b) {
              const double a = A.band[b][p];
              if (a == 0) continue;
              s += a * x[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(p) + kDx[b] +
                                                  static_cast<std::ptrdiff_t>(kDy[b]) * A.w)];
            }
            (*y)[p] = s;
          }
        }
      },
      threads, 16);
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// Jacobi-preconditioned CG from x (warm start). Returns iterations; *rel = |r| / |b|.
int solve_cg(const BandMatrix& A, std::vector<double>* x, const MrfOptions& o, double* rel,
             unsigned threads) {
  const std::size_t n = A.n;
  std::vector<double> r(n), z(n), p(n), q(n), dinv(n);
  for (std::size_t i = 0; i < n; ++i) dinv[i] = 1.0 / A.band[0][i];
  multiply(A, *x, &q, threads);
  for (std::size_t i = 0; i < n; ++i) r[i] = A.b[i] - q[i];
  const double bn = std::sqrt(dot(A.b, A.b));
  const double target = o.cg_tolerance * (bn > 0 ? bn : 1.0);
  for (std::size_t i = 0; i < n; ++i) z[i] = dinv[i] * r[i];
  p = z;
  double rz = dot(r, z);
  int it = 0;
  double rn = std::sqrt(dot(r, r));
  while (rn > target && it < o.cg_max_iterations) {
    multiply(A, p, &q, threads);
    const double alpha = rz / dot(p, q);
    for (std::size_t i = 0; i < n; ++i) {
      (*x)[i] += alpha * p[i];
      r[i] -= alpha * q[i];
    }
    for (std::size_t i = 0; i < n; ++i) z[i] = dinv[i] * r[i];
    const double rz2 = dot(r, z);
    const double beta = rz2 / rz;
    rz = rz2;
    for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    rn = std::sqrt(dot(r, r));
    ++it;
  }
  *rel = rn / (bn > 0 ? bn : 1.0);
  return it;
}

using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// The lower triangle of A in CSC with the full band pattern (zeros kept), so that the
// symbolic analysis of the first factorisation serves every later one.
SpMat to_sparse_lower(const BandMatrix& A) {
  SpMat m(static_cast<int>(A.n), static_cast<int>(A.n));
  std::vector<int> counts(A.n, 0);
  // Column p of the lower triangle: rows p + offset for positive offsets (+1..+4 on x, on y).
  for (std::size_t p = 0; p < A.n; ++p) {
    const int x = static_cast<int>(p % A.w), y = static_cast<int>(p / A.w);
    int c = 1;
    for (int d = 1; d <= 4; ++d) {
      c += x + d < A.w;
      c += y + d < A.h;
    }
    counts[p] = c;
  }
  m.reserve(counts);
  for (std::size_t p = 0; p < A.n; ++p) {
    const int x = static_cast<int>(p % A.w), y = static_cast<int>(p / A.w);
    const int col = static_cast<int>(p);
    m.insert(col, col) = A.band[0][p];
    for (int d = 1; d <= 4; ++d)
      if (x + d < A.w) m.insert(col + d, col) = A.band[band_of(d, false)][p];
    for (int d = 1; d <= 4; ++d)
      if (y + d < A.h) m.insert(col + d * A.w, col) = A.band[band_of(d, true)][p];
  }
  m.makeCompressed();
  return m;
}

// Sparse Cholesky with the symbolic analysis kept between factorisations.
class Cholesky {
 public:
  bool factor_and_solve(const BandMatrix& A, std::vector<double>* x, double* seconds_factor,
                        double* seconds_solve, std::size_t* factor_nnz) {
    const SpMat m = to_sparse_lower(A);
    auto t0 = Clock::now();
#ifdef CHRONOSCAN_HAVE_CHOLMOD
    if (!analysed_) {
      llt_.analyzePattern(m);
      analysed_ = true;
    }
    llt_.factorize(m);
    if (llt_.info() != Eigen::Success) return false;
    // CHOLMOD's own account of its peak memory, in bytes (as doubles' worth).
    *factor_nnz = static_cast<std::size_t>(llt_.cholmod().memory_usage) / sizeof(double);
#else
    if (!analysed_) {
      llt_.analyzePattern(m);
      analysed_ = true;
    }
    llt_.factorize(m);
    if (llt_.info() != Eigen::Success) return false;
    *factor_nnz = static_cast<std::size_t>(llt_.matrixL().nestedExpression().nonZeros());
#endif
    *seconds_factor += since(t0);
    t0 = Clock::now();
    const Eigen::Map<const Eigen::VectorXd> b(A.b.data(), static_cast<Eigen::Index>(A.n));
    const Eigen::VectorXd sol = llt_.solve(b);
    if (llt_.info() != Eigen::Success || !sol.allFinite()) return false;
    x->assign(sol.data(), sol.data() + sol.size());
    *seconds_solve += since(t0);
    return true;
  }
  static const char* name() {
#ifdef CHRONOSCAN_HAVE_CHOLMOD
    return "cholmod";
#else
    return "eigen-llt";
#endif
  }

 private:
  bool analysed_ = false;
#ifdef CHRONOSCAN_HAVE_CHOLMOD
  Eigen::CholmodSupernodalLLT<SpMat, Eigen::Lower> llt_;
#else
  Eigen::SimplicialLLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> llt_;
#endif
};

// The full symmetric A in compressed rows, for the multigrid hierarchy.
detail::RowMat to_row_major(const BandMatrix& A) {
  detail::RowMat m(static_cast<int>(A.n), static_cast<int>(A.n));
  std::vector<int> counts(A.n);
  for (std::size_t p = 0; p < A.n; ++p) {
    const int x = static_cast<int>(p % A.w), y = static_cast<int>(p / A.w);
    int c = 0;
    for (int b = 0; b < kBands; ++b) {
      const int xx = x + kDx[b], yy = y + kDy[b];
      c += xx >= 0 && xx < A.w && yy >= 0 && yy < A.h;
    }
    counts[p] = c;
  }
  m.reserve(counts);
  for (std::size_t p = 0; p < A.n; ++p) {
    const int x = static_cast<int>(p % A.w), y = static_cast<int>(p / A.w);
    // Columns in increasing order: vertical -4..-1, horizontal -4..-1, diagonal, +1..+4, ...
    static constexpr int order[kBands] = {9, 10, 11, 12, 1, 2, 3, 4, 0, 5, 6, 7, 8, 13, 14, 15, 16};
    for (int b : order) {
      const int xx = x + kDx[b], yy = y + kDy[b];
      if (xx < 0 || xx >= A.w || yy < 0 || yy >= A.h) continue;
      m.insert(static_cast<int>(p), yy * A.w + xx) = A.band[b][p];
    }
  }
  m.makeCompressed();
  return m;
}

double residual_norm(const BandMatrix& A, const std::vector<double>& x, unsigned threads) {
  std::vector<double> q;
  multiply(A, x, &q, threads);
  double rr = 0, bb = 0;
  for (std::size_t i = 0; i < A.n; ++i) {
    rr += (A.b[i] - q[i]) * (A.b[i] - q[i]);
    bb += A.b[i] * A.b[i];
  }
  return std::sqrt(rr) / (bb > 0 ? std::sqrt(bb) : 1.0);
}

Problem make_problem(const Image& image, const MeasuredNodes& nodes, const MrfOptions& o,
                     const PinholeCamera* camera, const std::vector<double>& confidence,
                     unsigned threads) {
  Problem P;
  P.w = image.width;
  P.h = image.height;
  P.n = image.pixels();
  const double inv_s2 = 1.0 / (o.sigma_c * o.sigma_c);
  P.wx.assign(P.n, 0.0f);
  P.wy.assign(P.n, 0.0f);
  for (int y = 0; y < P.h; ++y) {
    for (int x = 0; x < P.w; ++x) {
      const std::size_t i = image.index(x, y);
      if (x + 1 < P.w) P.wx[i] = colour_weight(image, i, i + 1, inv_s2);
      if (y + 1 < P.h) P.wy[i] = colour_weight(image, i, i + P.w, inv_s2);
    }
  }
  P.data_weight.assign(P.n, 0.0);
  P.data_value.assign(P.n, 0.0);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const std::size_t i = nodes.pixel[k];
    const double s = confidence[k];
    P.data_weight[i] = o.lambda_data * s * s;
    P.data_value[i] = nodes.range[k];
  }
  const Image nr = nearest_range(nodes, threads);
  P.anchor.assign(nr.data.begin(), nr.data.end());
  if (camera != nullptr) {
    P.projective = true;
    P.rays.resize(P.n);
    for (int y = 0; y < P.h; ++y)
      for (int x = 0; x < P.w; ++x) P.rays[image.index(x, y)] = camera->ray(x, y);
  }
  return P;
}

void check_inputs(const Image& image, const MeasuredNodes& nodes, const MrfOptions& o,
                  const PinholeCamera* camera) {
  if (auto m = o.validate(); !m.empty()) throw std::invalid_argument("solve_mrf: " + m);
  if (auto m = image.validate(); !m.empty()) throw std::invalid_argument("solve_mrf: image: " + m);
  if (image.empty()) throw std::invalid_argument("solve_mrf: empty image");
  if (nodes.width != image.width || nodes.height != image.height)
    throw std::invalid_argument("solve_mrf: measurements are for a " + std::to_string(nodes.width) +
                                "x" + std::to_string(nodes.height) + " image, the image is " +
                                std::to_string(image.width) + "x" + std::to_string(image.height));
  if (nodes.empty()) throw std::invalid_argument("solve_mrf: no measured node");
  if (nodes.range.size() != nodes.size() || nodes.confidence.size() != nodes.size())
    throw std::invalid_argument("solve_mrf: measured nodes are inconsistent");
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes.pixel[k] >= image.pixels() || !known_range(static_cast<float>(nodes.range[k])))
      throw std::invalid_argument("solve_mrf: measured node " + std::to_string(k) +
                                  " is off the image or has no valid range");
  }
  if (camera != nullptr) {
    if (auto m = camera->validate(); !m.empty())
      throw std::invalid_argument("solve_mrf: camera: " + m);
  }
}

}  // namespace

std::string MrfOptions::validate() const {
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!(std::isfinite(lambda_data) && lambda_data > 0)) return "lambda_data must be > 0";
  if (!nonneg(lambda_1st)) return "lambda_1st must be finite and >= 0";
  if (!nonneg(lambda_2nd)) return "lambda_2nd must be finite and >= 0";
  if (!(std::isfinite(sigma_c) && sigma_c > 0)) return "sigma_c must be > 0";
  if (!(eta >= 0 && eta <= 1)) return "eta must be in [0, 1]";
  if (!(std::isfinite(sigma_l) && sigma_l > 0)) return "sigma_l must be > 0";
  if (!(edge_low >= 0 && edge_low <= edge_high && edge_high <= 1))
    return "edge thresholds must satisfy 0 <= edge_low <= edge_high <= 1";
  if (max_projective_iterations < 0 || max_projective_iterations > 100)
    return "max_projective_iterations must be in [0, 100]";
  if (!(projective_tolerance > 0)) return "projective_tolerance must be > 0";
  if (!(anchor_weight > 0 && anchor_weight < 1)) return "anchor_weight must be in (0, 1)";
  if (!(cg_tolerance > 0 && cg_tolerance < 1)) return "cg_tolerance must be in (0, 1)";
  if (cg_max_iterations < 1) return "cg_max_iterations must be >= 1";
  if (mg_deflation != 0 && mg_deflation != 1 && mg_deflation != 3 && mg_deflation != 4 &&
      mg_deflation != 6)
    return "mg_deflation must be 0, 1, 3, 4 or 6";
  if (mg_deflation_tile < 2) return "mg_deflation_tile must be >= 2";
  if (!(mg_deflation_threshold >= 0 && mg_deflation_threshold < 1))
    return "mg_deflation_threshold must be in [0, 1)";
  if (solver != MrfSolver::kAuto && solver != MrfSolver::kCholesky && solver != MrfSolver::kCg &&
      solver != MrfSolver::kMgCg && solver != MrfSolver::kMultigrid)
    return "solver is not an MrfSolver";
  return {};
}

std::vector<double> sensor_model_confidence(const Image& image, const MeasuredNodes& nodes,
                                            const MrfOptions& o) {
  std::vector<double> s(nodes.size(), 1.0);
  if (o.eta <= 0 || nodes.empty()) {
    for (std::size_t k = 0; k < nodes.size(); ++k)
      s[k] = k < nodes.confidence.size() ? nodes.confidence[k] : 1.0;
    return s;
  }
  EdgeOptions eo;
  eo.low = o.edge_low;
  eo.high = o.edge_high;
  const auto edges = detect_edges(image, eo);
  const auto dist = distance_to_edges(edges, image.width, image.height);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const double rho = dist[nodes.pixel[k]];
    const double base = k < nodes.confidence.size() ? nodes.confidence[k] : 1.0;
    // Eq. (5.44).
    const double model =
        std::isfinite(rho) ? 1.0 - o.eta * std::exp(-rho * rho / (2 * o.sigma_l * o.sigma_l)) : 1.0;
    s[k] = base * model;
  }
  return s;
}

MrfResult solve_mrf(const Image& image, const MeasuredNodes& nodes, const MrfOptions& o,
                    const PinholeCamera* camera, unsigned threads) {
  check_inputs(image, nodes, o, camera);
  MrfResult out;
  MrfSummary& sum = out.summary;
  auto t0 = Clock::now();
  const auto confidence = sensor_model_confidence(image, nodes, o);
  const Problem P = make_problem(image, nodes, o, camera, confidence, threads);
  SecondOrderRows rows;
  BandMatrix A;
  build_second_order(P, nullptr, &rows, threads);  // affine coefficients first
  assemble(P, rows, o, &A, threads);
  sum.seconds_assemble += since(t0);
  sum.unknowns = P.n;
  {
    std::size_t nnz = 0;
    for (int b = 0; b < kBands; ++b)
      for (std::size_t p = 0; p < P.n; ++p) {
        const int x = static_cast<int>(p % P.w) + kDx[b], y = static_cast<int>(p / P.w) + kDy[b];
        nnz += x >= 0 && x < P.w && y >= 0 && y < P.h;
      }
    sum.nonzeros = nnz;
  }
  const bool use_cg = o.solver == MrfSolver::kCg;
  const bool use_mg = o.solver == MrfSolver::kMgCg;
  const bool use_smg = o.solver == MrfSolver::kMultigrid ||
                       (o.solver == MrfSolver::kAuto && P.n > o.auto_cholesky_max);
  sum.solver = use_cg ? "cg" : use_mg ? "mg-cg" : use_smg ? "mg" : Cholesky::name();
  std::size_t smg_bytes = 0;
  std::size_t mg_nonzeros = 0;
  std::vector<double> x = P.anchor;  // warm start: nearest measured range
  Cholesky chol;
  std::size_t factor_nnz = 0;
  bool all_ok = true;
  auto solve = [&]() {
    ++sum.linear_solves;
    if (use_smg) {
      auto ts = Clock::now();
      std::vector<std::array<int, 2>> offsets(kBands);
      std::vector<const double*> bands(kBands);
      for (int b = 0; b < kBands; ++b) {
        offsets[b] = {kDx[b], kDy[b]};
        bands[b] = A.band[b].data();
      }
      detail::StencilMgOptions so;
      so.threads = threads;
      detail::StencilMultigrid mg;
      mg.setup(P.w, P.h, offsets, bands, P.wx.data(), P.wy.data(), so);
      sum.multigrid_levels = mg.levels();
      // Hierarchy + the five CG vectors (x, r, z, p, q, padded).
      smg_bytes =
          std::max(smg_bytes, mg.memory_bytes() + 5 * (P.n + 2 * mg.fine_pad()) * sizeof(double));
      const detail::BandOperator op{P.w, P.h, offsets, bands, threads};
      detail::RegionDeflation defl;
      if (o.mg_deflation > 0) {
        detail::DeflationOptions dop;
        dop.basis = o.mg_deflation;
        dop.tile = o.mg_deflation_tile;
        dop.threshold = o.mg_deflation_threshold;
        defl.setup(op, P.wx.data(), P.wy.data(), dop);
        smg_bytes = std::max(smg_bytes, mg.memory_bytes() + defl.memory_bytes() +
                                            7 * (P.n + 2 * mg.fine_pad()) * sizeof(double));
      }
      sum.seconds_factor += since(ts);
      ts = Clock::now();
      double rel = 0;
      sum.cg_iterations += detail::stencil_pcg(op, A.b, &x, mg, o.cg_tolerance, o.cg_max_iterations,
                                               &rel, o.mg_deflation > 0 ? &defl : nullptr);
      sum.seconds_solve += since(ts);
      if (!(rel <= o.cg_tolerance)) {
        all_ok = false;
        sum.message = "mg stopped at " + std::to_string(o.cg_max_iterations) +
                      " iterations with relative residual " + std::to_string(rel);
      }
    } else if (use_mg) {
      auto ts = Clock::now();
      const detail::RowMat M = to_row_major(A);
      detail::Multigrid mg;
      mg.setup(M, P.w, P.h, detail::MultigridOptions{});
      sum.multigrid_levels = mg.levels();
      mg_nonzeros = std::max(mg_nonzeros, mg.nonzeros());
      sum.seconds_factor += since(ts);
      ts = Clock::now();
      Eigen::VectorXd xv =
          Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(P.n));
      const Eigen::VectorXd bv =
          Eigen::Map<const Eigen::VectorXd>(A.b.data(), static_cast<Eigen::Index>(P.n));
      double rel = 0;
      sum.cg_iterations += detail::pcg(M, bv, &xv, mg, o.cg_tolerance, o.cg_max_iterations, &rel);
      x.assign(xv.data(), xv.data() + xv.size());
      sum.seconds_solve += since(ts);
      if (!(rel <= o.cg_tolerance)) {
        all_ok = false;
        sum.message = "mg-cg stopped at " + std::to_string(o.cg_max_iterations) +
                      " iterations with relative residual " + std::to_string(rel);
      }
    } else if (use_cg) {
      const auto ts = Clock::now();
      double rel = 0;
      sum.cg_iterations += solve_cg(A, &x, o, &rel, threads);
      sum.seconds_solve += since(ts);
      if (!(rel <= o.cg_tolerance)) {
        all_ok = false;
        sum.message = "cg stopped at " + std::to_string(o.cg_max_iterations) +
                      " iterations with relative residual " + std::to_string(rel);
      }
    } else if (!chol.factor_and_solve(A, &x, &sum.seconds_factor, &sum.seconds_solve,
                                      &factor_nnz)) {
      all_ok = false;
      sum.message = "the Cholesky factorisation failed (matrix not positive definite)";
    }
  };
  solve();
  if (P.projective && all_ok) {
    for (int it = 0; it < o.max_projective_iterations; ++it) {
      const std::vector<double> prev = x;
      t0 = Clock::now();
      build_second_order(P, &prev, &rows, threads);  // eqs. (5.36)-(5.41) at r_{m-1}
      assemble(P, rows, o, &A, threads);             // A_{m-1}, eq. (5.43)
      sum.seconds_assemble += since(t0);
      solve();  // eq. (5.42)
      if (!all_ok) break;
      double change = 0;
      for (std::size_t i = 0; i < P.n; ++i)
        change = std::max(change, std::abs(x[i] - prev[i]) / std::max(std::abs(prev[i]), 1e-12));
      sum.projective_change.push_back(change);
      if (change < o.projective_tolerance) break;
    }
  }
  sum.residual = residual_norm(A, x, threads);
  sum.converged = all_ok;
  sum.memory_bytes = sum.nonzeros * (sizeof(double)) + factor_nnz * sizeof(double) +
                     (use_cg ? 5 * P.n * sizeof(double) : 0) +
                     mg_nonzeros * (sizeof(double) + sizeof(int)) +
                     (use_mg ? 8 * P.n * sizeof(double) : 0) + smg_bytes;
  out.range = Image(P.w, P.h, 1);
  for (std::size_t i = 0; i < P.n; ++i)
    out.range.data[i] = all_ok ? static_cast<float>(x[i]) : std::numeric_limits<float>::quiet_NaN();
  return out;
}

double mrf_energy(const Image& image, const MeasuredNodes& nodes, const MrfOptions& o,
                  const Image& range) {
  check_inputs(image, nodes, o, nullptr);
  if (range.width != image.width || range.height != image.height || range.channels != 1)
    throw std::invalid_argument("mrf_energy: range image size");
  const auto confidence = sensor_model_confidence(image, nodes, o);
  const Problem P = make_problem(image, nodes, o, nullptr, confidence, 0);
  SecondOrderRows rows;
  build_second_order(P, nullptr, &rows, 1);
  auto r = [&](std::size_t i) { return static_cast<double>(range.data[i]); };
  double e = 0;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const std::size_t i = nodes.pixel[k];
    e += P.data_weight[i] * (r(i) - P.data_value[i]) * (r(i) - P.data_value[i]);
  }
  for (int y = 0; y < P.h; ++y) {
    for (int x = 0; x < P.w; ++x) {
      const std::size_t i = image.index(x, y);
      if (x + 1 < P.w) e += o.lambda_1st * P.wx[i] * (r(i) - r(i + 1)) * (r(i) - r(i + 1));
      if (y + 1 < P.h) e += o.lambda_1st * P.wy[i] * (r(i) - r(i + P.w)) * (r(i) - r(i + P.w));
      for (int dir = 0; dir < 2; ++dir) {
        const bool vert = dir == 1;
        const int pos = vert ? y : x, len = vert ? P.h : P.w;
        const std::ptrdiff_t s = vert ? P.w : 1;
        const auto& row = vert ? rows.v[i] : rows.h[i];
        double res = 0;
        for (int j = 0; j < 5; ++j) {
          if (pos + j - 2 < 0 || pos + j - 2 >= len) continue;
          res += row[j] * r(static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + (j - 2) * s));
        }
        e += o.lambda_2nd * res * res;
      }
    }
  }
  return e;
}

}  // namespace chronoscan::depth
