#include "chronoscan/experiments/depth_stage.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/depth/methods.hpp"
#include "chronoscan/depth/metrics.hpp"
#include "chronoscan/depth/middlebury.hpp"
#include "chronoscan/depth/params.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::experiments {

using nlohmann::json;

namespace {

// A dark-to-bright ramp (black, purple, red, orange, pale yellow) for t in [0, 1].
std::array<float, 3> ramp(double t) {
  static const std::array<std::array<float, 3>, 5> k{
      {{0, 0, 4}, {87, 16, 110}, {188, 55, 84}, {249, 142, 9}, {252, 255, 164}}};
  t = std::clamp(t, 0.0, 1.0) * (k.size() - 1);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(t), k.size() - 2);
  const double f = t - i;
  std::array<float, 3> c{};
  for (int j = 0; j < 3; ++j) c[j] = static_cast<float>(k[i][j] + f * (k[i + 1][j] - k[i][j]));
  return c;
}

constexpr std::array<float, 3> kUnknown{70, 90, 120};  // no ground truth: slate blue

// Panels side by side with a 4-pixel white gap; each panel is RGB, all the same size.
depth::Image side_by_side(const std::vector<depth::Image>& panels) {
  const int gap = 4, w = panels[0].width, h = panels[0].height;
  const int n = static_cast<int>(panels.size());
  depth::Image out(n * w + (n - 1) * gap, h, 3);
  std::fill(out.data.begin(), out.data.end(), 255.0f);
  for (int p = 0; p < n; ++p)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c)
          out.at(p * (w + gap) + x, y, c) =
              panels[p].channels == 3 ? panels[p].at(x, y, c) : panels[p].at(x, y, 0);
  return out;
}

// |estimate - truth| on the ramp, full scale `max_error` metres.
depth::Image error_panel(const depth::Image& est, const depth::Image& truth, double max_error) {
  depth::Image p(truth.width, truth.height, 3);
  for (int y = 0; y < truth.height; ++y)
    for (int x = 0; x < truth.width; ++x) {
      const auto c = depth::known_range(truth.at(x, y))
                         ? ramp(std::fabs(est.at(x, y) - truth.at(x, y)) / max_error)
                         : kUnknown;
      for (int k = 0; k < 3; ++k) p.at(x, y, k) = c[k];
    }
  return p;
}

// Range on the ramp between lo and hi metres (near = bright), unknown in slate blue.
depth::Image range_panel(const depth::Image& r, double lo, double hi) {
  depth::Image p(r.width, r.height, 3);
  for (int y = 0; y < r.height; ++y)
    for (int x = 0; x < r.width; ++x) {
      const auto c =
          depth::known_range(r.at(x, y)) ? ramp((hi - r.at(x, y)) / (hi - lo)) : kUnknown;
      for (int k = 0; k < 3; ++k) p.at(x, y, k) = c[k];
    }
  return p;
}

struct Best {
  depth::Image mrf2, best;
  std::string best_name;
  double best_rmse = INFINITY;
};

// Runs every method, appending the table's rows to `text` and `rows`.
Best run_methods(depth::MethodRunner& runner, const std::vector<std::string>& methods, bool peers,
                 const depth::Image& truth, std::string& text, json& rows, common::LogSink* log) {
  Best b;
  for (const auto& m : methods) {
    common::note(log, "depth stage: " + m);
    depth::MethodRun r;
    try {
      r = runner.run(m);
    } catch (const std::runtime_error& e) {
      text += fmt::format("{:>9} failed: {}\n", m, e.what());
      rows.push_back({{"method", m}, {"error", e.what()}});
      continue;
    }
    const auto e = depth::range_errors(r.range, truth);
    text += fmt::format("{:>9} {:>9.4f} {:>10.4f} {:>10.5f} {:>8.2f}\n", m, e.rmse, e.median_abs,
                        e.variance, r.seconds);
    rows.push_back({{"method", m},
                    {"rmse", e.rmse},
                    {"mse", e.mse},
                    {"median_abs", e.median_abs},
                    {"variance", e.variance},
                    {"seconds", r.seconds},
                    {"memory_bytes", r.memory_bytes}});
    if (m == "mrf2") {
      b.mrf2 = std::move(r.range);
    } else if ((peers ? depth::is_peer(m) : true) && e.rmse < b.best_rmse) {
      b.best_rmse = e.rmse;
      b.best_name = m;
      b.best = std::move(r.range);
    }
  }
  return b;
}

}  // namespace

StageReport run_depth_stage(const DepthStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log) {
  StageReport rep;
  std::string& text = rep.text;
  text = "\n== Stage 4: dense range from sparse laser and an image (thesis ch. 5) ==\n";
  depth::MiddleburyOptions mo;
  mo.image = o.image;
  mo.disparity = o.disparity;
  depth::MiddleburyScene scene;
  try {
    scene = depth::load_middlebury(mo);
  } catch (const std::exception& e) {
    text += fmt::format(
        "skipped: {} (data/fetch.sh downloads Motorcycle from Debian's python3-skimage)\n",
        e.what());
    rep.summary = {{"skipped", e.what()}};
    rep.ran = false;
    return rep;
  }
  depth::DensifyParams params;
  common::ParamTable table, peer_params;
  std::string params_used = "the thesis's Fig. 5.21 values";
  if (!o.params.empty() && std::filesystem::exists(o.params)) {
    table = common::read_param_file(o.params);
    params_used = o.params + " (tuned on another image, frozen)";
  }
  depth::apply_params(params, table, o.params, {}, &peer_params);  // as the CLI does
  const auto nodes = depth::sample_measurements(scene.range, o.density, o.seed);
  text += fmt::format(
      "Middlebury 2014 Motorcycle {}x{}, {} pixels with ground truth; {} laser-like samples "
      "({} per pixel, seed {}); parameters: {}\n",
      scene.image.width, scene.image.height, scene.known, nodes.size(), o.density, o.seed,
      params_used);
  depth::MethodRunner runner(params, peer_params, depth::find_peer_executable(o.peers));
  runner.set_inputs(scene.image, nodes, nullptr);
  std::vector<std::string> methods;
  for (auto m : depth::all_methods()) methods.push_back(depth::method_name(m));
  const bool peers = !runner.peer_exe().empty();
  if (peers)
    for (const auto& n : depth::peer_names()) methods.push_back(n);
  else
    text +=
        "(the OpenCV peers are not built: libopencv-contrib-dev; compared with the "
        "thesis's baselines only)\n";
  text += fmt::format("{:>9} {:>9} {:>10} {:>10} {:>8}\n", "method", "rmse m", "median m", "var m2",
                      "seconds");
  json rows = json::array();
  const Best b = run_methods(runner, methods, peers, scene.range, text, rows, log);
  if (b.mrf2.empty() || b.best.empty()) {
    rep.summary = {{"results", rows}, {"skipped", "mrf2 or every peer failed"}};
    rep.ran = false;
    return rep;
  }
  double lo = INFINITY, hi = -INFINITY;
  for (float v : scene.range.data)
    if (depth::known_range(v)) lo = std::min<double>(lo, v), hi = std::max<double>(hi, v);
  const double full_scale = 0.25;  // metres of error at the ramp's top
  depth::write_png(dir.path("depth_errors.png"),
                   side_by_side({scene.image, error_panel(b.mrf2, scene.range, full_scale),
                                 error_panel(b.best, scene.range, full_scale)}));
  depth::write_png(dir.path("depth_ranges.png"),
                   side_by_side({range_panel(scene.range, lo, hi), range_panel(b.mrf2, lo, hi),
                                 range_panel(b.best, lo, hi)}));
  depth::write_pfm(dir.path("depth_mrf2.pfm"), b.mrf2);
  text += fmt::format(
      "depth_errors.png: image | mrf2 |error| | {} |error| (black 0 to pale yellow >= {} m; "
      "slate blue: no ground truth)\n",
      b.best_name, full_scale);
  rep.summary = {{"data", "Middlebury 2014 Motorcycle (python3-skimage)"},
                 {"density", o.density},
                 {"seed", o.seed},
                 {"measured_pixels", nodes.size()},
                 {"params", params_used},
                 {"best_peer", b.best_name},
                 {"results", rows}};
  return rep;
}

}  // namespace chronoscan::experiments
