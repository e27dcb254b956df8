#include "chronoscan/cloud/describe.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "chronoscan/cloud/kdtree.hpp"

namespace chronoscan::cloud {

using nlohmann::json;

CloudDescription describe_cloud(const std::string& name, const PointCloud& cloud,
                                const TriangleMesh* mesh) {
  json j;
  j["file"] = name;
  j["points"] = cloud.size();
  j["normals"] = cloud.has_normals();
  j["colors"] = cloud.has_colors();
  j["viewpoints"] = cloud.has_viewpoints();
  j["times"] = cloud.has_times();
  json extra = json::array();
  for (const auto& e : cloud.extra) extra.push_back({{"name", e.name}, {"type", e.type}});
  j["extra_properties"] = extra;
  const auto box = bounding_box(cloud.points);
  if (!box.empty()) {
    j["bbox_min"] = {box.min.x(), box.min.y(), box.min.z()};
    j["bbox_max"] = {box.max.x(), box.max.y(), box.max.z()};
    j["diagonal"] = box.diagonal();
  }
  if (cloud.size() >= 2) {
    const KdTree tree(cloud.points);
    const auto g = tree.knn_graph(1);
    std::vector<double> d;
    d.reserve(g.size());
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g.count[i]) d.push_back(std::sqrt(g.distances(i)[0]));
    std::sort(d.begin(), d.end());
    if (!d.empty()) {
      j["spacing_median"] = d[d.size() / 2];
      j["spacing_p95"] = d[std::min(d.size() - 1, d.size() * 95 / 100)];
    }
  }
  if (mesh && mesh->triangle_count() > 0) {
    const auto t = mesh_topology(*mesh);
    j["triangles"] = t.triangles;
    j["boundary_edges"] = t.boundary_edges;
    j["non_manifold_edges"] = t.non_manifold_edges;
    j["components"] = t.components;
    j["watertight"] = t.watertight();
  }
  CloudDescription out;
  out.json = j.dump(2);
  std::string attrs;
  if (cloud.has_normals()) attrs += " normals";
  if (cloud.has_colors()) attrs += " colours";
  if (cloud.has_viewpoints()) attrs += " viewpoints";
  if (cloud.has_times()) attrs += " times";
  for (const auto& e : cloud.extra) attrs += " " + e.name + "(" + e.type + ")";
  out.text = fmt::format("{}: {} points{}\n", name, cloud.size(), attrs.empty() ? "" : ";" + attrs);
  if (!box.empty()) {
    out.text += fmt::format(
        "  bbox [{:.6g} {:.6g} {:.6g}] .. [{:.6g} {:.6g} {:.6g}], diagonal {:.6g}\n", box.min.x(),
        box.min.y(), box.min.z(), box.max.x(), box.max.y(), box.max.z(), box.diagonal());
  }
  if (j.contains("spacing_median"))
    out.text += fmt::format("  nearest-neighbour spacing: median {:.6g}, 95 % {:.6g}\n",
                            j["spacing_median"].get<double>(), j["spacing_p95"].get<double>());
  if (j.contains("triangles"))
    out.text += fmt::format(
        "  mesh: {} triangles, {} boundary edges, {} non-manifold edges, {} components{}\n",
        j["triangles"].get<std::size_t>(), j["boundary_edges"].get<std::size_t>(),
        j["non_manifold_edges"].get<std::size_t>(), j["components"].get<std::size_t>(),
        j["watertight"].get<bool>() ? ", watertight" : "");
  return out;
}

}  // namespace chronoscan::cloud
