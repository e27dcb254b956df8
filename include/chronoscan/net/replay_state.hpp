// Replay protection for authenticated native requests that survives a restart.
//
// The server keeps one ReplayWindow per authenticated client id. Held only in memory, a
// restart would forget them, and every request captured before it could be answered
// again after it (and a crash could be provoked to get there). ReplayTable adds a floor
// per client: the highest sequence accepted before the restart, loaded from a state file,
// at or below which everything is a replay.
//
// State file (text, versioned; written with common::write_file_atomically):
//   chronoscan-replay-state 1
//   # client_id highest_sequence   (comments and blank lines are allowed)
//   3735928559 1718000000123456789
// One line per client id, decimal, oldest-used first. Anything else is an error naming
// the line; a file with more entries than the table's limit is an error too.
//
// Residual risk: the server saves the table about once a second while it changes and at
// a clean stop. After a crash (kill -9, power loss) the sequences accepted in the last
// second or so before it are not in the file, and requests captured in that interval can
// be answered once more after the restart. Clients must keep their sequence numbers
// increasing across their own restarts (the sync client starts from the wall clock in ns).
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "chronoscan/net/auth.hpp"

namespace chronoscan::net {

/// One line of a replay state file.
struct ReplayStateEntry {
  std::uint32_t client_id = 0;
  std::uint64_t highest_sequence = 0;
};

/// The text form above, entries in the given order.
std::string format_replay_state(const std::vector<ReplayStateEntry>& entries);

/// Parses the text form. Returns nullopt on any deviation (wrong or missing header, a
/// field that is not a decimal number in range, extra fields, a repeated client id, more
/// than `max_entries` entries) and, when `error` is non-null, says why and on which line
/// ("line 3: ..."). Never throws for bad input.
std::optional<std::vector<ReplayStateEntry>> parse_replay_state(std::string_view text,
                                                                std::size_t max_entries,
                                                                std::string* error);

/// Per-client replay windows with restored floors, at most `max_clients` of them: a new
/// client beyond the limit evicts the least recently accepted one (whose floor is then
/// forgotten; only holders of the key can create entries).
class ReplayTable {
 public:
  /// `max_clients` >= 1 and `window` as for ReplayWindow (std::invalid_argument otherwise).
  explicit ReplayTable(std::size_t max_clients, std::size_t window = 1024);

  /// True when `sequence` is new for `client_id` and above its restored floor (it is then
  /// recorded); false for a replay.
  bool accept(std::uint32_t client_id, std::uint64_t sequence);

  /// Sets the floors from a state file's entries (replacing the table's contents).
  void restore(const std::vector<ReplayStateEntry>& entries);
  /// The highest sequence per client, least recently accepted first.
  std::vector<ReplayStateEntry> entries() const;

  /// Whether anything was accepted since the last clear_dirty().
  bool dirty() const { return dirty_; }
  void clear_dirty() { dirty_ = false; }
  void mark_dirty() { dirty_ = true; }

  std::size_t size() const { return order_.size(); }
  std::uint64_t evicted() const { return evicted_; }

 private:
  struct Entry {
    ReplayWindow window;
    std::optional<std::uint64_t> floor;  // restored highest: everything <= is a replay
    std::list<std::uint32_t>::iterator pos;
  };
  Entry& find_or_add(std::uint32_t client_id);

  std::size_t max_clients_;
  std::size_t window_;
  std::list<std::uint32_t> order_;  // least recently accepted first
  std::unordered_map<std::uint32_t, Entry> by_id_;
  bool dirty_ = false;
  std::uint64_t evicted_ = 0;
};

/// Loads a state file into `table`. A missing file (ENOENT) is a first start: returns
/// false and leaves the table empty. Throws std::runtime_error naming the path (and the
/// line, "replay state /var/lib/x:3: ...") if it cannot be read or is not a valid state
/// file of at most `max_entries` entries.
bool load_replay_state(const std::string& path, std::size_t max_entries, ReplayTable& table);

}  // namespace chronoscan::net
