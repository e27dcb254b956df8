// The densification methods as eval, tune and the demo run them: the thesis's eight
// (densify()) and the OpenCV ximgproc peers (the separate executable chronoscan-depth-peers,
// bench/peers/depth/, run as a child process on the same inputs), each with named numeric
// parameters (params.hpp) that a parameter file or a grid search sets.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>

#include "chronoscan/common/param_file.hpp"
#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/densify.hpp"
#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

/// The peer executable: `explicit_path` if given (it must be executable, else
/// std::invalid_argument naming it), else chronoscan-depth-peers next to this executable if
/// it is there, else "".
std::string find_peer_executable(const std::string& explicit_path = {});

struct MethodRun {
  Image range;
  double seconds = 0;  ///< the method's own wall time (a peer's: its filtering only)
  std::optional<MrfSummary> solver;
  std::size_t memory_bytes = 0;          ///< MRF: solver's matrix and vectors; peer: its peak RSS
                                         ///< (VmHWM), 0 if unknown
  std::map<std::string, double> params;  ///< the parameters used
};

/// Runs every method on the same inputs. Peers get the image as an 8-bit PNG and the
/// measurements as a sparse PFM, written once per input into a private temporary directory.
class MethodRunner {
 public:
  /// `params`: our methods' (after apply_params); `peer_params`: the cv-* sections of a
  /// parameter file; `peer_exe`: find_peer_executable()'s answer ("" = peers not built).
  MethodRunner(DensifyParams params, common::ParamTable peer_params, std::string peer_exe);
  ~MethodRunner();
  MethodRunner(const MethodRunner&) = delete;
  MethodRunner& operator=(const MethodRunner&) = delete;

  /// Sets the inputs for the following run() calls (kept by reference).
  void set_inputs(const Image& image, const MeasuredNodes& nodes, const PinholeCamera* camera);
  /// Runs `method` ("mrf2", "cv-fgs", ...) with `overrides` (parameter-file keys) on top of
  /// the parameters given at construction. Throws std::invalid_argument for an unknown method
  /// or parameter, std::runtime_error if a peer fails (with its stderr's last line).
  MethodRun run(const std::string& method, const std::map<std::string, double>& overrides = {});

  const DensifyParams& params() const { return params_; }
  const std::string& peer_exe() const { return peer_exe_; }

 private:
  MethodRun run_peer(const std::string& method, const std::map<std::string, double>& overrides);

  DensifyParams params_;
  common::ParamTable peer_params_;
  std::string peer_exe_, dir_;
  const Image* image_ = nullptr;
  const MeasuredNodes* nodes_ = nullptr;
  const PinholeCamera* camera_ = nullptr;
  int inputs_ = 0;  ///< generation of the files in dir_
};

}  // namespace chronoscan::depth
