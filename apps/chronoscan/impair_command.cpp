// `chronoscan sync impair`: a foreground UDP relay that delays, drops, duplicates and
// reorders datagrams between clients and a time server (chronoscan::net::run_impairment_proxy).
#include "impair_command.hpp"

#include <fmt/core.h>
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "chronoscan/net/impairment_proxy.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;

namespace {

cn::Endpoint endpoint_option(const std::string& text, const char* what) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  if (!e) throw Error(std::string(what) + ": " + error);
  return *e;
}

std::atomic<bool> g_impair_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void impair_on_signal(int) { g_impair_stop.store(true); }

/// SIGINT / SIGTERM stop the relay. SA_RESTART keeps the stats file writes uninterrupted;
/// ppoll and nanosleep return EINTR regardless.
void install_impair_signals() {
  struct sigaction sa {};
  sa.sa_handler = impair_on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

/// The relay's warnings, as they are (they start with "impair:"), on stderr.
struct ImpairLog : common::LogSink {
  void note(std::string_view line) override {
    std::fprintf(stderr, "%.*s\n", static_cast<int>(line.size()), line.data());
  }
};

/// parse_weibull_spec() names --delay in its messages; say which option it really was.
sync::WeibullParams weibull_option(const std::string& spec, const std::string& what) {
  sync::WeibullParams p;
  try {
    p = parse_weibull_spec(spec);
  } catch (const Error& e) {
    std::string m = e.what();
    const std::string generic = "--delay";
    m = m.rfind(generic, 0) == 0 ? m.replace(0, generic.size(), what) : what + ": " + m;
    throw Error(m);
  }
  if (p.location != 0) {
    throw Error(what + ": rho is not used by the relay (the minimum delay is --min-delay" +
                (what == "--delay" ? "" : "-down") + ")");
  }
  return p;
}

/// The command line: the library's options, and the direction settings derived from them.
struct ImpairCommand {
  cn::ImpairmentProxyOptions o;
  const sync::WeibullParams excess = cn::DirectionImpairment{}.excess;  // the default
  std::string delay = fmt::format("weibull:k={},lambda={}", excess.shape, excess.scale);
  std::string delay_down;
  double asymmetry = 1;  ///< server -> client relative to client -> server
  CLI::Option* delay_down_option = nullptr;
  CLI::Option* min_delay_down_option = nullptr;

  void run() {
    if (!(asymmetry > 0 && asymmetry < 1e12)) throw Error("--asymmetry must be > 0");
    cn::ImpairmentOptions& im = o.impairment;
    im.up.excess = weibull_option(delay, "--delay");
    const double min_delay_down = im.down.min_delay_s;
    im.down = im.up;
    im.down.min_delay_s = im.up.min_delay_s * asymmetry;
    im.down.excess.scale = im.up.excess.scale * asymmetry;
    if (delay_down_option->count() > 0) im.down.excess = weibull_option(delay_down, "--delay-down");
    if (min_delay_down_option->count() > 0) im.down.min_delay_s = min_delay_down;
    o.on_listening = [this](const cn::Endpoint& listen, const cn::Endpoint& forward) {
      fmt::print("impair: relaying {} -> {} (seed {}){}\n", listen.to_string(), forward.to_string(),
                 o.impairment.seed,
                 o.duration_s > 0 ? fmt::format(" for {} s", o.duration_s)
                                  : std::string("; SIGINT / SIGTERM to stop"));
      std::fflush(stdout);
    };
    g_impair_stop = false;
    install_impair_signals();
    ImpairLog log;
    const auto r = cn::run_impairment_proxy(o, &g_impair_stop, &log);
    fmt::print("{}", r.summary());
    if (!r.failure.empty()) throw std::runtime_error(r.failure);
    if (!o.stats_json.empty()) fmt::print("wrote {}\n", o.stats_json);
  }
};

}  // namespace

void add_impair_command(CLI::App& sync) {
  auto a = std::make_shared<ImpairCommand>();
  cn::ImpairmentOptions& im = a->o.impairment;
  auto* c = sync.add_subcommand(
      "impair",
      "UDP relay that impairs traffic (delay, loss, duplication, reordering) between clients "
      "and a server");
  c->add_option_function<std::string>(
       "--listen", [a](const std::string& s) { a->o.listen = endpoint_option(s, "--listen"); },
       "address to receive clients on, ADDR:PORT (port 0: any)")
      ->required();
  c->add_option_function<std::string>(
       "--forward",
       [a](const std::string& s) {
         a->o.forward = endpoint_option(s, "--forward");
         if (a->o.forward.port() == 0) throw Error("--forward: the port must not be 0");
       },
       "the server to relay to, ADDR:PORT")
      ->required();
  c->add_option("--delay", a->delay, "excess delay client -> server, weibull:k=K,lambda=L (s)")
      ->capture_default_str();
  c->add_option("--min-delay", im.up.min_delay_s, "minimum delay client -> server, s")
      ->capture_default_str();
  auto* asym = c->add_option("--asymmetry", a->asymmetry,
                             "server -> client minimum delay and Weibull scale, relative to "
                             "client -> server")
                   ->capture_default_str();
  a->delay_down_option = c->add_option("--delay-down", a->delay_down,
                                       "excess delay server -> client (default: from --delay "
                                       "and --asymmetry)");
  a->min_delay_down_option = c->add_option("--min-delay-down", im.down.min_delay_s,
                                           "minimum delay server -> client, s (default: from "
                                           "--min-delay and --asymmetry)");
  asym->excludes(a->delay_down_option);
  asym->excludes(a->min_delay_down_option);
  c->add_option("--loss", im.loss, "probability a datagram is dropped, each direction")
      ->capture_default_str();
  c->add_option("--duplicate", im.duplicate, "probability a datagram is sent twice")
      ->capture_default_str();
  c->add_option("--reorder", im.reorder,
                "probability a datagram is held back so that later ones overtake it")
      ->capture_default_str();
  c->add_option("--reorder-extra", im.reorder_extra_s, "how long a reordered datagram is held, s")
      ->capture_default_str();
  c->add_option("--seed", im.seed, "random seed (decisions are reproducible per direction)")
      ->capture_default_str();
  c->add_option("--duration", a->o.duration_s,
                "stop after this many seconds (0: run until signalled)")
      ->capture_default_str();
  c->add_option("--stats-json", a->o.stats_json, "counters as JSON, rewritten once a second");
  c->add_option("--max-clients", im.max_clients,
                "client addresses relayed at once (least recently used closed beyond)")
      ->capture_default_str();
  c->add_option("--realtime-priority", im.realtime_priority,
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
  c->callback([a] { a->run(); });
}

}  // namespace chronoscan::cli
