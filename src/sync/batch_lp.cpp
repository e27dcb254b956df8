#include "chronoscan/sync/batch_lp.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace chronoscan::sync {

namespace {

// ---- the dual of (6.24) by revised simplex ------------------------------------------
//
// Columns (the dual's variables), in this order:
//   k in [0, N)          y_k: a = ( t_k, 1, 0), phase II cost  d_k  (upper point k)
//   k in [N, N + M)      z_j: a = (-t'_j, 0, 1), phase II cost -q_j  (lower point j)
//   k = N + M + r        artificial of row r: a = e_r, phase I cost 1
// Rows: 0 is sum y t - sum z t' = 0, 1 is sum y = 1, 2 is sum z = 1 (b = (0, 1, 1)).
//
// B^-1 is kept exactly as adj(B) / det(B) with det > 0, recomputed from the three
// basic columns at every pivot. Rows 1 and 2 of every column are 0/1, so det and the
// adjugate are sums of at most three time entries: with |t|, |v| < 2^61 every
// quantity below stays under 2^127 (bounds in the comments).

struct Column {
  std::int64_t a0 = 0;  // row 0 (a time, |.| < 2^61, or 0/1 for an artificial)
  int a1 = 0;           // row 1
  int a2 = 0;           // row 2
};

struct ExactSolution {
  bool bounded = false;
  // Multipliers pi_r = p_r / det.
  int128 p[3] = {0, 0, 0};
  int128 det = 1;
  int iterations = 0;
};

class MaxSepSimplex {
 public:
  MaxSepSimplex(const std::vector<HullPoint>& upper, const std::vector<HullPoint>& lower)
      : up_(upper), lo_(lower), n_(upper.size()), m_(lower.size()) {}

  ExactSolution solve();

 private:
  enum class Phase { kOne, kTwo };
  enum class Outcome { kOptimal, kUnbounded, kStalled };

  std::size_t columns() const { return n_ + m_ + 3; }
  bool artificial(std::size_t k) const { return k >= n_ + m_; }
  /// Bland order: artificials first (so they leave on ties), then y, then z.
  std::size_t rank(std::size_t k) const { return artificial(k) ? k - (n_ + m_) : k + 3; }
  Column column(std::size_t k) const {
    if (k < n_) return {up_[k].t, 1, 0};
    if (k < n_ + m_) return {-lo_[k - n_].t, 0, 1};
    const std::size_t r = k - (n_ + m_);
    return {r == 0 ? 1 : 0, r == 1 ? 1 : 0, r == 2 ? 1 : 0};
  }
  int128 cost(std::size_t k) const {
    if (phase_ == Phase::kOne) return artificial(k) ? 1 : 0;
    if (k < n_) return up_[k].v;
    if (k < n_ + m_) return -static_cast<int128>(lo_[k - n_].v);
    return 0;
  }
  bool factor();
  void multipliers(int128 p[3]) const;
  int128 reduced_cost(std::size_t k, const int128 p[3]) const;
  void direction(std::size_t k, int128 u[3]) const;
  Outcome iterate(std::size_t max_pivots);
  void pivot(std::size_t position, std::size_t entering);

  const std::vector<HullPoint>& up_;
  const std::vector<HullPoint>& lo_;
  std::size_t n_;
  std::size_t m_;
  Phase phase_ = Phase::kOne;
  std::size_t basis_[3] = {0, 0, 0};
  std::vector<char> is_basic_;
  int128 adj_[3][3] = {};  // B^-1 = adj_ / det_
  int128 det_ = 1;         // < 3 * 2^61
  int128 x_[3] = {};       // basic values = x_ / det_, |x_| < 2^63
  int iterations_ = 0;
};

bool MaxSepSimplex::factor() {
  Column c[3];
  for (int i = 0; i < 3; ++i) c[i] = column(basis_[i]);
  int128 b[3][3];
  for (int i = 0; i < 3; ++i) {
    b[0][i] = c[i].a0;
    b[1][i] = c[i].a1;
    b[2][i] = c[i].a2;
  }
  // adj[i][r] = cofactor (r, i) = (-1)^(r+i) * minor without row r and column i.
  for (int r = 0; r < 3; ++r) {
    const int r1 = r == 0 ? 1 : 0, r2 = r == 2 ? 1 : 2;
    for (int i = 0; i < 3; ++i) {
      const int c1 = i == 0 ? 1 : 0, c2 = i == 2 ? 1 : 2;
      const int128 minor = b[r1][c1] * b[r2][c2] - b[r1][c2] * b[r2][c1];
      adj_[i][r] = ((r + i) % 2 == 0) ? minor : -minor;
    }
  }
  det_ = b[0][0] * adj_[0][0] + b[0][1] * adj_[1][0] + b[0][2] * adj_[2][0];
  if (det_ == 0) return false;
  if (det_ < 0) {
    det_ = -det_;
    for (auto& row : adj_) {
      for (auto& v : row) v = -v;
    }
  }
  for (int i = 0; i < 3; ++i) x_[i] = adj_[i][1] + adj_[i][2];
  return true;
}

void MaxSepSimplex::multipliers(int128 p[3]) const {
  // pi = c_B^T B^-1: p_0 < 3 * 2^61 (adj column 0 is 0/+-1), p_1, p_2 < 3 * 2^123.
  for (int r = 0; r < 3; ++r) {
    p[r] = 0;
    for (int i = 0; i < 3; ++i) p[r] += cost(basis_[i]) * adj_[i][r];
  }
}

int128 MaxSepSimplex::reduced_cost(std::size_t k, const int128 p[3]) const {
  // det * (c_k - pi a_k): each term < 2^125, the sum < 2^126.
  const Column a = column(k);
  return cost(k) * det_ - (p[0] * a.a0 + p[1] * a.a1 + p[2] * a.a2);
}

void MaxSepSimplex::direction(std::size_t k, int128 u[3]) const {
  // det * B^-1 a_k, |u| < 2^61 + 2^62.
  const Column a = column(k);
  for (int i = 0; i < 3; ++i) u[i] = adj_[i][0] * a.a0 + adj_[i][1] * a.a1 + adj_[i][2] * a.a2;
}

void MaxSepSimplex::pivot(std::size_t position, std::size_t entering) {
  is_basic_[basis_[position]] = 0;
  basis_[position] = entering;
  is_basic_[entering] = 1;
  ++iterations_;
}

MaxSepSimplex::Outcome MaxSepSimplex::iterate(std::size_t max_pivots) {
  // Dantzig's rule makes fast progress; after kDegenerateRun pivots in a row that do not
  // move the basic solution, Bland's rule (lowest rank enters, lowest rank leaves on a
  // ratio tie) takes over until one does, so no basis can repeat.
  constexpr int kDegenerateRun = 8;
  int degenerate_run = 0;
  for (std::size_t pivots = 0; pivots < max_pivots; ++pivots) {
    int128 p[3];
    multipliers(p);
    const bool bland = degenerate_run >= kDegenerateRun;
    std::size_t entering = columns();
    int128 best = 0;
    for (std::size_t k = 0; k < n_ + m_; ++k) {  // artificials never (re-)enter
      if (is_basic_[k]) continue;
      const int128 r = reduced_cost(k, p);
      if (r >= 0) continue;
      if (bland) {  // k runs in rank order among real columns
        entering = k;
        break;
      }
      if (r < best) {  // strict: the lowest rank wins ties
        best = r;
        entering = k;
      }
    }
    if (entering == columns()) return Outcome::kOptimal;

    int128 u[3];
    direction(entering, u);
    int leave = -1;
    for (int i = 0; i < 3; ++i) {
      if (u[i] <= 0) continue;
      if (leave < 0) {
        leave = i;
        continue;
      }
      // x_i / u_i versus x_leave / u_leave; products < 2^126.
      const int128 lhs = x_[i] * u[leave];
      const int128 rhs = x_[leave] * u[i];
      if (lhs < rhs || (lhs == rhs && rank(basis_[i]) < rank(basis_[leave]))) leave = i;
    }
    if (leave < 0) return Outcome::kUnbounded;
    const bool degenerate = x_[leave] == 0;
    degenerate_run = degenerate ? degenerate_run + 1 : 0;
    pivot(static_cast<std::size_t>(leave), entering);
    if (!factor()) return Outcome::kStalled;  // cannot happen: the pivot element is > 0
  }
  return Outcome::kStalled;
}

ExactSolution MaxSepSimplex::solve() {
  ExactSolution out;
  if (n_ == 0 || m_ == 0) return out;  // beta_1 or beta_2 is free: unbounded

  // All points at one time t0: the time row is t0 * (row 1 - row 2), alpha is free and
  // the LP collapses to beta_1 = min d, beta_2 = max q. Report alpha = 0.
  const std::int64_t t0 = up_.front().t;
  const bool one_time =
      std::all_of(up_.begin(), up_.end(), [t0](HullPoint p) { return p.t == t0; }) &&
      std::all_of(lo_.begin(), lo_.end(), [t0](HullPoint p) { return p.t == t0; });
  if (one_time) {
    std::int64_t dmin = up_.front().v, qmax = lo_.front().v;
    for (HullPoint p : up_) dmin = std::min(dmin, p.v);
    for (HullPoint p : lo_) qmax = std::max(qmax, p.v);
    out.bounded = true;
    out.p[0] = 0;
    out.p[1] = dmin;
    out.p[2] = -static_cast<int128>(qmax);
    out.det = 1;
    return out;
  }

  is_basic_.assign(columns(), 0);
  for (std::size_t r = 0; r < 3; ++r) {
    basis_[r] = n_ + m_ + r;
    is_basic_[basis_[r]] = 1;
  }
  factor();
  // Exact pivoting cannot cycle under Bland's rule, so this cap is only a backstop.
  const std::size_t max_pivots = 100 * columns() + 10000;

  // Phase I: minimise the sum of the artificials.
  phase_ = Phase::kOne;
  if (iterate(max_pivots) != Outcome::kOptimal) {
    out.iterations = iterations_;
    return out;
  }
  for (int i = 0; i < 3; ++i) {
    if (artificial(basis_[i]) && x_[i] > 0) {  // dual infeasible: the primal is unbounded
      out.iterations = iterations_;
      return out;
    }
  }
  // Drive artificials left at zero out of the basis (degenerate pivots on any nonzero
  // entry of their row; one exists because the rows are independent here).
  for (int i = 0; i < 3; ++i) {
    if (!artificial(basis_[i])) continue;
    for (std::size_t k = 0; k < n_ + m_; ++k) {
      if (is_basic_[k]) continue;
      int128 u[3];
      direction(k, u);
      if (u[i] != 0) {
        pivot(static_cast<std::size_t>(i), k);
        factor();
        break;
      }
    }
  }

  // Phase II: the dual objective.
  phase_ = Phase::kTwo;
  const Outcome o = iterate(max_pivots);
  out.iterations = iterations_;
  // kUnbounded would mean an infeasible primal, impossible for (6.24) (alpha = 0,
  // beta_1 = min d, beta_2 = max q is feasible); kStalled is the backstop above. Both
  // still leave a dual-feasible basis, whose multipliers are reported.
  (void)o;
  out.bounded = true;
  multipliers(out.p);
  out.det = det_;
  return out;
}

void check_points(const std::vector<HullPoint>& points, const char* which) {
  for (const HullPoint& p : points) {
    if (p.t <= -kMaxHullCoordinate || p.t >= kMaxHullCoordinate || p.v <= -kMaxHullCoordinate ||
        p.v >= kMaxHullCoordinate) {
      throw std::invalid_argument(std::string("solve_maxsep_lp: ") + which +
                                  " point coordinate outside (-2^61, 2^61)");
    }
  }
}

ExactSolution solve_exact(const std::vector<HullPoint>& upper,
                          const std::vector<HullPoint>& lower) {
  check_points(upper, "upper");
  check_points(lower, "lower");
  MaxSepSimplex simplex(upper, lower);
  return simplex.solve();
}

LpSolution to_solution(const ExactSolution& s) {
  LpSolution out;
  out.bounded = s.bounded;
  out.iterations = s.iterations;
  if (!s.bounded) return out;
  const long double det = static_cast<long double>(s.det);
  out.slope = static_cast<double>(static_cast<long double>(s.p[0]) / det);
  out.beta_upper_ns = static_cast<double>(static_cast<long double>(s.p[1]) / det);
  out.beta_lower_ns = static_cast<double>(static_cast<long double>(-s.p[2]) / det);
  // beta_1 - beta_2 = (p_1 + p_2) / det, one rounding.
  out.separation_ns = static_cast<double>(static_cast<long double>(s.p[1] + s.p[2]) / det);
  return out;
}

}  // namespace

LpSolution solve_maxsep_lp(const std::vector<HullPoint>& upper,
                           const std::vector<HullPoint>& lower) {
  return to_solution(solve_exact(upper, lower));
}

UpdateResult BatchLpEstimator::update(const Exchange& e) {
  const Admission admitted = admit_exchange(frame_, e, &order_);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;

  order_.advance(e);
  upper_.push_back(pts->upper);
  lower_.push_back(pts->lower);

  const ExactSolution s = solve_exact(upper_, lower_);
  solution_ = to_solution(s);
  p0_ = s.p[0];
  p1_ = s.p[1];
  p2_ = s.p[2];
  den_ = s.det;
  return {UpdateStatus::kAccepted, SyncEvent::kNone};
}

void BatchLpEstimator::reset() {
  upper_.clear();
  lower_.clear();
  solution_ = LpSolution{};
  p0_ = p1_ = p2_ = 0;
  den_ = 1;
  frame_.clear();
  order_ = ServerOrder{};
}

std::optional<ClockModel> BatchLpEstimator::model() const {
  if (!solution_.bounded || upper_.empty()) return std::nullopt;
  // Mid line at the anchor, exactly: (beta_1 + beta_2) / 2 + alpha t_a
  //   = (p_1 - p_2 + 2 p_0 t_a) / (2 det);  |numerator| < 2^126 + 2^125.
  const std::int64_t ta = upper_.back().t;
  const int128 num = p1_ - p2_ + 2 * p0_ * static_cast<int128>(ta);
  const int128 den = 2 * den_;
  int128 q = num / den;
  int128 rem = num % den;
  if (rem < 0) {
    q -= 1;
    rem += den;
  }
  // model_at gives the anchor and skew; the offset is set here, exactly (as a double,
  // q would round).
  ClockModel m = frame_.model_at(ta, 0.0, solution_.slope);
  const int128 whole = static_cast<int128>(frame_.offset_origin().count()) + q;
  const int128 lo = std::numeric_limits<std::int64_t>::min();
  const int128 hi = std::numeric_limits<std::int64_t>::max();
  m.anchor_offset = Duration(static_cast<std::int64_t>(std::clamp(whole, lo, hi)));
  m.anchor_offset_frac =
      static_cast<double>(static_cast<long double>(rem) / static_cast<long double>(den));
  return m;
}

std::optional<std::pair<ServerTime, Duration>> BatchLpEstimator::reference() const {
  if (!frame_.is_set()) return std::nullopt;
  return std::make_pair(frame_.time_origin(), frame_.offset_origin());
}

}  // namespace chronoscan::sync
