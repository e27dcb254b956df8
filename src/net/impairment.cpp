#include "chronoscan/net/impairment.hpp"

#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <sys/epoll.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <list>
#include <mutex>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

#include "chronoscan/common/os_error.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {

namespace {

using common::os_error;

constexpr std::int64_t kMaxWaitNs = 50'000'000;    // stop flag granularity
constexpr std::int64_t kMaxAgeNs = 1'000'000'000;  // cap on a datagram's buffered age
constexpr double kMaxExcessS = 3600;               // cap on one Weibull draw
constexpr std::size_t kMaxDatagram = 65536;        // larger ones are truncated and dropped
constexpr int kReceiveBatch = 32;                  // per socket per loop iteration
constexpr int kEpollBatch = 64;
constexpr int kListenReceiveBuffer = 4 << 20;
constexpr std::uint64_t kDownSeedXor = 0x5851f42d4c957f2dULL;

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
std::int64_t monotonic_ns() { return clock_ns(CLOCK_MONOTONIC); }

std::int64_t seconds_to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

std::string check_probability(double p, const char* name) {
  if (!std::isfinite(p) || p < 0 || p > 1) return std::string(name) + " must be in [0, 1]";
  return {};
}

std::string check_seconds(double s, const char* name, double max) {
  if (!std::isfinite(s) || s < 0 || s > max) {
    char text[96];
    std::snprintf(text, sizeof text, "%s must be in [0, %g] s", name, max);
    return text;
  }
  return {};
}

std::string check_direction(const DirectionImpairment& d, const char* name) {
  if (auto m = check_seconds(d.min_delay_s, "min_delay_s", 3600); !m.empty()) {
    return std::string(name) + "." + m;
  }
  sync::WeibullParams w = d.excess;
  w.location = 0;
  if (auto m = w.validate(); !m.empty()) return std::string(name) + ".excess: " + m;
  return {};
}

/// Lowers the calling thread's timer slack for precise ppoll wake-ups; restores it after.
class TimerSlackGuard {
 public:
  TimerSlackGuard() : previous_(::prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)) {
    if (previous_ > 0) (void)::prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
  }
  ~TimerSlackGuard() {
    if (previous_ > 0)
      (void)::prctl(PR_SET_TIMERSLACK, static_cast<unsigned long>(previous_), 0, 0, 0);
  }
  TimerSlackGuard(const TimerSlackGuard&) = delete;
  TimerSlackGuard& operator=(const TimerSlackGuard&) = delete;

 private:
  int previous_;
};

/// Switches the calling thread to SCHED_FIFO at `priority` (if > 0 and permitted) and
/// restores its previous policy afterwards.
class RealtimeGuard {
 public:
  explicit RealtimeGuard(int priority) {
    if (priority <= 0) return;
    if (::pthread_getschedparam(::pthread_self(), &old_policy_, &old_param_) != 0) return;
    sched_param p{};
    p.sched_priority = priority;
    active_ = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &p) == 0;
  }
  ~RealtimeGuard() {
    if (active_) (void)::pthread_setschedparam(::pthread_self(), old_policy_, &old_param_);
  }
  RealtimeGuard(const RealtimeGuard&) = delete;
  RealtimeGuard& operator=(const RealtimeGuard&) = delete;
  bool active() const { return active_; }

 private:
  int old_policy_ = SCHED_OTHER;
  sched_param old_param_{};
  bool active_ = false;
};

class RunningGuard {
 public:
  explicit RunningGuard(std::atomic<bool>& flag) : flag_(flag) {
    if (flag_.exchange(true)) throw std::logic_error("ImpairmentProxy::run: already running");
  }
  ~RunningGuard() { flag_ = false; }
  RunningGuard(const RunningGuard&) = delete;
  RunningGuard& operator=(const RunningGuard&) = delete;

 private:
  std::atomic<bool>& flag_;
};

bool is_unspecified(const Endpoint& e) {
  if (e.family() == AF_INET) {
    return reinterpret_cast<const sockaddr_in*>(&e.addr)->sin_addr.s_addr == htonl(INADDR_ANY);
  }
  if (e.family() == AF_INET6) {
    return IN6_IS_ADDR_UNSPECIFIED(&reinterpret_cast<const sockaddr_in6*>(&e.addr)->sin6_addr);
  }
  return true;
}

}  // namespace

std::string ImpairmentOptions::validate() const {
  if (auto m = check_direction(up, "up"); !m.empty()) return m;
  if (auto m = check_direction(down, "down"); !m.empty()) return m;
  if (auto m = check_probability(loss, "loss"); !m.empty()) return m;
  if (auto m = check_probability(duplicate, "duplicate"); !m.empty()) return m;
  if (auto m = check_probability(reorder, "reorder"); !m.empty()) return m;
  if (auto m = check_seconds(reorder_extra_s, "reorder_extra_s", 3600); !m.empty()) return m;
  if (auto m = check_seconds(spin_s, "spin_s", 0.01); !m.empty()) return m;
  if (realtime_priority < 0 || realtime_priority > 99) {
    return "realtime_priority must be in [0, 99] (0: normal scheduling)";
  }
  if (max_clients == 0) return "max_clients must be at least 1";
  if (max_queue_packets == 0) return "max_queue_packets must be at least 1";
  if (max_queue_bytes < kMaxDatagram) return "max_queue_bytes must be at least 65536";
  return {};
}

std::uint64_t ImpairmentStats::late_count() const {
  std::uint64_t n = 0;
  for (auto c : late_histogram) n += c;
  return n;
}

std::int64_t ImpairmentStats::late_quantile_bound_ns(double q) const {
  const std::uint64_t n = late_count();
  if (n == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  // The smallest bucket whose cumulative count reaches ceil(q n) (at least one sample).
  const auto rank =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n))));
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < late_histogram.size(); ++i) {
    cumulative += late_histogram[i];
    if (cumulative >= rank) {
      if (i < kLateEdgesNs.size()) {
        return std::min<std::int64_t>(kLateEdgesNs[i], static_cast<std::int64_t>(late_max_ns));
      }
      break;
    }
  }
  return static_cast<std::int64_t>(late_max_ns);
}

struct ImpairmentProxy::Impl {
  struct Scheduled {
    std::int64_t due_ns = 0;
    std::uint64_t order = 0;  // FIFO among equal due times
    bool up = true;
    Endpoint client;
    std::vector<std::uint8_t> data;
  };
  /// Heap comparator: the earliest due time on top.
  struct Later {
    bool operator()(const Scheduled& a, const Scheduled& b) const {
      return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.order > b.order;
    }
  };
  struct Client {
    UdpSocket upstream;
    std::uint64_t id = 0;
    std::list<Endpoint>::iterator lru;
  };

  Impl(const Endpoint& listen, const Endpoint& to, const ImpairmentOptions& o)
      : options(o), forward(to), up_rng(o.seed), down_rng(o.seed ^ kDownSeedXor) {
    if (auto m = o.validate(); !m.empty()) throw std::invalid_argument("ImpairmentOptions: " + m);
    if (forward.family() != AF_INET && forward.family() != AF_INET6) {
      throw std::invalid_argument("ImpairmentProxy: forward endpoint is empty");
    }
    if (forward.port() == 0 || is_unspecified(forward)) {
      throw std::invalid_argument("ImpairmentProxy: forward endpoint " + forward.to_string() +
                                  " needs a specific address and a non-zero port");
    }
    up_excess = o.up.excess;
    up_excess.location = 0;
    down_excess = o.down.excess;
    down_excess.location = 0;
    listen_socket = UdpSocket::bind(listen);
    listen_socket.set_nonblocking(true);
    listen_socket.set_receive_buffer(kListenReceiveBuffer);
    listen_socket.enable_kernel_timestamps();
    listen_endpoint = listen_socket.local_endpoint();
    if (listen_endpoint == forward) {
      throw std::invalid_argument("ImpairmentProxy: forward endpoint " + forward.to_string() +
                                  " is the proxy's own listening address");
    }
    epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
    if (epoll_fd < 0) {
      throw std::runtime_error("epoll_create1 for the proxy on " + listen_endpoint.to_string() +
                               ": " + os_error(errno));
    }
    buffer.resize(kMaxDatagram);
  }

  ~Impl() {
    clients.clear();
    if (epoll_fd >= 0) (void)::close(epoll_fd);
  }

  // ---- clients ----------------------------------------------------------------------

  void evict_oldest() {
    const Endpoint victim = lru.back();
    const auto it = clients.find(victim);
    (void)::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, it->second.upstream.fd(), nullptr);
    by_id.erase(it->second.id);
    clients.erase(it);
    lru.pop_back();
    ++stats.clients_evicted;
  }

  /// Opens an upstream socket registered with epoll; throws std::runtime_error.
  UdpSocket open_upstream(std::uint64_t id) {
    UdpSocket s = UdpSocket::unbound(forward.family());
    s.bind_any();
    s.set_nonblocking(true);
    s.enable_kernel_timestamps();
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = id;
    if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, s.fd(), &ev) != 0) {
      throw std::runtime_error("epoll_ctl(ADD) for an upstream socket to " + forward.to_string() +
                               ": " + os_error(errno));
    }
    return s;
  }

  /// The client's upstream socket, created (and the LRU bound applied) if needed; marks
  /// it most recently used. nullptr if no socket can be opened (e.g. out of descriptors
  /// even after closing the least recently used one).
  Client* client_for(const Endpoint& who) {
    if (auto it = clients.find(who); it != clients.end()) {
      lru.splice(lru.begin(), lru, it->second.lru);
      return &it->second;
    }
    while (clients.size() >= options.max_clients) evict_oldest();
    const std::uint64_t id = next_client_id++;
    UdpSocket s;
    for (int attempt = 0; attempt < 2 && !s; ++attempt) {
      try {
        s = open_upstream(id);
      } catch (const std::runtime_error& e) {
        last_error_note(e.what());
        if (clients.empty()) break;
        evict_oldest();
      }
    }
    if (!s) return nullptr;
    lru.push_front(who);
    Client c;
    c.upstream = std::move(s);
    c.id = id;
    c.lru = lru.begin();
    by_id.emplace(id, who);
    return &clients.emplace(who, std::move(c)).first->second;
  }

  void last_error_note(const std::string& message) { stats.last_send_error = message; }

  // ---- scheduling -------------------------------------------------------------------

  /// CLOCK_MONOTONIC at which the datagram arrived, from its kernel receive timestamp
  /// (CLOCK_REALTIME) and its age now; "now" if there is no timestamp.
  static std::int64_t arrival_ns(const Datagram& d) {
    const std::int64_t now = monotonic_ns();
    if (!d.kernel_timestamp) return now;
    const std::int64_t age =
        std::clamp<std::int64_t>(clock_ns(CLOCK_REALTIME) - d.kernel_realtime_ns, 0, kMaxAgeNs);
    return now - age;
  }

  void enqueue(std::int64_t due, bool up, const Endpoint& client, const std::uint8_t* data,
               std::size_t size) {
    if (heap.size() >= options.max_queue_packets || queued_bytes + size > options.max_queue_bytes) {
      ++stats.dropped_queue;
      return;
    }
    Scheduled s;
    s.due_ns = due;
    s.order = next_order++;
    s.up = up;
    s.client = client;
    s.data.assign(data, data + size);
    queued_bytes += size;
    heap.push_back(std::move(s));
    std::push_heap(heap.begin(), heap.end(), Later{});
  }

  /// Applies the impairment model to one received datagram.
  void schedule(bool up, const Endpoint& client, const std::uint8_t* data, std::size_t size,
                std::int64_t arrival) {
    sync::Rng& rng = up ? up_rng : down_rng;
    const DirectionImpairment& dir = up ? options.up : options.down;
    const sync::WeibullParams& excess = up ? up_excess : down_excess;
    // Always five uniforms per datagram (see the header), whatever is decided.
    const double u_loss = rng.uniform();
    const double u_duplicate = rng.uniform();
    const double u_reorder = rng.uniform();
    const double e1 = std::min(rng.weibull(excess), kMaxExcessS);
    const double e2 = std::min(rng.weibull(excess), kMaxExcessS);
    if (u_loss < options.loss) {
      ++stats.dropped_loss;
      return;
    }
    const bool duplicate = u_duplicate < options.duplicate;
    const bool reorder = u_reorder < options.reorder;
    if (duplicate) ++stats.duplicated;
    if (reorder) ++stats.reordered;
    const double base = dir.min_delay_s + (reorder ? options.reorder_extra_s : 0.0);
    enqueue(arrival + seconds_to_ns(base + e1), up, client, data, size);
    if (duplicate) enqueue(arrival + seconds_to_ns(base + e2), up, client, data, size);
  }

  void record_lateness(std::int64_t late) {
    const auto l = static_cast<std::uint64_t>(std::max<std::int64_t>(late, 0));
    stats.late_sum_ns += l;
    stats.late_max_ns = std::max(stats.late_max_ns, l);
    const auto& edges = ImpairmentStats::kLateEdgesNs;
    const auto bucket = static_cast<std::size_t>(
        std::upper_bound(edges.begin(), edges.end(), static_cast<std::int64_t>(l)) - edges.begin());
    ++stats.late_histogram[bucket];
  }

  /// Sends everything that is due, checking `stop` now and then.
  void send_due(const std::atomic<bool>& stop) {
    std::size_t sent = 0;
    while (!heap.empty()) {
      const std::int64_t now = monotonic_ns();
      if (heap.front().due_ns > now) return;
      if (++sent % 256 == 0 && stop.load(std::memory_order_relaxed)) return;
      std::pop_heap(heap.begin(), heap.end(), Later{});
      Scheduled item = std::move(heap.back());
      heap.pop_back();
      queued_bytes -= item.data.size();
      UdpSocket* via = &listen_socket;
      const Endpoint* to = &item.client;
      if (item.up) {
        Client* c = client_for(item.client);
        if (c == nullptr) {
          ++stats.dropped_no_socket;
          continue;
        }
        via = &c->upstream;
        to = &forward;
      }
      record_lateness(monotonic_ns() - item.due_ns);
      bool ok = false;
      try {
        ok = via->send_to(item.data.data(), item.data.size(), *to);
        if (!ok) last_error_note("sendto " + to->to_string() + ": buffer full or refused");
      } catch (const std::runtime_error& e) {
        // E.g. an unreachable network: a per-datagram failure, not a reason to stop.
        last_error_note(e.what());
      }
      if (!ok) {
        ++stats.dropped_send;
      } else if (item.up) {
        ++stats.forwarded_up;
      } else {
        ++stats.forwarded_down;
      }
    }
  }

  // ---- receiving --------------------------------------------------------------------

  void drain_listen() {
    for (int i = 0; i < kReceiveBatch; ++i) {
      const auto d = listen_socket.receive(buffer.data(), buffer.size());
      if (!d) return;
      if (d->truncated) {
        ++stats.dropped_truncated;
        continue;
      }
      if (d->from.port() == 0 || (d->from.family() != AF_INET && d->from.family() != AF_INET6)) {
        ++stats.dropped_foreign;
        continue;
      }
      ++stats.received_up;
      schedule(true, d->from, buffer.data(), d->size, arrival_ns(*d));
    }
  }

  void drain_upstreams() {
    epoll_event events[kEpollBatch];
    const int n = ::epoll_wait(epoll_fd, events, kEpollBatch, 0);
    if (n < 0) {
      if (errno == EINTR) return;
      throw std::runtime_error("epoll_wait for the proxy on " + listen_endpoint.to_string() + ": " +
                               os_error(errno));
    }
    for (int k = 0; k < n; ++k) {
      // A copy: epoll_event is packed on x86-64, so its u64 field is misaligned and must not
      // be bound to find()'s const reference (UBSan, clang).
      const std::uint64_t id = events[k].data.u64;
      const auto who = by_id.find(id);
      if (who == by_id.end()) continue;  // closed since
      const Endpoint client = who->second;
      UdpSocket& s = clients.at(client).upstream;
      for (int i = 0; i < kReceiveBatch; ++i) {
        const auto d = s.receive(buffer.data(), buffer.size());
        if (!d) break;
        if (d->truncated) {
          ++stats.dropped_truncated;
          continue;
        }
        if (d->from != forward) {
          ++stats.dropped_foreign;
          continue;
        }
        ++stats.received_down;
        schedule(false, client, buffer.data(), d->size, arrival_ns(*d));
      }
    }
  }

  void publish() {
    stats.clients = clients.size();
    stats.queued = heap.size();
    std::lock_guard<std::mutex> lock(published_mutex);
    published = stats;
  }

  void run(const std::atomic<bool>& stop) {
    RunningGuard running_guard(running);
    TimerSlackGuard slack;
    RealtimeGuard realtime(options.realtime_priority);
    stats.realtime = realtime.active();
    const std::vector<int> fds{listen_socket.fd(), epoll_fd};
    const std::int64_t spin_ns = seconds_to_ns(options.spin_s);
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        send_due(stop);
        publish();
        if (stop.load(std::memory_order_relaxed)) break;
        std::int64_t wait = kMaxWaitNs;
        if (!heap.empty()) {
          wait = std::clamp<std::int64_t>(heap.front().due_ns - monotonic_ns(), 0, wait);
        }
        const auto ready = wait_readable(fds, std::max<std::int64_t>(wait - spin_ns, 0));
        if (ready.empty()) {
          // Timed out just short of the next send time (or interrupted): spin the rest.
          if (!heap.empty()) {
            const std::int64_t due = heap.front().due_ns;
            if (due - monotonic_ns() <= spin_ns) {
              while (monotonic_ns() < due) {
              }
            }
          }
          continue;
        }
        for (const std::size_t i : ready) {
          if (i == 0) {
            drain_listen();
          } else {
            drain_upstreams();
          }
        }
      }
    } catch (...) {
      publish();
      throw;
    }
    publish();
  }

  ImpairmentOptions options;
  Endpoint forward;
  Endpoint listen_endpoint;
  UdpSocket listen_socket;
  int epoll_fd = -1;
  sync::Rng up_rng, down_rng;
  sync::WeibullParams up_excess, down_excess;

  std::unordered_map<Endpoint, Client, EndpointHash> clients;
  std::unordered_map<std::uint64_t, Endpoint> by_id;
  std::list<Endpoint> lru;  // most recently used first
  std::uint64_t next_client_id = 1;

  std::vector<Scheduled> heap;
  std::size_t queued_bytes = 0;
  std::uint64_t next_order = 0;
  std::vector<std::uint8_t> buffer;

  ImpairmentStats stats;  // owned by the run() thread
  mutable std::mutex published_mutex;
  ImpairmentStats published;
  std::atomic<bool> running{false};
};

ImpairmentProxy::ImpairmentProxy(const Endpoint& listen, const Endpoint& forward,
                                 const ImpairmentOptions& options)
    : impl_(std::make_unique<Impl>(listen, forward, options)) {}

ImpairmentProxy::~ImpairmentProxy() = default;

Endpoint ImpairmentProxy::listen_endpoint() const { return impl_->listen_endpoint; }

Endpoint ImpairmentProxy::forward_endpoint() const { return impl_->forward; }

void ImpairmentProxy::run(const std::atomic<bool>& stop) { impl_->run(stop); }

ImpairmentStats ImpairmentProxy::stats() const {
  std::lock_guard<std::mutex> lock(impl_->published_mutex);
  return impl_->published;
}

}  // namespace chronoscan::net
