// Command-line flags generated from a module's parameter table (e.g. depth::param_table()):
// each entry with a flag becomes `add_option(flag, field(options), help)` bound straight into
// the module's Options, its default shown from the field. Which flags were given is then
// passed to the module's apply function (defaults < parameter file < flags).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <string>

namespace chronoscan::cli {

class ParamFlags {
 public:
  /// `table`: entries with section, name, flag (nullptr = none), help and field(Options&).
  template <class Options, class Table>
  void bind(CLI::App* app, Options& options, const Table& table) {
    for (const auto& p : table)
      if (p.flag)
        add(app->add_option(p.flag, p.field(options), p.help)->capture_default_str(), p.section,
            p.name);
  }
  /// Whether the flag of (section, name) was on the command line.
  bool given(const std::string& section, const std::string& name) const;
  /// given() as a callable, for the module's apply function (valid while *this lives).
  std::function<bool(const std::string&, const std::string&)> is_given() const;

 private:
  void add(CLI::Option* option, const std::string& section, const std::string& name);
  std::map<std::string, const CLI::Option*> options_;  ///< "section.name" -> its flag
};

}  // namespace chronoscan::cli
