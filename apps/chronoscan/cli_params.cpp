#include "cli_params.hpp"

namespace chronoscan::cli {

void ParamFlags::add(CLI::Option* option, const std::string& section, const std::string& name) {
  options_[section + "." + name] = option;
}

bool ParamFlags::given(const std::string& section, const std::string& name) const {
  const auto it = options_.find(section + "." + name);
  return it != options_.end() && it->second->count() > 0;
}

std::function<bool(const std::string&, const std::string&)> ParamFlags::is_given() const {
  return [this](const std::string& s, const std::string& n) { return given(s, n); };
}

}  // namespace chronoscan::cli
