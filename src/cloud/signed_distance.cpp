#include "chronoscan/cloud/signed_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

namespace {

bool finite_nonneg(double x) { return std::isfinite(x) && x >= 0; }

/// The q-quantile of v (nearest rank), 0 for an empty vector; reorders v.
double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  const auto it = v.begin() + static_cast<std::ptrdiff_t>(std::min(k, v.size() - 1));
  std::nth_element(v.begin(), it, v.end());
  return *it;
}

constexpr std::size_t kRhoNeighbour = 4;  // rho: distance to the 4th nearest other centre
constexpr double kQuantile = 0.95;

}  // namespace

std::string SdfOptions::validate() const {
  if (!finite_nonneg(rho)) return "rho must be finite and >= 0";
  if (!finite_nonneg(delta)) return "delta must be finite and >= 0";
  return {};
}

DensityNoise estimate_density_noise(const std::vector<Vec3>& centres,
                                    const std::vector<Vec3>& normals,
                                    const std::vector<Vec3>& points, const KdTree& centre_tree,
                                    unsigned threads) {
  if (centres.empty()) throw std::invalid_argument("estimate_density_noise: no centres");
  if (normals.size() != centres.size())
    throw std::invalid_argument("estimate_density_noise: " + std::to_string(normals.size()) +
                                " normals for " + std::to_string(centres.size()) + " centres");
  if (centre_tree.size() != centres.size())
    throw std::invalid_argument("estimate_density_noise: the tree does not index the centres");
  DensityNoise dn;
  // rho: the distance from each centre to its kRhoNeighbour-th nearest other centre.
  std::vector<double> spacing(centres.size(), 0.0);
  parallel_for(
      centres.size(),
      [&](std::size_t b, std::size_t e) {
        std::uint32_t idx[kRhoNeighbour + 1];
        double d2[kRhoNeighbour + 1];
        for (std::size_t i = b; i < e; ++i) {
          const std::size_t m = centre_tree.knn(centres[i], kRhoNeighbour + 1, idx, d2);
          // The centre itself is among the results (at distance 0); take the last other one.
          spacing[i] = m >= 2 ? std::sqrt(d2[m - 1]) : 0.0;
        }
      },
      threads, 512);
  dn.rho = quantile(spacing, kQuantile);
  // delta: the residual of each raw sample from its nearest tangent plane. A sample that
  // is itself a centre (planes given with the points, not fitted) is measured against the
  // nearest other plane: its own says nothing about the noise (it would make delta 0).
  std::vector<double> residual(points.size(), 0.0);
  parallel_for(
      points.size(),
      [&](std::size_t b, std::size_t e) {
        std::uint32_t idx[2];
        double d2[2];
        for (std::size_t i = b; i < e; ++i) {
          const std::size_t m = centre_tree.knn(points[i], 2, idx, d2);
          const std::uint32_t j = (m == 2 && d2[0] == 0.0) ? idx[1] : idx[0];
          residual[i] = std::abs((points[i] - centres[j]).dot(normals[j]));
        }
      },
      threads, 512);
  dn.delta = quantile(residual, kQuantile);
  return dn;
}

struct SignedDistance::State {
  std::vector<Vec3> centres, normals;
  double rho = 0, delta = 0, radius2 = 0;
  bool cutoff = true;
  KdTree tree;
  State(const std::vector<Vec3>& c, const std::vector<Vec3>& n)
      : centres(c), normals(n), tree(centres) {}
};

SignedDistance::SignedDistance(const std::vector<Vec3>& centres, const std::vector<Vec3>& normals,
                               const SdfOptions& options, DensityNoise dn) {
  if (centres.empty()) throw std::invalid_argument("SignedDistance: no tangent planes");
  if (normals.size() != centres.size())
    throw std::invalid_argument("SignedDistance: " + std::to_string(normals.size()) +
                                " normals for " + std::to_string(centres.size()) + " centres");
  if (const auto msg = options.validate(); !msg.empty())
    throw std::invalid_argument("SignedDistance: " + msg);
  if (!finite_nonneg(dn.rho) || !finite_nonneg(dn.delta))
    throw std::invalid_argument("SignedDistance: rho and delta must be finite and >= 0");
  for (std::size_t i = 0; i < centres.size(); ++i) {
    if (!centres[i].allFinite())
      throw std::invalid_argument("SignedDistance: centre " + std::to_string(i) + " is not finite");
    if (!normals[i].allFinite() || std::abs(normals[i].norm() - 1.0) > 1e-6)
      throw std::invalid_argument("SignedDistance: normal " + std::to_string(i) +
                                  " is not a unit vector");
  }
  auto s = std::make_shared<State>(centres, normals);
  s->rho = options.rho > 0 ? options.rho : dn.rho;
  s->delta = options.delta > 0 ? options.delta : dn.delta;
  s->cutoff = options.cutoff;
  if (s->cutoff && !(s->rho + s->delta > 0))
    throw std::invalid_argument("SignedDistance: cutoff needs rho + delta > 0");
  s->radius2 = (s->rho + s->delta) * (s->rho + s->delta);
  s_ = std::move(s);
}

std::optional<double> SignedDistance::operator()(const Vec3& q, std::uint32_t* nearest) const {
  double d2 = 0;
  const std::uint32_t i = s_->tree.nearest(q, &d2);
  if (nearest) *nearest = i;
  const double f = (q - s_->centres[i]).dot(s_->normals[i]);  // Eq. (2.4)
  // Sec. 2.5: z = q - f n is the projection onto the plane; |z - o_i|^2 = |q - o_i|^2 - f^2.
  if (s_->cutoff && d2 - f * f >= s_->radius2) return std::nullopt;
  return f;
}

void SignedDistance::evaluate(const Vec3* queries, std::size_t n, double* values) const {
  for (std::size_t j = 0; j < n; ++j) {
    const auto f = (*this)(queries[j]);
    values[j] = f ? *f : std::numeric_limits<double>::quiet_NaN();
  }
}

double SignedDistance::rho() const { return s_->rho; }
double SignedDistance::delta() const { return s_->delta; }
bool SignedDistance::cutoff() const { return s_->cutoff; }
std::size_t SignedDistance::size() const { return s_->centres.size(); }
const std::vector<Vec3>& SignedDistance::centres() const { return s_->centres; }
const std::vector<Vec3>& SignedDistance::normals() const { return s_->normals; }
const KdTree& SignedDistance::tree() const { return s_->tree; }

}  // namespace chronoscan::cloud
