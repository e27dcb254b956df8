#include "chronoscan/net/replay_state.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>
#include <unordered_set>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/os_error.hpp"

namespace chronoscan::net {

namespace {

constexpr std::string_view kHeader = "chronoscan-replay-state 1";

/// Decimal digits only, at most `max`.
std::optional<std::uint64_t> parse_decimal(std::string_view s, std::uint64_t max) {
  if (s.empty() || s.size() > 20) return std::nullopt;
  std::uint64_t v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    const auto d = static_cast<std::uint64_t>(c - '0');
    if (v > (max - d) / 10) return std::nullopt;
    v = v * 10 + d;
  }
  return v;
}

/// Splits on runs of blanks (spaces, tabs).
std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

}  // namespace

std::string format_replay_state(const std::vector<ReplayStateEntry>& entries) {
  std::string out(kHeader);
  out += "\n# client_id highest_sequence (oldest-used first)\n";
  for (const auto& e : entries) {
    out += std::to_string(e.client_id);
    out += ' ';
    out += std::to_string(e.highest_sequence);
    out += '\n';
  }
  return out;
}

std::optional<std::vector<ReplayStateEntry>> parse_replay_state(std::string_view text,
                                                                std::size_t max_entries,
                                                                std::string* error) {
  std::vector<ReplayStateEntry> entries;
  std::unordered_set<std::uint32_t> seen;
  std::size_t line_no = 0;
  bool header = false;
  auto fail = [&](const std::string& why) -> std::optional<std::vector<ReplayStateEntry>> {
    if (error) *error = "line " + std::to_string(line_no) + ": " + why;
    return std::nullopt;
  };
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!header) {
      if (line != kHeader) {
        return fail("expected the header '" + std::string(kHeader) + "'");
      }
      header = true;
      continue;
    }
    const auto f = fields(line);
    if (f.empty() || f[0].front() == '#') continue;
    if (f.size() != 2) return fail("expected 'CLIENT_ID HIGHEST_SEQUENCE'");
    const auto id = parse_decimal(f[0], 0xffffffffULL);
    if (!id) return fail("client id must be a decimal number from 0 to 4294967295");
    const auto seq = parse_decimal(f[1], ~std::uint64_t{0});
    if (!seq) return fail("sequence must be a decimal number from 0 to 2^64-1");
    if (!seen.insert(static_cast<std::uint32_t>(*id)).second) {
      return fail("client id " + std::to_string(*id) + " appears twice");
    }
    if (entries.size() >= max_entries) {
      return fail("more than " + std::to_string(max_entries) +
                  " clients (max_tracked_clients); raise the limit or remove the file");
    }
    entries.push_back({static_cast<std::uint32_t>(*id), *seq});
  }
  if (!header) {
    line_no = 1;
    return fail("empty file (expected the header '" + std::string(kHeader) + "')");
  }
  return entries;
}

ReplayTable::ReplayTable(std::size_t max_clients, std::size_t window)
    : max_clients_(max_clients), window_(window) {
  if (max_clients == 0) throw std::invalid_argument("ReplayTable: max_clients must be >= 1");
  (void)ReplayWindow(window);  // validates `window`
}

ReplayTable::Entry& ReplayTable::find_or_add(std::uint32_t client_id) {
  auto it = by_id_.find(client_id);
  if (it != by_id_.end()) {
    order_.splice(order_.end(), order_, it->second.pos);
    return it->second;
  }
  if (order_.size() >= max_clients_) {
    by_id_.erase(order_.front());
    order_.pop_front();
    ++evicted_;
  }
  order_.push_back(client_id);
  Entry& e =
      by_id_.emplace(client_id, Entry{ReplayWindow(window_), std::nullopt, {}}).first->second;
  e.pos = std::prev(order_.end());
  return e;
}

bool ReplayTable::accept(std::uint32_t client_id, std::uint64_t sequence) {
  Entry& e = find_or_add(client_id);
  if (e.floor && sequence <= *e.floor) return false;
  if (!e.window.accept(sequence)) return false;
  dirty_ = true;
  return true;
}

void ReplayTable::restore(const std::vector<ReplayStateEntry>& entries) {
  order_.clear();
  by_id_.clear();
  for (const auto& r : entries) find_or_add(r.client_id).floor = r.highest_sequence;
  dirty_ = false;
}

std::vector<ReplayStateEntry> ReplayTable::entries() const {
  std::vector<ReplayStateEntry> out;
  out.reserve(order_.size());
  for (const std::uint32_t id : order_) {
    const Entry& e = by_id_.at(id);
    std::uint64_t highest = e.floor.value_or(0);
    if (const auto h = e.window.highest()) highest = std::max(highest, *h);
    out.push_back({id, highest});
  }
  return out;
}

bool load_replay_state(const std::string& path, std::size_t max_entries, ReplayTable& table) {
  const std::string where = "replay state " + path;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    if (err == ENOENT) return false;
    throw std::runtime_error(where + ": " + common::os_error(err));
  }
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(where + ": not a regular file");
  // Each line is at most 32 bytes as written; allow comments, but never read without bound.
  const auto limit = static_cast<off_t>(4096 + 64 * std::min<std::size_t>(max_entries, 1u << 26));
  if (st.st_size > limit) {
    throw std::runtime_error(where + ": " + std::to_string(st.st_size) +
                             " bytes, too large for a state file");
  }
  const std::string text = common::read_file(path);
  std::string error;
  const auto entries = parse_replay_state(text, max_entries, &error);
  // "line N: why" -> "path:N: why", the usual compiler-style location.
  if (!entries) throw std::runtime_error("replay state " + path + ":" + error.substr(5));
  table.restore(*entries);
  return true;
}

}  // namespace chronoscan::net
