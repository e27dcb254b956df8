#include "chronoscan/net/time_client.hpp"

#include <atomic>
#include <ctime>
#include <memory>
#include <mutex>
#include <vector>

namespace chronoscan::net {

namespace {

constexpr std::int64_t kReattachIntervalNs = 100'000'000;  // 100 ms

std::int64_t raw_now_ns() {
  timespec ts{};
  (void)::clock_gettime(CLOCK_MONOTONIC_RAW, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

// The fast path takes no lock: the current reader is an atomic pointer. Readers are never
// freed before the State (a thread may still be using the previous one after a
// re-attachment), so each daemon restart leaves one small mapping behind until then.
struct TimeClient::State {
  std::string name;
  MappingReaderOptions options;
  std::atomic<const MappingReader*> current{nullptr};
  std::mutex mutex;
  std::vector<std::unique_ptr<const MappingReader>> readers;  // guarded by mutex
  ClockEmulation emulation;                                   // last seen; guarded by mutex
  std::int64_t next_reattach_raw_ns = 0;                      // guarded by mutex

  void attach(MappingReader&& reader) {  // with mutex held
    readers.push_back(std::make_unique<const MappingReader>(std::move(reader)));
    current.store(readers.back().get(), std::memory_order_release);
    if (auto s = readers.back()->read()) emulation = s->local_clock;
  }

  ClockEmulation last_emulation() {
    std::lock_guard<std::mutex> lock(mutex);
    return emulation;
  }

  std::optional<MappingSnapshot> read() {
    const MappingReader* r = current.load(std::memory_order_acquire);
    std::optional<MappingSnapshot> s = r->read();
    if (s || !r->closed()) return s;
    // The daemon has closed the object: attach to a successor, if there is one yet.
    std::lock_guard<std::mutex> lock(mutex);
    const MappingReader* now_current = current.load(std::memory_order_relaxed);
    if (now_current != r) return now_current->read();  // another thread re-attached
    const std::int64_t now = raw_now_ns();
    if (now < next_reattach_raw_ns) return std::nullopt;
    next_reattach_raw_ns = now + kReattachIntervalNs;
    auto fresh = MappingReader::open(name, nullptr, options);
    if (!fresh || fresh->closed()) return std::nullopt;
    attach(std::move(*fresh));
    return current.load(std::memory_order_relaxed)->read();
  }
};

std::optional<TimeClient> TimeClient::open(const std::string& path, std::string* error) {
  return open(path, error, MappingReaderOptions{});
}

std::optional<TimeClient> TimeClient::open(const std::string& path, std::string* error,
                                           const MappingReaderOptions& options) {
  auto reader = MappingReader::open(path, error, options);
  if (!reader) return std::nullopt;
  auto state = std::make_shared<State>();
  state->name = path;
  state->options = options;
  {
    std::lock_guard<std::mutex> lock(state->mutex);
    state->attach(std::move(*reader));
  }
  return TimeClient(std::move(state));
}

const std::string& TimeClient::name() const { return state_->name; }

std::optional<MappingSnapshot> TimeClient::snapshot() const { return state_->read(); }

namespace {

sync::ClientTime local_at(const ClockEmulation& e, std::int64_t raw) {
  // Snapshots are validated when read, so LocalClock accepts e; the published emulation
  // carries the daemon's start reading.
  if (!e.enabled) return sync::ClientTime::from_ns(raw);
  return LocalClock(e).from_raw(raw);
}

sync::ClientTime local_now(const ClockEmulation& e) { return local_at(e, raw_now_ns()); }

/// The status an application sees now (the daemon's local clock and the raw clock read
/// at one instant).
sync::SyncStatus status_now(const MappingSnapshot& s) {
  const std::int64_t raw = raw_now_ns();
  return effective_status(s, local_at(s.local_clock, raw).ns(), raw);
}

Stamped<sync::ServerTime> convert(const std::optional<MappingSnapshot>& s, sync::ClientTime local) {
  if (!s || !s->valid) return {};
  const sync::ServerTime server = s->model.to_server(local);
  return {server, s->bound.at(server), status_now(*s), true};
}

}  // namespace

Stamped<sync::ServerTime> TimeClient::to_server_time(sync::ClientTime local) const {
  return convert(state_->read(), local);
}

Stamped<sync::ClientTime> TimeClient::to_local_time(sync::ServerTime server) const {
  const auto s = state_->read();
  if (!s || !s->valid) return {};
  return {s->model.to_client(server), s->bound.at(server), status_now(*s), true};
}

Stamped<sync::ServerTime> TimeClient::now_server() const {
  const auto s = state_->read();
  const sync::ClientTime local = local_now(s ? s->local_clock : state_->last_emulation());
  return convert(s, local);
}

sync::ClientTime TimeClient::now_local() const {
  const auto s = state_->read();
  return local_now(s ? s->local_clock : state_->last_emulation());
}

}  // namespace chronoscan::net
