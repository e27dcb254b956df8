// Yaw slip by tracks (sec. 4.1.2 extended): planes matched across sub-clouds are chained into
// tracks (each sighting matched against a track's latest one, up to max_track_gap sub-clouds
// back), then every sub-cloud's yaw correction theta_k and every track's true angle solve one
// sparse weighted least-squares problem:
//   observation  rel_(t,k) + theta_k = A_t      sigma = observation_sigma / sqrt(area)
//   prior        theta_k - theta_(k-1) = 0      sigma = prior_rate_sigma x (t_k - t_(k-1))
// with theta_0 = 0 and rel the sighting's turn from the track's first sighting, summed along
// the track (so no angle wraps, however far a long track turns). A few Huber-reweighted passes keep
// wrong matches from pulling the solution.
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>

#include "yaw_slip_detail.hpp"

namespace chronoscan::laser::detail {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;
constexpr int kRobustPasses = 4;
constexpr double kHuberSigmas = 2.0;  ///< Huber threshold, in observation sigmas
constexpr double kGapCost = 0.25;     ///< added match cost per skipped sub-cloud

struct Sighting {
  std::size_t k = 0, plane = 0;
};

struct Observation {
  std::size_t k = 0;          ///< sub-cloud
  std::size_t track_col = 0;  ///< the track's column
  double rel_rad = 0;         ///< turn from the track's first sighting
  double weight = 0;          ///< 1 / sigma^2
};

struct TrackSolver {
  const std::vector<std::vector<PlaneSighting>>& sightings;
  const std::vector<double>& predicted_rad;
  const YawOptions& options;
  YawSlipResult& result;

  std::vector<std::vector<Sighting>> tracks;
  std::vector<Observation> observations;
  Eigen::VectorXd x;  ///< theta_1..theta_(n-1), then the tracks' angles

  const PlaneSighting& plane(const Sighting& s) const { return sightings[s.k][s.plane]; }

  // Stage 1: chain matches into tracks.
  void chain() {
    std::vector<std::size_t> open;  // tracks whose latest sighting is recent enough
    for (std::size_t k = 0; k < sightings.size(); ++k) {
      const auto& cur = sightings[k];
      open.erase(std::remove_if(open.begin(), open.end(),
                                [&](std::size_t t) {
                                  return k - tracks[t].back().k - 1 > options.max_track_gap;
                                }),
                 open.end());
      std::vector<Candidate> candidates;
      for (std::size_t i = 0; i < open.size(); ++i) {
        const Sighting& tip = tracks[open[i]].back();
        const double predicted = predicted_rad[k] - predicted_rad[tip.k];
        const double gap = static_cast<double>(k - tip.k - 1);
        for (std::size_t j = 0; j < cur.size(); ++j) {
          const double cost = match_cost(plane(tip), cur[j], predicted, options);
          if (cost >= 0) candidates.push_back({cost + kGapCost * gap, i, j});
        }
      }
      const std::vector<std::size_t> match = assign_greedy(std::move(candidates), cur.size());
      for (std::size_t j = 0; j < cur.size(); ++j) {
        if (match[j] != kNone) {
          tracks[open[match[j]]].push_back({k, j});
          ++result.matches[k];
        } else {
          open.push_back(tracks.size());
          tracks.push_back({{k, j}});
        }
      }
      if (k > 0 && result.matches[k] == 0) ++result.unmatched_subclouds;
    }
  }

  // Stage 2: the observations of every track seen at least twice.
  void collect() {
    const std::size_t thetas = sightings.size() - 1;
    std::size_t col = thetas;
    for (const auto& track : tracks) {
      if (track.size() < 2) continue;
      double rel = 0;  // unwrapped along the track: a long track may turn by more than pi
      for (std::size_t i = 0; i < track.size(); ++i) {
        const PlaneSighting& p = plane(track[i]);
        if (i > 0) rel += signed_yaw_angle(plane(track[i - 1]).normal, p.normal);
        const double sigma = options.observation_sigma_deg * kDeg / std::sqrt(p.area_m2);
        observations.push_back({track[i].k, col, rel, 1 / (sigma * sigma)});
      }
      ++col;
      ++result.tracks;
    }
    x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(col));
  }

  double residual(const Observation& o) const {
    const double theta = o.k == 0 ? 0.0 : x[static_cast<Eigen::Index>(o.k - 1)];
    return o.rel_rad + theta - x[static_cast<Eigen::Index>(o.track_col)];
  }

  // Stage 3: weighted least squares (normal equations, sparse LDL^T), Huber-reweighted.
  void solve_once(const std::vector<double>& robust) {
    const auto m = x.size();
    std::vector<Eigen::Triplet<double>> h;
    Eigen::VectorXd g = Eigen::VectorXd::Zero(m);
    const auto add = [&h](Eigen::Index r, Eigen::Index c, double v) { h.emplace_back(r, c, v); };
    for (std::size_t k = 1; k < sightings.size(); ++k) {
      const double sigma =
          options.prior_rate_sigma_deg_s * kDeg * (result.t_s[k] - result.t_s[k - 1]);
      const double w = 1 / (sigma * sigma);
      const auto c = static_cast<Eigen::Index>(k - 1);
      add(c, c, w);
      if (k >= 2) {
        add(c - 1, c - 1, w);
        add(c, c - 1, -w);
        add(c - 1, c, -w);
      }
    }
    for (std::size_t i = 0; i < observations.size(); ++i) {
      const Observation& o = observations[i];
      const double w = o.weight * robust[i];
      const auto a = static_cast<Eigen::Index>(o.track_col);
      add(a, a, w);
      g[a] += w * o.rel_rad;
      if (o.k == 0) continue;
      const auto c = static_cast<Eigen::Index>(o.k - 1);
      add(c, c, w);
      add(c, a, -w);
      add(a, c, -w);
      g[c] -= w * o.rel_rad;
    }
    Eigen::SparseMatrix<double> hessian(m, m);
    hessian.setFromTriplets(h.begin(), h.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(hessian);
    if (ldlt.info() != Eigen::Success) return;  // keep the previous x
    const Eigen::VectorXd solution = ldlt.solve(g);
    if (ldlt.info() == Eigen::Success && solution.allFinite()) x = solution;
  }

  void solve() {
    std::vector<double> robust(observations.size(), 1.0);
    for (int pass = 0; pass < kRobustPasses; ++pass) {
      solve_once(robust);
      for (std::size_t i = 0; i < observations.size(); ++i) {
        const double u = std::abs(residual(observations[i])) * std::sqrt(observations[i].weight);
        robust[i] = u <= kHuberSigmas ? 1.0 : kHuberSigmas / u;
      }
    }
  }

  void write() {
    for (std::size_t k = 1; k < sightings.size(); ++k) {
      result.correction_rad[k] = x[static_cast<Eigen::Index>(k - 1)];
      result.rate_rad_s[k] = (result.correction_rad[k] - result.correction_rad[k - 1]) /
                             (result.t_s[k] - result.t_s[k - 1]);
    }
  }
};

}  // namespace

void solve_yaw_tracks(const std::vector<std::vector<PlaneSighting>>& sightings,
                      const std::vector<double>& predicted_rad, const YawOptions& options,
                      YawSlipResult& result) {
  TrackSolver solver{sightings, predicted_rad, options, result, {}, {}, {}};
  solver.chain();
  solver.collect();
  solver.solve();
  solver.write();
}

}  // namespace chronoscan::laser::detail
