// CGAL (Debian libcgal-dev 5.5, header-only, Epick kernel, Eigen for the PCA) doing the
// benchmark's steps. File I/O with peer_common.hpp, excluded from the time.
//
//   peer_cgal --step normals --in X.ply --out Y.ply [--k 30] [--threads 2]
//       pca_estimate_normals<Parallel_tag if TBB was found, else Sequential_tag>(k)
//   peer_cgal --step orient --in X_orient_in.ply --out Y.ply [--k 12]
//       mst_orient_normals(k) on the given normals (sequential; CGAL has no parallel or
//       viewpoint variant). It reorders its range; the output is written in input order, and
//       points it leaves unoriented keep their input normal (their count is reported).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/pca_estimate_normals.h>
#include <CGAL/property_map.h>

#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include "peer_common.hpp"

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using Item = std::tuple<Point, Vector, std::size_t>;

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string step = args.str("step"), in = args.str("in"), out = args.str("out");
  int threads = 1;
#ifdef CGAL_LINKED_WITH_TBB
  using Concurrency = CGAL::Parallel_tag;
  threads = static_cast<int>(args.num("threads", 2));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(threads));
#else
  using Concurrency = CGAL::Sequential_tag;
#endif
  const peer::Cloud c = peer::read_ply(in);
  const std::size_t n = c.size();
  std::vector<Item> items(n);
  for (std::size_t i = 0; i < n; ++i) {
    Vector v(0, 0, 0);
    if (c.nrm.size() == 3 * n) v = Vector(c.nrm[3 * i], c.nrm[3 * i + 1], c.nrm[3 * i + 2]);
    items[i] = Item(Point(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]), v, i);
  }
  const auto params = CGAL::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Item>())
                          .normal_map(CGAL::Nth_of_tuple_property_map<1, Item>());
  double s = 0;
  char extra[256];
  if (step == "normals") {
    const unsigned k = static_cast<unsigned>(args.num("k", 30));
    s = peer::time_it([&] { CGAL::pca_estimate_normals<Concurrency>(items, k, params); });
    std::snprintf(extra, sizeof extra, "\"k\":%u", k);
  } else if (step == "orient") {
    if (c.nrm.size() != 3 * n) throw std::runtime_error(in + ": no normals");
    threads = 1;
    const unsigned k = static_cast<unsigned>(args.num("k", 12));
    std::size_t unoriented = 0;
    s = peer::time_it([&] {
      const auto first = CGAL::mst_orient_normals(items, k, params);
      unoriented = static_cast<std::size_t>(items.end() - first);
    });
    std::snprintf(extra, sizeof extra, "\"k\":%u,\"unoriented\":%zu", k, unoriented);
  } else {
    throw std::runtime_error("unknown --step " + step);
  }
  std::vector<double> xyz(3 * n), nrm(3 * n);
  for (const auto& it : items) {
    const std::size_t i = std::get<2>(it);
    for (int d = 0; d < 3; ++d) {
      xyz[3 * i + d] = std::get<0>(it)[d];
      nrm[3 * i + d] = std::get<1>(it)[d];
    }
  }
  peer::write_ply(out, xyz, nrm);
  peer::report("cgal", step, s, threads, n, extra);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "peer_cgal: %s\n", e.what());
  return 1;
}
