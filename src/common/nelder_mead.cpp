// The Nelder-Mead simplex (thesis sec. 4.1.1 minimises eq. 4.4 with Matlab's fminsearch):
// reflection 1, expansion 2, contraction 1/2, shrink 1/2, in the order of Lagarias et al.
// (1998), with ties kept in index order so the result is deterministic.
#include "chronoscan/common/nelder_mead.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace chronoscan::common {

std::string NelderMeadOptions::validate() const {
  if (max_iterations < 1) return "NelderMeadOptions.max_iterations must be >= 1";
  if (!std::isfinite(initial_step) || !(initial_step > 0)) {
    return "NelderMeadOptions.initial_step must be finite and > 0";
  }
  if (!std::isfinite(x_tolerance) || x_tolerance < 0) {
    return "NelderMeadOptions.x_tolerance must be finite and >= 0";
  }
  if (!std::isfinite(f_tolerance) || f_tolerance < 0) {
    return "NelderMeadOptions.f_tolerance must be finite and >= 0";
  }
  return {};
}

namespace {

using Point = std::vector<double>;
using Function = std::function<double(const Point&)>;

// The simplex's n + 1 vertices and their values, kept sorted best first.
struct Simplex {
  std::vector<Point> x;
  std::vector<double> f;
  std::size_t evaluations = 0;
};

double evaluate(const Function& f, const Point& x, Simplex& s) {
  ++s.evaluations;
  const double v = f(x);
  return std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
}

// c + t (p - c).
Point along(const Point& c, const Point& p, double t) {
  Point out(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) out[i] = c[i] + t * (p[i] - c[i]);
  return out;
}

void sort_vertices(Simplex& s) {
  std::vector<std::size_t> order(s.x.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return s.f[a] < s.f[b]; });
  std::vector<Point> x;
  std::vector<double> f;
  for (const std::size_t i : order) {
    x.push_back(std::move(s.x[i]));
    f.push_back(s.f[i]);
  }
  s.x = std::move(x);
  s.f = std::move(f);
}

bool has_converged(const Simplex& s, const NelderMeadOptions& options) {
  double dx = 0, df = 0;
  for (std::size_t k = 1; k < s.x.size(); ++k) {
    for (std::size_t i = 0; i < s.x[0].size(); ++i) {
      dx = std::max(dx, std::abs(s.x[k][i] - s.x[0][i]));
    }
    // Equal values (infinities included) differ by 0.
    if (s.f[k] != s.f[0]) df = std::max(df, std::abs(s.f[k] - s.f[0]));
  }
  return dx <= options.x_tolerance && df <= options.f_tolerance;
}

// One iteration: replaces the worst vertex, or shrinks towards the best.
void step(const Function& f, Simplex& s) {
  const std::size_t n = s.x.size() - 1;
  Point c(n, 0.0);  // centroid of all but the worst
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < n; ++i) c[i] += s.x[k][i] / static_cast<double>(n);
  }
  const Point xr = along(c, s.x[n], -1.0);
  const double fr = evaluate(f, xr, s);
  Point accept;
  double fa = 0;
  if (fr < s.f[0]) {
    Point xe = along(c, s.x[n], -2.0);
    const double fe = evaluate(f, xe, s);
    accept = fe < fr ? std::move(xe) : xr;
    fa = std::min(fe, fr);
  } else if (fr < s.f[n - 1]) {
    accept = xr;
    fa = fr;
  } else {
    const bool outside = fr < s.f[n];
    Point xc = outside ? along(c, xr, 0.5) : along(c, s.x[n], 0.5);
    const double fc = evaluate(f, xc, s);
    if (outside ? fc <= fr : fc < s.f[n]) {
      accept = std::move(xc);
      fa = fc;
    }
  }
  if (!accept.empty()) {
    s.x[n] = std::move(accept);
    s.f[n] = fa;
  } else {
    for (std::size_t k = 1; k <= n; ++k) {
      s.x[k] = along(s.x[0], s.x[k], 0.5);
      s.f[k] = evaluate(f, s.x[k], s);
    }
  }
  sort_vertices(s);
}

}  // namespace

NelderMeadResult nelder_mead(const Function& f, std::vector<double> x0,
                             const NelderMeadOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (x0.empty()) throw std::invalid_argument("nelder_mead: x0 must not be empty");
  for (const double v : x0) {
    if (!std::isfinite(v)) throw std::invalid_argument("nelder_mead: x0 must be finite");
  }
  Simplex s;
  const std::size_t n = x0.size();
  s.x.assign(n + 1, x0);
  for (std::size_t i = 0; i < n; ++i) s.x[i + 1][i] += options.initial_step;
  for (const Point& x : s.x) s.f.push_back(evaluate(f, x, s));
  sort_vertices(s);

  NelderMeadResult result;
  while (!(result.converged = has_converged(s, options)) &&
         result.iterations < options.max_iterations) {
    step(f, s);
    ++result.iterations;
  }
  result.converged = result.converged && std::isfinite(s.f[0]);
  result.x = s.x[0];
  result.value = s.f[0];
  result.evaluations = s.evaluations;
  return result;
}

}  // namespace chronoscan::common
