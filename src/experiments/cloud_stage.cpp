#include "chronoscan/experiments/cloud_stage.hpp"

#include <fmt/core.h>

#include "chronoscan/cloud/evaluation.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/plot/mesh_render.hpp"

namespace chronoscan::experiments {

namespace cc = chronoscan::cloud;
using nlohmann::json;

StageReport run_cloud_stage(const CloudStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log) {
  StageReport report;
  report.text = "\n== Stage 3: surface reconstruction (thesis ch. 2) ==\n";
  cc::TriangleMesh truth;
  try {
    truth = cc::read_mesh(o.mesh);
  } catch (const cc::CloudIoError& e) {
    report.text += fmt::format(
        "skipped: {} (data/fetch.sh downloads it from Debian's libcgal-demo)\n", e.what());
    report.summary = {{"skipped", e.what()}};
    report.ran = false;
    return report;
  }
  report.text += fmt::format(
      "{}: {} vertices, {} triangles; 6 simulated views, noise 0.25 % of the diagonal\n", o.mesh,
      truth.vertex_count(), truth.triangle_count());
  cc::ReconstructionEvalOptions eo;
  eo.noise = {0.0025};
  eo.seed = o.seed;
  const auto rows = cc::evaluate_reconstruction(truth, eo, log);
  report.text += cc::format_eval_table(rows);
  cc::write_mesh_ply(dir.path("cloud_bunny_mesh.ply"), rows[0].mesh);
  plot::RenderOptions ro;
  ro.view_dir = cc::Vec3(-0.2, -0.15, -1);  // the bunny faces +z in its file
  common::write_file_atomically(dir.path("cloud_bunny.png"),
                                plot::render_mesh_png(rows[0].mesh, ro));
  report.summary = {{"mesh", o.mesh}, {"results", json::parse(cc::eval_rows_json(rows))}};
  return report;
}

}  // namespace chronoscan::experiments
