#include "chronoscan/depth/tune.hpp"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

#include "chronoscan/common/text.hpp"
#include "chronoscan/depth/metrics.hpp"
#include "chronoscan/depth/params.hpp"

namespace chronoscan::depth {

std::map<std::string, TuneGrid> default_tune_grids() {
  return {
      {"nrc", {{"sigma_d", {0.1, 0.15, 0.25, 0.35, 0.5}}, {"sigma_c", {0.1, 0.2, 0.4, 0.8}}}},
      {"lic", {{"sigma_c", {0.1, 0.15, 0.2, 0.3, 0.45, 0.7, 1.0, 1.5, 3.0}}}},
      {"mrf1", {{"lambda_1st", {0.003, 0.01, 0.03, 0.1, 0.3}}, {"sigma_c", {5, 10, 22.36, 45}}}},
      {"mrf2",
       {{"lambda_1st", {0, 0.02, 0.075}},
        {"lambda_2nd", {0.15, 0.5, 1.5, 5, 15}},
        {"sigma_c", {5, 10, 22.36}}}},
      {"cv-guided", {{"radius", {4, 8, 16}}, {"eps", {400, 1600, 6400, 25600}}}},
      {"cv-jbf", {{"sigma_color", {3, 5, 10, 20}}, {"sigma_space", {2, 4, 8, 16}}}},
      {"cv-fgs", {{"lambda", {30, 100, 300}}, {"sigma_color", {1, 2, 5, 10}}}},
      {"cv-fbs",
       {{"sigma_spatial", {4, 8, 12}},
        {"sigma_luma", {8, 16, 32}},
        {"sigma_chroma", {2, 4, 8}},
        {"lambda", {0.0001, 0.001}}}},
  };
}

void set_grid_axis(std::map<std::string, TuneGrid>& grids, const std::string& spec) {
  const auto eq = spec.find('='), dot = spec.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq)
    throw std::invalid_argument("grid axis '" + spec + "': expected method.param=v1,v2,...");
  const std::string method = spec.substr(0, dot), name = spec.substr(dot + 1, eq - dot - 1);
  auto values = common::parse_number_list(spec.substr(eq + 1), "--grid");
  auto& g = grids[method];
  for (auto& [k, v] : g)
    if (k == name) {
      v = values;
      return;
    }
  g.emplace_back(name, values);
}

TuneResult tune_method(MethodRunner& runner, const std::string& method, const TuneGrid& grid,
                       const Image& truth, common::LogSink* log) {
  if (!is_peer(method))  // check names before spending time
    for (const auto& [k, _] : grid) {
      DensifyParams probe;
      set_param(probe, method, k, 0);
    }
  std::size_t total = 1;
  for (const auto& [_, v] : grid) total *= v.size();
  TuneResult out;
  out.method = method;
  double best = INFINITY;
  std::map<std::string, double> best_params;
  for (std::size_t i = 0; i < total; ++i) {
    TuneRun run;
    std::size_t k = i;
    for (const auto& [name, values] : grid) {
      run.params[name] = values[k % values.size()];
      k /= values.size();
    }
    std::string desc;
    for (const auto& [n, v] : run.params)
      desc += fmt::format("{}{}={}", desc.empty() ? "" : " ", n, v);
    common::note(log, fmt::format("{} {}/{}: {}", method, i + 1, total,
                                  desc.empty() ? "(no parameters)" : desc));
    MethodRun r;
    try {
      r = runner.run(method, run.params);
    } catch (const std::invalid_argument& e) {  // e.g. a parameter the method refuses
      run.error = e.what();
      out.runs.push_back(std::move(run));
      continue;
    }
    const auto e = range_errors(r.range, truth);
    run.mse = e.mse, run.rmse = e.rmse, run.seconds = r.seconds;
    run.converged = !r.solver || r.solver->converged;
    if (run.converged && e.mse < best) best = e.mse, best_params = r.params;
    out.runs.push_back(std::move(run));
  }
  if (!std::isfinite(best)) throw std::runtime_error(method + ": no parameter setting worked");
  out.best_mse = best;
  for (const auto& [name, _] : grid)
    out.best_params[name] = best_params.count(name) ? best_params[name] : 0;
  return out;
}

}  // namespace chronoscan::depth
