#include "chronoscan/depth/methods.hpp"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/depth/params.hpp"

namespace chronoscan::depth {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Runs the peer with stdout and stderr to `log`; the exit status (or -signal).
int run_child(const std::vector<std::string>& argv, const std::string& log,
              std::chrono::seconds timeout) {
  std::error_code ec;
  fs::remove(log, ec);  // ChildProcess appends
  auto child = common::ChildProcess::start(argv, log);
  if (const auto status = child.wait(timeout)) return *status;
  child.stop(std::chrono::milliseconds(0));
  throw std::runtime_error(argv[0] + ": no result after " + std::to_string(timeout.count()) + " s");
}

}  // namespace

std::string find_peer_executable(const std::string& explicit_path) {
  return common::find_sibling_executable(explicit_path, "chronoscan-depth-peers",
                                         "peer executable");
}

MethodRunner::MethodRunner(DensifyParams params, common::ParamTable peer_params,
                           std::string peer_exe)
    : params_(std::move(params)),
      peer_params_(std::move(peer_params)),
      peer_exe_(std::move(peer_exe)) {}

MethodRunner::~MethodRunner() {
  if (!dir_.empty()) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

void MethodRunner::set_inputs(const Image& image, const MeasuredNodes& nodes,
                              const PinholeCamera* camera) {
  image_ = &image;
  nodes_ = &nodes;
  camera_ = camera;
  ++inputs_;
}

MethodRun MethodRunner::run(const std::string& method,
                            const std::map<std::string, double>& overrides) {
  if (!image_ || !nodes_) throw std::logic_error("MethodRunner::run before set_inputs");
  if (is_peer(method)) return run_peer(method, overrides);
  const auto m = parse_method(method);
  if (!m) throw std::invalid_argument("unknown method '" + method + "'");
  DensifyParams p = params_;
  for (const auto& [k, v] : overrides) set_param(p, method, k, v);
  auto r = densify(*m, *image_, *nodes_, p, camera_);
  MethodRun out;
  out.range = std::move(r.range);
  out.seconds = r.seconds;
  out.solver = r.solver;
  if (r.solver) out.memory_bytes = r.solver->memory_bytes;
  out.params = method_params(p, method);
  return out;
}

MethodRun MethodRunner::run_peer(const std::string& method,
                                 const std::map<std::string, double>& overrides) {
  if (peer_exe_.empty())
    throw std::runtime_error(method +
                             ": the OpenCV peers are not built (chronoscan-depth-peers, needs "
                             "libopencv-contrib-dev)");
  if (dir_.empty()) {
    char tmpl[] = "/tmp/chronoscan-peers-XXXXXX";
    if (!::mkdtemp(tmpl))
      throw std::runtime_error("cannot create a temporary directory for the peers");
    dir_ = tmpl;
  }
  const std::string tag = std::to_string(inputs_);
  const std::string image = dir_ + "/image" + tag + ".png",
                    sparse = dir_ + "/sparse" + tag + ".pfm";
  if (!fs::exists(sparse)) {
    write_png(image, *image_);
    Image s = unknown_range(nodes_->width, nodes_->height);
    for (std::size_t k = 0; k < nodes_->size(); ++k)
      s.data[nodes_->pixel[k]] = static_cast<float>(nodes_->range[k]);
    write_pfm(sparse, s);
  }
  std::map<std::string, double> params;
  if (auto it = peer_params_.find(method); it != peer_params_.end()) params = it->second;
  for (const auto& [k, v] : overrides) params[k] = v;
  const std::string o = dir_ + "/out.pfm", js = dir_ + "/out.json", log = dir_ + "/peer.log";
  fs::remove(o);
  fs::remove(js);
  std::vector<std::string> argv{
      peer_exe_, "--method", method.substr(3), "--image", image, "--sparse", sparse,
      "-o",      o,          "--json",         js};
  for (const auto& [k, v] : params) {
    argv.push_back("--param");
    std::ostringstream s;
    s.precision(17);
    s << k << "=" << v;
    argv.push_back(s.str());
  }
  const int status = run_child(argv, log, std::chrono::seconds(1800));
  if (status != 0)
    throw std::runtime_error(method + " failed (exit " + std::to_string(status) +
                             "): " + common::last_line_of(log));
  MethodRun out;
  out.range = read_pfm(o);
  if (out.range.width != image_->width || out.range.height != image_->height ||
      out.range.channels != 1)
    throw std::runtime_error(method + ": the peer's output has the wrong size");
  try {
    const json j = json::parse(common::read_file(js));
    out.seconds = j.at("seconds").get<double>();
    if (j.contains("params"))
      for (auto& [k, v] : j["params"].items())
        if (v.is_number()) out.params[k] = v.get<double>();
    if (j.contains("peak_rss_bytes") && j["peak_rss_bytes"].is_number())
      out.memory_bytes = j["peak_rss_bytes"].get<std::size_t>();
  } catch (const json::exception& e) {
    throw std::runtime_error(method + ": the peer's JSON: " + e.what());
  }
  return out;
}

}  // namespace chronoscan::depth
