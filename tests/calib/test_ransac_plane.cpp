// RANSAC plane extraction (thesis sec. 4.2.3): seeded synthetic clouds of several planes
// with outliers against the truth, the least-squares plane against an SVD oracle, and the
// option checks.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <random>
#include <stdexcept>

#include "chronoscan/calib/ransac_plane.hpp"

namespace chronoscan::calib {
namespace {

using V3 = Eigen::Vector3d;

struct TruePlane {
  V3 normal;
  double offset;
  std::size_t count;
};

/// Points on `planes` (patches of 1 m around the plane's foot point) with Gaussian noise
/// along the normal, then uniform outliers in a 3 m cube; labels: plane index or -1.
std::vector<V3> synthetic_cloud(const std::vector<TruePlane>& planes, std::size_t outliers,
                                double sigma, std::uint64_t seed, std::vector<int>* labels) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5), cube(-1.5, 1.5);
  std::normal_distribution<double> g(0, sigma);
  std::vector<V3> pts;
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const V3 n = planes[k].normal, a = n.unitOrthogonal(), b = n.cross(a);
    for (std::size_t i = 0; i < planes[k].count; ++i) {
      pts.push_back(planes[k].offset * n + u(rng) * a + u(rng) * b + g(rng) * n);
      labels->push_back(static_cast<int>(k));
    }
  }
  for (std::size_t i = 0; i < outliers; ++i) {
    pts.push_back(V3(cube(rng), cube(rng), cube(rng)));
    labels->push_back(-1);
  }
  return pts;
}

/// The plane's normal and offset signed like the truth's.
void expect_plane(const PlaneFit& f, const TruePlane& t, double angle_tol, double offset_tol) {
  const double s = f.normal.dot(t.normal) < 0 ? -1 : 1;
  EXPECT_LT(std::acos(std::min(1.0, s * f.normal.dot(t.normal))), angle_tol);
  EXPECT_NEAR(s * f.offset, t.offset, offset_tol);
}

}  // namespace

TEST(RansacPlane, ExtractsSeededPlanesInOrderOfSupport) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed * 77);
    std::normal_distribution<double> g(0, 1);
    std::vector<TruePlane> truth;
    for (std::size_t k = 0; k < 3; ++k)
      truth.push_back({V3(g(rng), g(rng), g(rng)).normalized(), 0.8 * (k + 1), 600 - 150 * k});
    std::vector<int> labels;
    const auto pts = synthetic_cloud(truth, 200, 0.005, seed, &labels);
    RansacPlaneOptions o;
    o.threshold_m = 0.02;
    o.seed = seed;
    o.min_inliers = 100;
    const std::vector<PlaneFit> planes = extract_planes(pts, o);
    ASSERT_EQ(planes.size(), 3u);  // the outliers support no fourth plane of 100
    for (std::size_t k = 0; k < 3; ++k) {
      expect_plane(planes[k], truth[k], 0.01, 0.002);
      std::size_t right = 0;
      for (std::size_t i : planes[k].inliers) right += labels[i] == static_cast<int>(k);
      EXPECT_GT(right, 0.92 * truth[k].count);  // the others' planes cross each patch
      EXPECT_LT(planes[k].inliers.size(), truth[k].count + 40);
      EXPECT_NEAR(planes[k].rms_m, 0.005, 0.0015);
    }
  }
}

TEST(RansacPlane, SubsetAndTooLittleSupport) {
  std::vector<int> labels;
  const auto pts =
      synthetic_cloud({{V3::UnitZ(), 0, 100}, {V3::UnitX(), 1, 100}}, 0, 0.001, 3, &labels);
  std::vector<std::size_t> second;
  for (std::size_t i = 100; i < 200; ++i) second.push_back(i);
  RansacPlaneOptions o;
  const auto f = ransac_plane(pts, second, o);
  ASSERT_TRUE(f.has_value());
  expect_plane(*f, {V3::UnitX(), 1, 100}, 0.01, 0.001);
  for (std::size_t i : f->inliers) EXPECT_GE(i, 100u);
  o.min_inliers = 101;
  EXPECT_FALSE(ransac_plane(pts, second, o).has_value());
  EXPECT_FALSE(ransac_plane({}, {}, RansacPlaneOptions{}).has_value());
  EXPECT_TRUE(extract_planes({}, RansacPlaneOptions{}).empty());
}

TEST(RansacPlane, FitPlaneMatchesSvdOracle) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    std::vector<V3> pts;
    const int n = 5 + static_cast<int>(seed * 7 % 50);
    for (int i = 0; i < n; ++i)
      pts.push_back(V3(3 * g(rng), 2 * g(rng), 0.3 * g(rng)) + V3(1, 2, 3));
    std::vector<std::size_t> idx;
    for (int i = 0; i < n; i += 1 + static_cast<int>(seed % 2)) idx.push_back(i);
    const PlaneFit f = fit_plane(pts, idx);
    // Oracle: the last right singular vector of the centred points.
    Eigen::MatrixXd A(idx.size(), 3);
    V3 mean = V3::Zero();
    for (std::size_t i : idx) mean += pts[i];
    mean /= static_cast<double>(idx.size());
    for (std::size_t r = 0; r < idx.size(); ++r) A.row(r) = (pts[idx[r]] - mean).transpose();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
    const V3 n_svd = svd.matrixV().col(2);
    EXPECT_NEAR(std::abs(f.normal.dot(n_svd)), 1, 1e-10);
    EXPECT_NEAR(f.normal.dot(mean), f.offset, 1e-12);
    EXPECT_NEAR(f.rms_m, svd.singularValues()[2] / std::sqrt(double(idx.size())), 1e-10);
    EXPECT_EQ(f.inliers, idx);
  }
  EXPECT_THROW(fit_plane({V3::Zero(), V3::UnitX()}, {}), std::invalid_argument);
}

TEST(RansacPlane, InvalidOptionsThrowNamingTheField) {
  const std::vector<V3> pts(10, V3::Zero());
  RansacPlaneOptions o;
  o.threshold_m = 0;
  try {
    extract_planes(pts, o);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("RansacPlaneOptions.threshold_m"), std::string::npos);
  }
  o = RansacPlaneOptions{};
  o.iterations = 0;
  EXPECT_NE(o.validate().find("iterations"), std::string::npos);
  o = RansacPlaneOptions{};
  o.max_planes = 0;
  EXPECT_THROW(ransac_plane(pts, {}, o), std::invalid_argument);
  o = RansacPlaneOptions{};
  o.min_inliers = 2;
  EXPECT_NE(o.validate().find("min_inliers"), std::string::npos);
}

}  // namespace chronoscan::calib
