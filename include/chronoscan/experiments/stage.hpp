// What one stage of an experiment (a `chronoscan demo` stage) hands back to its caller: the
// table to show, its figures for summary.json, and whether it ran. Stages never print; their
// notes go to a common::LogSink the caller passes in.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace chronoscan::experiments {

struct StageReport {
  std::string text;        ///< the stage's report, as the CLI prints it to stdout
  nlohmann::json summary;  ///< the stage's entry in summary.json
  bool ran = true;         ///< false: it could not run (e.g. missing data); `text` says why
};

}  // namespace chronoscan::experiments
