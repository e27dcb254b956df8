// How libraries report on long work without printing: a sink the caller passes in. The CLI
// implements it on stderr (notes as "chronoscan: ...", progress at most once a second);
// tests and bindings pass nullptr or collect the lines.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::common {

class LogSink {
 public:
  virtual ~LogSink() = default;
  /// One line of information ("depth stage: nr", "3 rows skipped").
  virtual void note(std::string_view line) = 0;
  /// `done` of `total` units of `what`; called often, the sink rate-limits.
  virtual void progress(std::string_view what, std::size_t done, std::size_t total) {
    (void)what, (void)done, (void)total;
  }
};

/// Null-safe forms for library code: a nullptr sink drops everything.
inline void note(LogSink* log, std::string_view line) {
  if (log) log->note(line);
}
inline void progress(LogSink* log, std::string_view what, std::size_t done, std::size_t total) {
  if (log) log->progress(what, done, total);
}

/// Collects notes in memory (tests, reports that carry their notes).
class CollectingLog : public LogSink {
 public:
  void note(std::string_view line) override { lines.emplace_back(line); }
  std::vector<std::string> lines;
};

}  // namespace chronoscan::common
