// Scores a program's output against the ground truth; prints one JSON line.
//
//   score --what normals --out Y.ply --truth X_truth.ply
//       per point (same order): median and 90 % quantile of the unsigned angle between the
//       estimated and the true normal (degrees; a missing/NaN/zero normal counts 90), the
//       fraction agreeing in sign with the truth (n . t > 0) and max(that, 1 - that), the
//       consistency up to one global sign, and consistent_per_surface: the same with one
//       free sign per connected true surface (the truth's "surface" property).
//   score --what mesh --out M.ply (--truth-mesh T.ply | --truth-surface S.ply) [--samples N]
//       chronoscan::cloud::compare_surfaces between N area-uniform samples of M (with face
//       normals) and N samples of the true mesh (or the given true surface samples + normals)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"
#include "peer_common.hpp"

namespace cc = chronoscan::cloud;

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) try {
  const peer::Args args(argc, argv);
  const std::string what = args.str("what"), out = args.str("out");
  if (what == "normals") {
    const auto est = cc::read_point_cloud(out);
    const auto truth = cc::read_point_cloud(args.str("truth"));
    if (est.size() != truth.size() || !est.has_normals() || !truth.has_normals())
      throw std::runtime_error("sizes differ or normals missing");
    std::vector<double> err(est.size());
    std::size_t agree = 0, invalid = 0;
    for (std::size_t i = 0; i < est.size(); ++i) {
      const cc::Vec3 n = est.normals[i];
      const double len = n.norm();
      if (!std::isfinite(len) || len < 1e-12) {
        ++invalid;
        err[i] = 90;
        continue;
      }
      const double c = n.dot(truth.normals[i]) / len;
      agree += c > 0;
      err[i] = std::acos(std::min(1.0, std::fabs(c))) * 180.0 / M_PI;
    }
    const double f = static_cast<double>(agree) / static_cast<double>(est.size());
    // One free sign per connected true surface (extra property "surface" of the truth, else
    // the whole cloud is one surface): sum over surfaces of max(agreeing, disagreeing) / n.
    std::vector<double> surface(est.size(), 0.0);
    for (const auto& e : truth.extra)
      if (e.name == "surface") surface = e.values;
    std::map<int, std::pair<std::size_t, std::size_t>> per;  // surface -> agree, disagree
    for (std::size_t i = 0; i < est.size(); ++i) {
      const bool a = est.normals[i].dot(truth.normals[i]) > 0;
      auto& pr = per[static_cast<int>(surface[i])];
      (a ? pr.first : pr.second)++;
    }
    std::size_t best = 0;
    for (const auto& kv : per) best += std::max(kv.second.first, kv.second.second);
    const double per_surface = static_cast<double>(best) / static_cast<double>(est.size());
    std::printf(
        "{\"what\":\"normals\",\"points\":%zu,\"median_deg\":%.4f,\"p90_deg\":%.4f,"
        "\"invalid\":%zu,\"agree\":%.6f,\"consistent\":%.6f,\"consistent_per_surface\":%.6f,"
        "\"surfaces\":%zu}\n",
        est.size(), quantile(err, 0.5), quantile(err, 0.9), invalid, f, std::max(f, 1 - f),
        per_surface, per.size());
  } else if (what == "mesh") {
    const auto samples = static_cast<std::size_t>(args.num("samples", 300000));
    const auto mesh = cc::read_mesh(out);
    std::vector<cc::Vec3> tp, tn;
    if (args.kv.count("truth-mesh")) {
      tp = cc::sample_surface(cc::read_mesh(args.str("truth-mesh")), samples, 99, &tn);
    } else {
      const auto s = cc::read_point_cloud(args.str("truth-surface"));
      tp = s.points;
      tn = s.normals;
    }
    if (mesh.triangle_count() == 0) {
      std::printf("{\"what\":\"mesh\",\"triangles\":0}\n");
      return 0;
    }
    std::vector<cc::Vec3> mn;
    const auto mp = cc::sample_surface(mesh, samples, 98, &mn);
    const auto c = cc::compare_surfaces(mp, mn, tp, tn, 2);
    std::printf(
        "{\"what\":\"mesh\",\"triangles\":%zu,\"vertices\":%zu,\"chamfer\":%.6g,"
        "\"hausdorff\":%.6g,\"mesh_to_truth_mean\":%.6g,\"truth_to_mesh_mean\":%.6g,"
        "\"mesh_to_truth_p95\":%.6g,\"normal_err_deg\":%.4f,\"normal_err_unsigned_deg\":%.4f}\n",
        mesh.triangle_count(), mesh.vertex_count(), c.chamfer_mean, c.hausdorff, c.a_to_b_mean,
        c.b_to_a_mean, c.a_to_b_p95, c.normal_error_median_deg.value_or(NAN),
        c.normal_error_unsigned_median_deg.value_or(NAN));
  } else {
    throw std::runtime_error("unknown --what " + what);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "score: %s\n", e.what());
  return 1;
}
