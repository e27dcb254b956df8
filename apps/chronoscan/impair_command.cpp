// `chronoscan sync impair`: a foreground UDP relay that delays, drops, duplicates and
// reorders datagrams between clients and a time server (chronoscan::net::ImpairmentProxy).
#include "impair_command.hpp"

#include <fmt/core.h>
#include <signal.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/impairment.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;
using nlohmann::json;

namespace {

struct ImpairArgs {
  std::string listen;
  std::string forward;
  std::string delay = "weibull:k=2.52,lambda=350e-6";
  double min_delay = 0.5e-3;
  double asymmetry = 1;
  std::string delay_down;
  double min_delay_down = 0;
  double loss = 0;
  double duplicate = 0;
  double reorder = 0;
  double reorder_extra = 2e-3;
  std::uint64_t seed = 1;
  double duration = 0;
  std::string stats_json;
  std::size_t max_clients = 10000;
  int realtime_priority = 0;
  // Which of the optional down-direction settings were given.
  CLI::Option* delay_down_option = nullptr;
  CLI::Option* min_delay_down_option = nullptr;
};

std::atomic<bool> g_impair_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void impair_on_signal(int) { g_impair_stop.store(true); }

/// Installs the SIGINT / SIGTERM handlers for the lifetime of the object.
class SignalStop {
 public:
  SignalStop() {
    struct sigaction sa {};
    sa.sa_handler = impair_on_signal;
    sigemptyset(&sa.sa_mask);
    // SA_RESTART keeps the stats file writes uninterrupted; ppoll and nanosleep return
    // EINTR regardless, and both threads look at the flag at least every 50 ms anyway.
    sa.sa_flags = SA_RESTART;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalStop() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalStop(const SignalStop&) = delete;
  SignalStop& operator=(const SignalStop&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

cn::Endpoint endpoint_option(const std::string& text, const char* what) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  if (!e) throw Error(std::string(what) + ": " + error);
  return *e;
}

/// parse_weibull_spec() names --delay in its messages; say which option it really was.
sync::WeibullParams weibull_option(const std::string& spec, const std::string& what) {
  sync::WeibullParams p;
  try {
    p = parse_weibull_spec(spec);
  } catch (const Error& e) {
    std::string m = e.what();
    const std::string generic = "--delay";
    if (m.rfind(generic, 0) == 0) {
      m.replace(0, generic.size(), what);
    } else {
      m = what + ": " + m;
    }
    throw Error(m);
  }
  if (p.location != 0) {
    throw Error(what + ": rho is not used by the relay (the minimum delay is --min-delay" +
                (what == "--delay" ? "" : "-down") + ")");
  }
  return p;
}

/// Room for one upstream socket per client: raise the soft descriptor limit (best effort).
void raise_descriptor_limit(std::size_t max_clients) {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0) return;
  const rlim_t want = static_cast<rlim_t>(max_clients) + 64;
  if (r.rlim_cur >= want) return;
  r.rlim_cur = r.rlim_max == RLIM_INFINITY ? want : std::min(want, r.rlim_max);
  (void)setrlimit(RLIMIT_NOFILE, &r);
}

double us(double ns) { return ns / 1e3; }

json stats_json(const cn::ImpairmentStats& s, const cn::ImpairmentOptions& o,
                const cn::ImpairmentProxy& proxy, double elapsed_s, bool running) {
  json hist = json::array();
  for (std::size_t i = 0; i < s.late_histogram.size(); ++i) {
    hist.push_back({{"below_us", i < cn::ImpairmentStats::kLateEdgesNs.size()
                                     ? json(us(cn::ImpairmentStats::kLateEdgesNs[i]))
                                     : json(nullptr)},
                    {"count", s.late_histogram[i]}});
  }
  const auto n = s.late_count();
  auto direction = [](const cn::DirectionImpairment& d) {
    return json{{"min_delay_s", d.min_delay_s},
                {"weibull_k", d.excess.shape},
                {"weibull_lambda_s", d.excess.scale}};
  };
  return json{
      {"listen", proxy.listen_endpoint().to_string()},
      {"forward", proxy.forward_endpoint().to_string()},
      {"running", running},
      {"elapsed_s", elapsed_s},
      {"config",
       {{"up", direction(o.up)},
        {"down", direction(o.down)},
        {"loss", o.loss},
        {"duplicate", o.duplicate},
        {"reorder", o.reorder},
        {"reorder_extra_s", o.reorder_extra_s},
        {"seed", o.seed},
        {"max_clients", o.max_clients},
        {"realtime_priority", o.realtime_priority}}},
      {"realtime", s.realtime},
      {"received_up", s.received_up},
      {"received_down", s.received_down},
      {"forwarded_up", s.forwarded_up},
      {"forwarded_down", s.forwarded_down},
      {"dropped_loss", s.dropped_loss},
      {"duplicated", s.duplicated},
      {"reordered", s.reordered},
      {"dropped_queue", s.dropped_queue},
      {"dropped_send", s.dropped_send},
      {"dropped_no_socket", s.dropped_no_socket},
      {"dropped_foreign", s.dropped_foreign},
      {"dropped_truncated", s.dropped_truncated},
      {"clients", s.clients},
      {"clients_evicted", s.clients_evicted},
      {"queued", s.queued},
      {"last_send_error", s.last_send_error},
      {"lateness",
       {{"sends", n},
        {"mean_us",
         n ? json(us(static_cast<double>(s.late_sum_ns) / static_cast<double>(n))) : json(nullptr)},
        {"p50_at_most_us", us(static_cast<double>(s.late_quantile_bound_ns(0.5)))},
        {"p99_at_most_us", us(static_cast<double>(s.late_quantile_bound_ns(0.99)))},
        {"max_us", us(static_cast<double>(s.late_max_ns))},
        {"histogram", hist}}}};
}

void print_summary(const cn::ImpairmentStats& s, double elapsed_s) {
  fmt::print(
      "impair: {:.1f} s; up: received {} forwarded {}; down: received {} forwarded {}; lost {}, "
      "duplicated {}, reordered {}; dropped: queue {}, send {}, no socket {}, foreign {}, "
      "truncated {}; clients {} (evicted {})\n",
      elapsed_s, s.received_up, s.forwarded_up, s.received_down, s.forwarded_down, s.dropped_loss,
      s.duplicated, s.reordered, s.dropped_queue, s.dropped_send, s.dropped_no_socket,
      s.dropped_foreign, s.dropped_truncated, s.clients, s.clients_evicted);
  if (const auto n = s.late_count()) {
    fmt::print(
        "impair: send lateness (scheduling jitter added to the modelled delay): mean {:.1f} us, "
        "p50 <= {:.0f} us, p99 <= {:.0f} us, max {:.1f} us over {} sends\n",
        us(static_cast<double>(s.late_sum_ns) / static_cast<double>(n)),
        us(static_cast<double>(s.late_quantile_bound_ns(0.5))),
        us(static_cast<double>(s.late_quantile_bound_ns(0.99))),
        us(static_cast<double>(s.late_max_ns)), n);
  }
  if (!s.last_send_error.empty()) fmt::print("impair: last send error: {}\n", s.last_send_error);
}

void run_impair(const ImpairArgs& a) {
  const cn::Endpoint listen = endpoint_option(a.listen, "--listen");
  const cn::Endpoint forward = endpoint_option(a.forward, "--forward");
  if (forward.port() == 0) throw Error("--forward: the port must not be 0");
  if (!std::isfinite(a.asymmetry) || !(a.asymmetry > 0)) throw Error("--asymmetry must be > 0");
  if (!std::isfinite(a.duration) || a.duration < 0) {
    throw Error("--duration must be >= 0 (0: until SIGINT / SIGTERM)");
  }
  if (a.max_clients == 0) throw Error("--max-clients must be at least 1");

  cn::ImpairmentOptions o;
  o.up.min_delay_s = a.min_delay;
  o.up.excess = weibull_option(a.delay, "--delay");
  o.down = o.up;
  o.down.min_delay_s = a.min_delay * a.asymmetry;
  o.down.excess.scale = o.up.excess.scale * a.asymmetry;
  if (a.delay_down_option && a.delay_down_option->count() > 0) {
    o.down.excess = weibull_option(a.delay_down, "--delay-down");
  }
  if (a.min_delay_down_option && a.min_delay_down_option->count() > 0) {
    o.down.min_delay_s = a.min_delay_down;
  }
  o.loss = a.loss;
  o.duplicate = a.duplicate;
  o.reorder = a.reorder;
  o.reorder_extra_s = a.reorder_extra;
  o.seed = a.seed;
  o.max_clients = a.max_clients;
  o.realtime_priority = a.realtime_priority;
  if (const auto m = o.validate(); !m.empty()) throw Error("impairment options: " + m);

  raise_descriptor_limit(o.max_clients);
  g_impair_stop = false;
  SignalStop signals;
  cn::ImpairmentProxy proxy(listen, forward, o);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto write_stats = [&](bool running) {
    if (a.stats_json.empty()) return;
    common::write_file_atomically(
        a.stats_json, stats_json(proxy.stats(), o, proxy, elapsed(), running).dump(2) + "\n");
  };
  write_stats(true);  // fails early if the file cannot be written

  fmt::print("impair: relaying {} -> {} (seed {}){}\n", proxy.listen_endpoint().to_string(),
             forward.to_string(), o.seed,
             a.duration > 0 ? fmt::format(" for {} s", a.duration)
                            : std::string("; SIGINT / SIGTERM to stop"));
  std::fflush(stdout);

  std::exception_ptr failure;
  std::thread relay([&] {
    try {
      proxy.run(g_impair_stop);
    } catch (...) {
      failure = std::current_exception();
      g_impair_stop = true;
    }
  });
  std::exception_ptr writer_failure;
  auto next_write = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  bool realtime_checked = o.realtime_priority == 0;
  while (!g_impair_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!realtime_checked && elapsed() > 0.2) {
      realtime_checked = true;
      if (!proxy.stats().realtime) {
        std::fprintf(stderr,
                     "impair: warning: SCHED_FIFO priority %d refused (needs CAP_SYS_NICE); "
                     "running with normal scheduling\n",
                     o.realtime_priority);
      }
    }
    if (a.duration > 0 && elapsed() >= a.duration) g_impair_stop = true;
    if (!a.stats_json.empty() && std::chrono::steady_clock::now() >= next_write) {
      next_write += std::chrono::seconds(1);
      try {
        write_stats(true);
      } catch (...) {
        writer_failure = std::current_exception();
        g_impair_stop = true;
      }
    }
  }
  relay.join();
  const auto final_stats = proxy.stats();
  print_summary(final_stats, elapsed());
  if (failure) std::rethrow_exception(failure);
  if (writer_failure) std::rethrow_exception(writer_failure);
  write_stats(false);
  if (!a.stats_json.empty()) fmt::print("wrote {}\n", a.stats_json);
}

}  // namespace

void add_impair_command(CLI::App& sync) {
  auto a = std::make_shared<ImpairArgs>();
  auto* c = sync.add_subcommand(
      "impair",
      "UDP relay that impairs traffic (delay, loss, duplication, reordering) between clients "
      "and a server");
  c->add_option("--listen", a->listen, "address to receive clients on, ADDR:PORT (port 0: any)")
      ->required();
  c->add_option("--forward", a->forward, "the server to relay to, ADDR:PORT")->required();
  c->add_option("--delay", a->delay, "excess delay client -> server, weibull:k=K,lambda=L (s)")
      ->capture_default_str();
  c->add_option("--min-delay", a->min_delay, "minimum delay client -> server, s")
      ->capture_default_str();
  auto* asym = c->add_option("--asymmetry", a->asymmetry,
                             "server -> client minimum delay and Weibull scale, relative to "
                             "client -> server")
                   ->capture_default_str();
  a->delay_down_option = c->add_option("--delay-down", a->delay_down,
                                       "excess delay server -> client (default: from --delay "
                                       "and --asymmetry)");
  a->min_delay_down_option = c->add_option("--min-delay-down", a->min_delay_down,
                                           "minimum delay server -> client, s (default: from "
                                           "--min-delay and --asymmetry)");
  asym->excludes(a->delay_down_option);
  asym->excludes(a->min_delay_down_option);
  c->add_option("--loss", a->loss, "probability a datagram is dropped, each direction")
      ->capture_default_str();
  c->add_option("--duplicate", a->duplicate, "probability a datagram is sent twice")
      ->capture_default_str();
  c->add_option("--reorder", a->reorder,
                "probability a datagram is held back so that later ones overtake it")
      ->capture_default_str();
  c->add_option("--reorder-extra", a->reorder_extra, "how long a reordered datagram is held, s")
      ->capture_default_str();
  c->add_option("--seed", a->seed, "random seed (decisions are reproducible per direction)")
      ->capture_default_str();
  c->add_option("--duration", a->duration, "stop after this many seconds (0: run until signalled)")
      ->capture_default_str();
  c->add_option("--stats-json", a->stats_json, "counters as JSON, rewritten once a second");
  c->add_option("--max-clients", a->max_clients,
                "client addresses relayed at once (least recently used closed beyond)")
      ->capture_default_str();
  c->add_option("--realtime-priority", a->realtime_priority,
                "SCHED_FIFO priority 1-99 for the relay thread: keeps sends on time on a busy "
                "machine (needs CAP_SYS_NICE; 0: normal scheduling)")
      ->capture_default_str();
  c->footer(
      "Examples:\n"
      "  chronoscan sync impair --listen 127.0.0.1:12400 --forward 127.0.0.1:12300 \\\n"
      "    --delay weibull:k=2.52,lambda=350e-6 --min-delay 0.0005 --loss 0.01 --seed 1\n"
      "  chronoscan sync impair --listen [::]:12400 --forward 127.0.0.1:12300 --asymmetry 2 \\\n"
      "    --reorder 0.05 --reorder-extra 0.002 --duration 60 --stats-json impair.json\n"
      "Each datagram is delayed by min-delay + a Weibull draw. The sends are scheduled in user\n"
      "space, so scheduling jitter (reported at exit) adds to the modelled delay; endpoints\n"
      "also see the loopback or network path itself. The relay prints its actual listening\n"
      "address on start and its counters when it stops (SIGINT / SIGTERM: exit status 0).");
  c->callback([a] { run_impair(*a); });
}

}  // namespace chronoscan::cli
