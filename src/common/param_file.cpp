#include "chronoscan/common/param_file.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace chronoscan::common {

using nlohmann::json;

ParamTable read_param_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  json j;
  try {
    j = json::parse(text.str());
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": not JSON: " + e.what());
  }
  if (j.is_object() && j.contains("params")) j = j["params"];
  if (!j.is_object()) throw std::runtime_error(path + ": expected an object of methods");
  ParamTable t;
  for (auto& [section, params] : j.items()) {
    if (!params.is_object())
      throw std::runtime_error(path + ": \"" + section + "\" must be an object");
    for (auto& [name, v] : params.items()) {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw std::runtime_error(path + ": " + section + "." + name + " must be a finite number");
      t[section][name] = v.get<double>();
    }
  }
  return t;
}

std::string param_file_json(const ParamTable& t) {
  json j = json::object();
  for (const auto& [section, ps] : t)
    for (const auto& [name, v] : ps) j[section][name] = v;
  return j.dump(2);
}

}  // namespace chronoscan::common
