// Parameter files: the tuned numeric parameters of methods, as JSON
//   {"params": {"mrf2": {"sigma_c": 12, "lambda_2nd": 45}, "cv-fgs": {...}}}
// (or the bare inner object). Each module owns the names in its sections and how they map
// onto its Options (e.g. depth/params.hpp); this file only reads and writes the table.
// The one rule everywhere: Options defaults < parameter file < command-line flags.
#pragma once

#include <map>
#include <string>

namespace chronoscan::common {

/// section ("mrf2", "cv-fgs") -> parameter ("sigma_c") -> value.
using ParamTable = std::map<std::string, std::map<std::string, double>>;

/// Reads a parameter file. Throws std::runtime_error naming the file and the bad entry
/// (not JSON, not an object of objects of finite numbers).
ParamTable read_param_file(const std::string& path);
/// The table as JSON text (the bare object of sections, sorted, indented by 2); callers wrap
/// it as {"params": ...} with their own metadata.
std::string param_file_json(const ParamTable& table);

}  // namespace chronoscan::common
