#include "chronoscan/cloud/kdtree.hpp"

#include <algorithm>
#include <limits>
#include <nanoflann.hpp>
#include <stdexcept>

#include "chronoscan/cloud/parallel.hpp"

namespace chronoscan::cloud {

namespace {

struct Adaptor {
  const std::vector<Vec3>* pts;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*pts)[i][static_cast<int>(d)];
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                  Adaptor, 3, std::uint32_t>;

// Spreads the low 21 bits of v so that two zero bits follow each.
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

// Point indices in Morton (Z-curve) order: consecutive queries then touch the same tree
// nodes and neighbours, which matters more than anything else for speed on large clouds
// given in arbitrary order.
std::vector<std::uint32_t> morton_order(const std::vector<Vec3>& pts) {
  const BoundingBox box = bounding_box(pts);
  const Vec3 ext = (box.max - box.min).cwiseMax(1e-300);
  const double cells = 2097151.0;  // 2^21 - 1
  std::vector<std::uint64_t> key(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Vec3 q = ((pts[i] - box.min).cwiseQuotient(ext) * cells).cwiseMax(0.0).cwiseMin(cells);
    if (!q.allFinite()) q.setZero();
    key[i] = spread3(static_cast<std::uint64_t>(q.x())) |
             spread3(static_cast<std::uint64_t>(q.y())) << 1 |
             spread3(static_cast<std::uint64_t>(q.z())) << 2;
  }
  std::vector<std::uint32_t> order(pts.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return key[a] < key[b] || (key[a] == key[b] && a < b);
  });
  return order;
}

struct KdTree::Impl {
  Adaptor adaptor;
  Index index;
  Impl(const std::vector<Vec3>& p, std::size_t leaf)
      : adaptor{&p}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf)) {
    index.buildIndex();
  }
};

KdTree::KdTree(const std::vector<Vec3>& points, std::size_t leaf_size) {
  if (points.size() >= std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("KdTree: more than 2^32 - 1 points");
  if (leaf_size == 0) throw std::invalid_argument("KdTree: leaf size must be >= 1");
  impl_ = std::make_unique<Impl>(points, leaf_size);
}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return impl_->adaptor.pts->size(); }
const std::vector<Vec3>& KdTree::points() const { return *impl_->adaptor.pts; }

std::size_t KdTree::knn(const Vec3& q, std::size_t k, std::uint32_t* indices,
                        double* sq_dists) const {
  k = std::min(k, size());
  if (k == 0) return 0;
  nanoflann::KNNResultSet<double, std::uint32_t, std::size_t> rs(k);
  rs.init(indices, sq_dists);
  impl_->index.findNeighbors(rs, q.data(), nanoflann::SearchParams());
  const std::size_t n = rs.size();
  // nanoflann keeps them sorted by distance; break exact ties by index for determinism.
  for (std::size_t i = 1; i < n; ++i) {
    for (std::size_t j = i; j > 0 && sq_dists[j] == sq_dists[j - 1] && indices[j] < indices[j - 1];
         --j) {
      std::swap(indices[j], indices[j - 1]);
    }
  }
  return n;
}

void KdTree::knn(const Vec3& q, std::size_t k, std::vector<std::uint32_t>* indices,
                 std::vector<double>* sq_dists) const {
  indices->resize(std::min(k, size()));
  sq_dists->resize(indices->size());
  const std::size_t n = knn(q, k, indices->data(), sq_dists->data());
  indices->resize(n);
  sq_dists->resize(n);
}

std::uint32_t KdTree::nearest(const Vec3& q, double* sq_dist) const {
  if (size() == 0) throw std::invalid_argument("KdTree::nearest on an empty tree");
  std::uint32_t i = 0;
  double d = 0;
  knn(q, 1, &i, &d);
  if (sq_dist) *sq_dist = d;
  return i;
}

std::size_t KdTree::radius(const Vec3& q, double r,
                           std::vector<std::pair<std::uint32_t, double>>* out) const {
  out->clear();
  if (!(r >= 0) || size() == 0) return 0;
  nanoflann::SearchParams params;
  params.sorted = true;
  // nanoflann's radius test is strict (<); nudge so that distance == radius is included.
  const double r2 = std::nextafter(r * r, std::numeric_limits<double>::infinity());
  return impl_->index.radiusSearch(q.data(), r2, *out, params);
}

NeighbourGraph KdTree::knn_graph(std::size_t k, unsigned threads) const {
  NeighbourGraph g;
  const std::size_t n = size();
  g.k = k;
  g.indices.assign(n * k, 0);
  g.sq_dists.assign(n * k, 0.0f);
  g.count.assign(n, 0);
  if (k == 0 || n == 0) return g;
  const auto& pts = points();
  // Queries in Morton order: consecutive ones touch the same tree nodes (the same result,
  // several times faster on clouds stored in arbitrary order).
  const std::vector<std::uint32_t> order = morton_order(pts);
  parallel_for(
      n,
      [&](std::size_t b, std::size_t e) {
        std::vector<std::uint32_t> idx(k + 1);
        std::vector<double> d2(k + 1);
        for (std::size_t r = b; r < e; ++r) {
          const std::size_t i = order[r];
          const std::size_t m = knn(pts[i], k + 1, idx.data(), d2.data());
          std::size_t c = 0;
          for (std::size_t j = 0; j < m && c < k; ++j) {
            if (idx[j] == i) continue;
            g.indices[i * k + c] = idx[j];
            g.sq_dists[i * k + c] = static_cast<float>(d2[j]);
            ++c;
          }
          g.count[i] = static_cast<std::uint32_t>(c);
        }
      },
      threads, 512);
  return g;
}

}  // namespace chronoscan::cloud
