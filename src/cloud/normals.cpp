#include "chronoscan/cloud/normals.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

namespace {

using Mat3 = Eigen::Matrix3d;

// Collinear when l1 <= kCollinear * l2: the neighbourhood spans no plane (a width below
// 1e-5 of its length), so the normal is any direction perpendicular to the line.
constexpr double kCollinear = 1e-10;
// Below this relative eigenvalue gap, or residual, the closed-form 3x3 solve is replaced by
// Eigen's iterative (QR) solver, which is backward stable for nearly repeated eigenvalues.
constexpr double kDirectGap = 1e-6;
constexpr double kDirectResidual = 1e-10;

struct Moments {
  Vec3 centroid = Vec3::Zero();
  Mat3 cov = Mat3::Zero();  // (1/m) sum (p - o)(p - o)^T, app. A (M^T M / m)
};

// Two-pass covariance about the centroid, in double (app. A, eqs. A.6 and A.10).
Moments moments(const std::vector<Vec3>& pts, const std::uint32_t* idx, std::size_t m) {
  Moments r;
  Vec3 s = Vec3::Zero();
  for (std::size_t j = 0; j < m; ++j) s += pts[idx[j]];
  r.centroid = s / static_cast<double>(m);
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const Vec3 d = pts[idx[j]] - r.centroid;
    xx += d.x() * d.x();
    xy += d.x() * d.y();
    xz += d.x() * d.z();
    yy += d.y() * d.y();
    yz += d.y() * d.z();
    zz += d.z() * d.z();
  }
  const double inv = 1.0 / static_cast<double>(m);
  r.cov << xx * inv, xy * inv, xz * inv, xy * inv, yy * inv, yz * inv, xz * inv, yz * inv, zz * inv;
  return r;
}

// Eigenvalues ascending (clamped at 0) and the eigenvector of the smallest: the plane normal
// (app. A, eq. A.12). Closed form first; iterative when that is not trustworthy.
void plane_eigen(const Mat3& c, Vec3* evals, Vec3* normal) {
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(c);
  Vec3 ev = es.eigenvalues();
  Vec3 n = es.eigenvectors().col(0);
  const double scale = std::max(std::abs(ev[2]), std::numeric_limits<double>::min());
  bool ok = ev.allFinite() && n.allFinite() && std::abs(n.squaredNorm() - 1.0) < 1e-12 &&
            ev[1] - ev[0] > kDirectGap * scale;
  if (ok) ok = (c * n - ev[0] * n).norm() <= kDirectResidual * scale;
  if (!ok) {
    es.compute(c);
    ev = es.eigenvalues();
    n = es.eigenvectors().col(0);
  }
  if (!n.allFinite() || n.squaredNorm() < 0.5) n = Vec3::UnitZ();
  *evals = ev.cwiseMax(0.0);
  *normal = n.normalized();
}

// Surface variation, eq. (2.1); 1/3 (no preferred direction) for a single repeated point.
double variation_of(const Vec3& ev) {
  const double sum = ev.sum();
  return sum > 0 ? ev[0] / sum : 1.0 / 3.0;
}

// Smallest eigenvalue only, from running sums about the shift x_i (near the centroid, so
// the one-pass formula loses little): sec. 2.3.2's adaptive search over prefixes.
struct RunningSums {
  Vec3 s = Vec3::Zero();
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  std::size_t m = 0;
  void add(const Vec3& d) {
    s += d;
    xx += d.x() * d.x();
    xy += d.x() * d.y();
    xz += d.x() * d.z();
    yy += d.y() * d.y();
    yz += d.y() * d.z();
    zz += d.z() * d.z();
    ++m;
  }
  double variation() const {
    const double inv = 1.0 / static_cast<double>(m);
    const Vec3 mu = s * inv;
    Mat3 c;
    c << xx * inv - mu.x() * mu.x(), xy * inv - mu.x() * mu.y(), xz * inv - mu.x() * mu.z(), 0,
        yy * inv - mu.y() * mu.y(), yz * inv - mu.y() * mu.z(), 0, 0, zz * inv - mu.z() * mu.z();
    c(1, 0) = c(0, 1);
    c(2, 0) = c(0, 2);
    c(2, 1) = c(1, 2);
    Eigen::SelfAdjointEigenSolver<Mat3> es;
    es.computeDirect(c, Eigen::EigenvaluesOnly);
    Vec3 ev = es.eigenvalues();
    if (!ev.allFinite()) {
      es.compute(c, Eigen::EigenvaluesOnly);
      ev = es.eigenvalues();
    }
    return variation_of(ev.cwiseMax(0.0));
  }
};

}  // namespace

std::string NormalOptions::validate() const {
  if (k < 3) return "k must be >= 3 (a plane needs three points)";
  if (k > 65535) return "k must be <= 65535";
  if (adaptive) {
    if (k_max < k) return "k_max must be >= k";
    if (k_max > 65535) return "k_max must be <= 65535";
    if (k_step == 0) return "k_step must be >= 1";
    if (patience == 0) return "patience must be >= 1";
    if (!(max_variation >= 0 && max_variation <= 1.0 / 3.0))
      return "max_variation must be in [0, 1/3]";
  }
  if (!(max_centroid_offset > 0)) return "max_centroid_offset must be > 0";
  if (!(min_sight_cos >= -1 && min_sight_cos <= 1)) return "min_sight_cos must be in [-1, 1]";
  if (sight_overfetch < 1 || sight_overfetch > 16) return "sight_overfetch must be in [1, 16]";
  return {};
}

TangentPlanes estimate_tangent_planes(const std::vector<Vec3>& points, const KdTree& tree,
                                      const NormalOptions& options) {
  return estimate_tangent_planes(points, tree, options, {});
}

TangentPlanes estimate_tangent_planes(const std::vector<Vec3>& points, const KdTree& tree,
                                      const NormalOptions& options,
                                      const std::vector<Vec3>& viewpoints) {
  if (auto m = options.validate(); !m.empty())
    throw std::invalid_argument("estimate_tangent_planes: " + m);
  if (tree.size() != points.size())
    throw std::invalid_argument("estimate_tangent_planes: the tree indexes " +
                                std::to_string(tree.size()) + " points, not " +
                                std::to_string(points.size()));
  const std::size_t n = points.size();
  if (!viewpoints.empty() && viewpoints.size() != 1 && viewpoints.size() != n)
    throw std::invalid_argument("estimate_tangent_planes: " + std::to_string(viewpoints.size()) +
                                " viewpoints for " + std::to_string(n) + " points");
  TangentPlanes out;
  out.drop_outliers = options.drop_outliers;
  out.centres.resize(n);
  out.normals.resize(n);
  out.variation.resize(n);
  out.k_used.resize(n);
  out.status.resize(n);
  if (n == 0) return out;
  const std::size_t kq = std::min(options.adaptive ? options.k_max : options.k, n);
  const std::size_t k0 = std::min(options.k, kq);
  const std::vector<std::uint32_t> order = morton_order(points);
  // Unit sight directions s_i (zero = unknown: passes every test).
  std::vector<Eigen::Vector3f> sight;
  const bool use_sight = !viewpoints.empty() && options.min_sight_cos > -1;
  if (use_sight) {
    sight.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = viewpoints[viewpoints.size() == 1 ? 0 : i] - points[i];
      const double len = d.norm();
      sight[i] =
          std::isfinite(len) && len > 0 ? (d / len).cast<float>().eval() : Eigen::Vector3f::Zero();
    }
  }
  const std::size_t kfetch = use_sight ? std::min(n, kq * options.sight_overfetch) : kq;
  const float min_cos = static_cast<float>(options.min_sight_cos);

  parallel_for(
      n,
      [&](std::size_t b, std::size_t e) {
        std::vector<std::uint32_t> idx(kfetch);
        std::vector<double> d2(kfetch);
        for (std::size_t r = b; r < e; ++r) {
          const std::size_t i = order[r];
          const Vec3& x = points[i];
          std::size_t got = tree.knn(x, kfetch, idx.data(), d2.data());
          if (use_sight) {
            // Keep, nearest first, the neighbours seen from this point's side (up to kq).
            const Eigen::Vector3f si = sight[i];
            std::size_t kept = 0;
            for (std::size_t j = 0; j < got && kept < kq; ++j) {
              const std::uint32_t q = idx[j];
              if (q == i || si.isZero() || sight[q].isZero() || si.dot(sight[q]) >= min_cos)
                idx[kept++] = q;
            }
            got = kept;
          } else {
            got = std::min(got, kq);
          }
          std::size_t m = std::min(k0, got);
          std::uint8_t status = kPlaneOk;
          if (options.adaptive && m >= 3) {
            // Sec. 2.3.2: grow k while sigma_k > max_variation; stop at k_max, or when
            // sigma_k has increased `patience` steps running (curvature rather than noise),
            // keeping the fit with the smallest sigma_k seen. patience 1 is the thesis' rule;
            // more rides out the step-to-step jitter of sigma_k under heavy noise.
            RunningSums rs;
            for (std::size_t j = 0; j < m; ++j) rs.add(points[idx[j]] - x);
            double sigma = rs.variation();
            double best_sigma = sigma;
            std::size_t best_m = m, rising = 0;
            while (sigma > options.max_variation) {
              if (m >= got) {
                if (best_sigma > options.max_variation) status = kPlaneNeedsMoreK;
                break;
              }
              const std::size_t next = std::min(got, m + options.k_step);
              for (std::size_t j = m; j < next; ++j) rs.add(points[idx[j]] - x);
              const double s2 = rs.variation();
              m = next;
              rising = s2 > sigma ? rising + 1 : 0;
              sigma = s2;
              if (s2 < best_sigma) {
                best_sigma = s2;
                best_m = m;
              }
              if (rising >= options.patience) break;
            }
            m = best_m;
          }
          Vec3 ev = Vec3::Zero();
          Vec3 normal = Vec3::UnitZ();
          Vec3 centre = x;
          if (m >= 1) {
            const Moments mo = moments(points, idx.data(), m);
            centre = mo.centroid;
            plane_eigen(mo.cov, &ev, &normal);
            // Sec. 2.5.1: a sample far from its neighbourhood centroid is an outlier.
            const double rms = std::sqrt(std::max(mo.cov.trace(), 0.0));
            if ((x - centre).norm() > options.max_centroid_offset * rms) status = kPlaneOutlier;
          }
          if (m < 3 || !(ev[2] > 0) || ev[1] <= kCollinear * ev[2]) status = kPlaneDegenerate;
          out.centres[i] = centre;
          out.normals[i] = normal;
          out.variation[i] = static_cast<float>(variation_of(ev));
          out.k_used[i] = static_cast<std::uint16_t>(m);
          out.status[i] = status;
        }
      },
      options.threads, 256);

  for (std::size_t i = 0; i < n; ++i) {
    const auto s = out.status[i];
    if (s == kPlaneDegenerate || (options.drop_outliers && s != kPlaneOk)) ++out.dropped;
  }
  return out;
}

std::vector<bool> keep_mask(const TangentPlanes& planes) {
  std::vector<bool> keep(planes.status.size());
  for (std::size_t i = 0; i < keep.size(); ++i) {
    const auto s = planes.status[i];
    keep[i] = s == kPlaneOk || (!planes.drop_outliers && s != kPlaneDegenerate);
  }
  return keep;
}

}  // namespace chronoscan::cloud
