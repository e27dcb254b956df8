// The densification parameters by name, written once: the table below gives each tunable
// parameter its parameter-file key (section.name, e.g. mrf2.sigma_c), its command-line flag
// (--sigma-c) and its help text with units; the CLI generates its flags from it, `depth
// tune` searches its grids over it, and parameter files ({"params": {"mrf2": {...}}}, see
// common/param_file.hpp) are applied through it.
//
// The one rule, for the CLI, tune and the demo alike (apply_params):
//   DensifyParams{} defaults  <  parameter file  <  command-line flags,
// then mrf1 follows mrf2 unless set (follow_mrf2, documented there).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "chronoscan/common/param_file.hpp"
#include "chronoscan/depth/densify.hpp"

namespace chronoscan::depth {

struct ParamInfo {
  const char* section;               ///< parameter-file section: a method ("mrf2", "nrc", ...)
  const char* name;                  ///< key in the section: the field's name ("sigma_c")
  const char* flag;                  ///< command-line flag ("--sigma-c"), or nullptr (file only)
  const char* help;                  ///< what it is, with its unit and the thesis equation
  double& (*field)(DensifyParams&);  ///< the field it sets
  bool in_file;  ///< a parameter-file key (and reported in a run's "params", tunable);
                 ///< false: flag only (solver knobs)
};

/// Every parameter, each once, in the order the CLI lists its flags.
const std::vector<ParamInfo>& param_table();

/// The parameters of one method that parameter files may set ("mrf2" -> its six).
std::vector<const ParamInfo*> method_param_infos(const std::string& method);

/// Sets one parameter-file key; throws std::invalid_argument naming the method and the
/// parameter ("method 'mrf2' has no parameter 'x' (it has ...)") for an unknown one.
void set_param(DensifyParams& p, const std::string& method, const std::string& name, double value);
/// The current value of every parameter-file key of one method (empty for one without).
std::map<std::string, double> method_params(const DensifyParams& p, const std::string& method);

/// The OpenCV peers' names ("cv-guided", "cv-jbf", "cv-fgs", "cv-fbs"), in a fixed order;
/// their sections in a parameter file are passed to the peer unchecked.
const std::vector<std::string>& peer_names();
bool is_peer(const std::string& name);

/// MrfSolver <-> "auto", "cholesky", "cg", "mg-cg", "mg". parse_solver throws
/// std::invalid_argument naming "solver" for another name.
std::string solver_name(MrfSolver s);
MrfSolver parse_solver(const std::string& name);

/// Whether the flag of (section, name) was given on the command line.
using IsGiven = std::function<bool(const std::string& section, const std::string& name)>;

/// The one rule. `p` holds DensifyParams{} with the given flags already written into it (the
/// CLI binds flags straight into its fields; pass `is_flag_given` = {} when there are none).
/// Each entry of `table` (read from `file`, named in errors) is applied unless its flag was
/// given; peer sections (cv-*) are copied into *peers (ignored when peers is nullptr). An
/// unknown method or parameter throws std::invalid_argument naming `file`. Then
/// follow_mrf2(), and p.validate() (throws std::invalid_argument naming the field).
void apply_params(DensifyParams& p, const common::ParamTable& table, const std::string& file,
                  const IsGiven& is_flag_given = {}, common::ParamTable* peers = nullptr);

/// mrf1 follows mrf2 unless set. mrf1 (Diebel and Thrun) shares with mrf2 the colour scale
/// sigma_c, the sensor model (eta, sigma_l), the solver, cg_tolerance and anchor_weight: each
/// of these is copied from mrf2 into mrf1 unless mrf1's own value was set at the same level
/// as mrf2's or a higher one (levels: default < parameter file < flag). So --sigma-c sets
/// both, a file's mrf2.sigma_c sets both unless the file also has mrf1.sigma_c, and
/// --mrf1-sigma-c or a file's mrf1.eta always stays. mrf1's lambda_data and lambda_1st never
/// follow (they have their own defaults, Fig. 5.21). apply_params() calls this.
/// `level(section, name)`: 0 default, 1 parameter file, 2 flag.
void follow_mrf2(
    DensifyParams& p,
    const std::function<int(const std::string& section, const std::string& name)>& level);

}  // namespace chronoscan::depth
