// `chronoscan sync serve|client|query|restamp|loadgen|experiment`: the network time service.
// Flags bind straight into the net library's Options; the loops live in net/daemons.hpp.
#include "net_commands.hpp"

#include <fmt/core.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <memory>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"
#include "chronoscan/net/daemons.hpp"
#include "chronoscan/net/live_report.hpp"
#include "chronoscan/plot/svg_plot.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;

namespace {

StderrLog g_log;  // "chronoscan: <line>" on stderr (cli_util.hpp)

cn::Endpoint endpoint(const std::string& text, const char* what) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  if (!e) throw Error(fmt::format("{}: {}", what, error));
  return *e;
}

// The library says when a key file is open to others (docs/protocol.md); the CLI prints it.
std::optional<cn::Key> load_key(const std::string& path) {
  if (path.empty()) return std::nullopt;
  std::string error, warning;
  auto k = cn::Key::load(path, &error, &warning);
  if (!k) throw Error(error);
  if (!warning.empty()) g_log.note("warning: " + warning);
  return k;
}

/// --key FILE, loaded into `key` when given.
CLI::Option* add_key_option(CLI::App* c, std::optional<cn::Key>& key, const char* help) {
  return c->add_option_function<std::string>(
      "--key", [&key](const std::string& path) { key = load_key(path); }, help);
}

/// A required HOST:PORT option parsed into `e`.
CLI::Option* add_endpoint_option(CLI::App* c, const char* name, cn::Endpoint& e, const char* help) {
  return c
      ->add_option_function<std::string>(
          name, [&e, name](const std::string& s) { e = endpoint(s, name); }, help)
      ->required();
}

// ---- serve ------------------------------------------------------------------------

void add_serve(CLI::App& sync) {
  auto d = std::make_shared<cn::TimeServerDaemonOptions>();
  cn::TimeServerOptions& o = d->server;
  auto* c =
      sync.add_subcommand("serve", "Time server: native chronoscan requests and NTPv4 clients");
  c->add_option_function<std::vector<std::string>>(
       "--listen",
       [&o](const std::vector<std::string>& v) {
         for (const auto& l : v) o.listen.push_back(endpoint(l, "--listen"));
       },
       "ADDR:PORT to answer on (repeatable; [::]:PORT for v4 and v6)")
      ->default_str(fmt::format("[{}]", cn::kDefaultListen));
  add_key_option(c, o.key, "pre-shared key file ('ID HEX'): native requests must be authenticated");
  c->add_option_function<std::string>(
       "--clock",
       [&o](const std::string& s) {
         const auto clock = cn::parse_server_clock(s);
         if (!clock)
           throw Error("--clock: expected realtime, tai, monotonic, monotonic-raw or boottime");
         o.clock = *clock;
       },
       "time served: realtime, tai, monotonic, monotonic-raw, boottime")
      ->default_str(std::string(cn::to_string(o.clock)));
  c->add_flag_callback(
      "--no-ntp", [&o] { o.answer_ntp = false; }, "do not answer NTP requests");
  // Allows first, then denies (CLI11 runs option callbacks in this order): a --deny of the
  // same network as an --allow wins the tie.
  auto add_access = [c, &o](const char* name, bool allow, const char* help) {
    c->add_option_function<std::vector<std::string>>(
        name,
        [&o, name, allow](const std::vector<std::string>& v) {
          std::string error;
          for (const auto& n : v)
            if (!o.access.add(allow, n, &error)) throw Error(fmt::format("{}: {}", name, error));
        },
        help);
  };
  add_access("--allow", true,
             "answer this network: 10.0.0.0/8, fe80::/10, an address or 'all' (repeatable; "
             "the most specific rule wins; with any --allow, unmatched sources are denied)");
  add_access("--deny", false,
             "do not answer this network (repeatable; beats an --allow of the same network)");
  c->add_option_function<std::string>(
       "--ratelimit",
       [&o](const std::string& s) {
         std::string error;
         const auto limit = cn::parse_rate_limit(s, o.rate_limit, &error);
         if (!limit) throw Error("--" + error);
         o.rate_limit = *limit;
       },
       "per-address limit: 'off', 'on', or interval=S,burst=N,leak=L[,clients=N]")
      ->default_str("on");  // the name of RateLimitOptions{}
  c->add_option_function<int>(
       "--stratum",
       [&o](int s) {
         if (s < 1 || s > 15) throw Error("--stratum must lie in [1, 15]");
         o.ntp.stratum = static_cast<std::uint8_t>(s);
       },
       "NTP stratum to announce")
      ->default_str(std::to_string(o.ntp.stratum));
  c->add_option("--status-json", d->status_json, "statistics, rewritten atomically every second");
  c->add_option("--duration", d->duration_s, "stop after this many seconds (0 = until SIGTERM)");
  c->add_option("--replay-state", o.replay_state_path,
                "with --key: keep the highest accepted sequence per client in this file, so "
                "requests captured before a restart are not answered after it");
  c->add_option_function<std::string>(
      "--ntp-keys",
      [&o](const std::string& path) {
        std::string error;
        std::vector<std::string> warnings;
        o.ntp_keys = cn::NtpKeyring::load(path, &error, &warnings);
        if (!o.ntp_keys) throw Error("--ntp-keys: " + error);
        for (const auto& w : warnings) g_log.note("warning: " + w);
      },
      "chrony key file ('ID TYPE HEX:...'): NTP requests with a MAC must verify and "
      "are answered with one (MD5, SHA1, SHA256/384/512, SHA3-*, AES128, AES256)");
  c->add_flag("--ntp-require-auth", o.ntp_require_auth,
              "with --ntp-keys: drop NTP requests without a MAC");
  c->footer(
      "Examples:\n  chronoscan sync serve --listen '[::]:12300' --status-json "
      "/run/chronoscan-server.json\n"
      "  chronoscan sync serve --listen 127.0.0.1:12300 --key /etc/chronoscan.key --no-ntp\n"
      "  chronoscan sync serve --listen '[::]:123' --ntp-keys /etc/chrony/chrony.keys\n"
      "Runs in the foreground (systemd Type=simple); SIGTERM stops it cleanly.");
  c->callback([d] {
    if (!d->server.replay_state_path.empty() && !d->server.key)
      throw Error("--replay-state needs --key");
    if (d->server.ntp_require_auth && !d->server.ntp_keys)
      throw Error("--ntp-require-auth needs --ntp-keys");
    install_stop_handlers();
    cn::run_time_server_daemon(*d, &stop_requested(), &g_log);
  });
}

// ---- client -----------------------------------------------------------------------

/// The client's options and the test-mode flags that switch its clock emulation on.
struct ClientCommand {
  cn::SyncClientOptions o;
  std::vector<CLI::Option*> emulation_flags;

  void add_emulation_options(CLI::App* c) {
    cn::ClockEmulation& em = o.emulation;
    emulation_flags.push_back(
        c->add_option("--emulate-skew-ppm", em.skew_ppm, "test mode: local clock skew, PPM"));
    emulation_flags.push_back(
        c->add_option("--emulate-offset-ms", em.offset_ms, "test mode: local clock offset, ms"));
    emulation_flags.push_back(c->add_option_function<std::vector<std::string>>(
        "--emulate-step-at",
        [&em](const std::vector<std::string>& v) {
          std::string error;
          for (const auto& s : v) {
            const auto st = cn::ClockEmulation::parse_step(s, &error);
            if (!st) throw Error("--emulate-step-at: " + error);
            if (em.n_steps >= em.steps.size()) throw Error("--emulate-step-at: at most 8 steps");
            em.steps[em.n_steps++] = *st;
          }
        },
        "test mode: S:MS step the local clock at S s"));
    emulation_flags.push_back(c->add_option_function<std::vector<std::string>>(
        "--emulate-skew-change-at",
        [&em](const std::vector<std::string>& v) {
          std::string error;
          for (const auto& s : v) {
            const auto sc = cn::ClockEmulation::parse_skew_change(s, &error);
            if (!sc) throw Error("--emulate-skew-change-at: " + error);
            if (em.n_skew_changes >= em.skew_changes.size())
              throw Error("--emulate-skew-change-at: at most 8 changes");
            em.skew_changes[em.n_skew_changes++] = *sc;
          }
        },
        "test mode: S:PPM change its skew at S s"));
  }

  void run() {
    for (const auto* f : emulation_flags) o.emulation.enabled |= f->count() > 0;
    if (o.emulation.enabled) o.emulation.start_raw_ns = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
    install_stop_handlers();
    cn::run_sync_client_daemon(o, &stop_requested(), &g_log);
  }
};

void add_client(CLI::App& sync) {
  auto a = std::make_shared<ClientCommand>();
  cn::SyncClientOptions& o = a->o;
  auto* c = sync.add_subcommand(
      "client", "Client daemon: TICSync+ against a server, mapping published locally");
  add_endpoint_option(c, "--server", o.server, "HOST:PORT of a chronoscan or NTP server");
  c->add_option_function<std::string>(
       "--protocol",
       [&o](const std::string& s) {
         const auto p = cn::parse_sync_protocol(s);
         if (!p) throw Error("--protocol: expected native or ntp");
         o.protocol = *p;
       },
       "native or ntp")
      ->default_str(std::string(cn::to_string(o.protocol)));
  c->add_option("--rate", o.rate_hz, "steady polling rate, Hz")->capture_default_str();
  c->add_option("--fast-rate", o.fast_rate_hz,
                "polling rate at start and after upsets, Hz (0 = off)")
      ->capture_default_str();
  c->add_option("--fast-duration", o.fast_duration_s, "length of the fast start, s")
      ->capture_default_str();
  c->add_option("--duration", o.duration_s, "stop after this many seconds (0 = until SIGTERM)");
  add_key_option(c, o.key, "pre-shared key file (native protocol)");
  c->add_option("--socket", o.socket_path, "Unix-domain query socket for `chronoscan sync query`");
  c->add_option_function<std::string>(
       "--shm", [&o](const std::string& s) { o.shm_name = s == "none" ? "" : s; },
       "file the mapping is published in ('none' = off)")
      ->default_str(o.shm_name);
  c->add_option("--log-exchanges", o.log_exchanges,
                "CSV log of exchanges (the `sync replay` format)");
  c->add_option("--log-estimates", o.log_estimates,
                "CSV log: local_time,server_time,error_bound,offset,skew,event[,true_server_time]");
  c->add_option("--status-json", o.status_json, "status, rewritten atomically every second");
  c->add_option("--client-id", o.client_id, "native client id (0 = random)");
  c->add_option("--bank-size", o.estimator.bank_size, "TICSync+ bank size S")
      ->capture_default_str();
  c->add_option("--min-window", o.estimator.min_window, "TICSync+ smallest window w, exchanges")
      ->capture_default_str();
  c->add_option("--max-skew-ppm", o.max_skew_ppm,
                "a server implying a larger |skew| is not believed (estimate discarded), PPM")
      ->capture_default_str();
  c->add_option("--holdover-wander-ppm", o.holdover_wander_ppm,
                "frequency wander allowed for in the published bound beyond the last exchange "
                "and across outages, PPM")
      ->capture_default_str();
  a->add_emulation_options(c);
  c->footer(
      "Examples:\n  chronoscan sync client --server timehost:12300 --socket "
      "/run/chronoscan.sock\n"
      "  chronoscan sync client --server 127.0.0.1:123 --protocol ntp --rate 2\n"
      "  chronoscan sync client --server 127.0.0.1:12301 --emulate-skew-ppm 100 "
      "--emulate-offset-ms 250 \\\n"
      "      --emulate-step-at 30:8 --log-estimates est.csv --duration 60\n"
      "The local time base is CLOCK_MONOTONIC_RAW; applications read the mapping with the\n"
      "chronoscan::net::TimeClient library or `chronoscan sync query`.");
  c->callback([a] { a->run(); });
}

// ---- query, restamp, loadgen --------------------------------------------------------

void add_query(CLI::App& sync) {
  auto q = std::make_shared<cn::MappingQueryOptions>();
  auto json_out = std::make_shared<bool>(false);
  auto* c =
      sync.add_subcommand("query", "Print the client daemon's current mapping, or convert a time");
  c->add_option("--socket", q->socket_path, "ask the daemon over its Unix-domain socket");
  c->add_option("--shm", q->mapping_path, "read the daemon's mapping file (default)")
      ->capture_default_str();
  c->add_option("--trust-uid", q->trusted_uids,
                "also trust a mapping owned by this uid (the daemon's user; root and your "
                "own uid are always trusted)");
  c->add_option("--to-server", q->to_server_s, "convert this local time (s) to server time");
  c->add_option("--to-local", q->to_local_s, "convert this server time (s) to local time");
  c->add_flag("--json", *json_out, "one JSON object");
  c->footer(
      "Examples:\n  chronoscan sync query\n  chronoscan sync query --to-server 12345.678901234 "
      "--json");
  c->callback([q, json_out] {
    const auto r = cn::query_mapping(*q);
    if (r.from_socket) {
      fmt::print("{}\n", r.reply);
    } else {
      fmt::print("{}", *json_out ? r.json + "\n" : r.text);
    }
  });
}

void add_restamp(CLI::App& sync) {
  auto o = std::make_shared<cn::RestampOptions>();
  auto* c = sync.add_subcommand("restamp",
                                "Convert a log's local timestamps to server time after the fact");
  c->add_option("input", o->input, "CSV with a column of local (client clock) times in seconds")
      ->required();
  c->add_option("--exchanges", o->exchanges,
                "exchange log recorded alongside (sync client --log-exchanges)")
      ->required();
  c->add_option("--column", o->column, "name of the column to convert")->required();
  c->add_option("--out,-o", o->out,
                "output CSV: the input plus <column>_server and <column>_error_bound")
      ->required();
  c->footer(
      "Example:\n  chronoscan sync restamp scans.csv --exchanges exchanges.csv --column stamp -o "
      "scans_server.csv\n"
      "Each stretch between detected clock upsets is fitted by MaxSep on all of its exchanges.");
  c->callback([o] {
    const auto r = cn::restamp_csv(*o);
    fmt::print("{}: {} rows restamped through {} segment(s) fitted on {} exchanges -> {}\n",
               o->input, r.rows, r.segments_fitted, r.exchanges, o->out);
  });
}

void add_loadgen(CLI::App& sync) {
  auto o = std::make_shared<cn::LoadOptions>();
  auto json_path = std::make_shared<std::string>();
  auto* c = sync.add_subcommand("loadgen", "Load a time server with many emulated native clients");
  add_endpoint_option(c, "--server", o->server, "HOST:PORT of the server");
  c->add_option("--clients", o->clients, "emulated clients")->capture_default_str();
  c->add_option("--sockets", o->sockets, "source sockets they share")->capture_default_str();
  c->add_option("--rate", o->rate_hz, "requests per second per client")->capture_default_str();
  c->add_option("--duration", o->duration_s, "seconds")->capture_default_str();
  add_key_option(c, o->key, "pre-shared key file");
  c->add_option("--json", *json_path, "write the report as JSON");
  c->footer(
      "Example:\n  chronoscan sync loadgen --server 127.0.0.1:12300 --clients 2000 --rate 10 "
      "--duration 30\n"
      "All emulated clients share this host's address: serve with --ratelimit off.");
  c->callback([o, json_path] {
    if (auto m = o->validate(); !m.empty()) throw Error(m);
    install_stop_handlers();
    const auto r = cn::run_load(*o, stop_requested());
    fmt::print("{}", cn::load_summary(*o, r));
    if (!json_path->empty()) common::write_file_atomically(*json_path, r.json() + "\n");
  });
}

// ---- experiment --------------------------------------------------------------------

struct ExperimentArgs {
  cn::LiveOptions o;  // --seed, --no-chrony and --key bind straight into it
  std::string out = "chronoscan-experiment";
  double duration = 120;  ///< s; the command's own default (room for every upset)
  std::string json_path, clients = "all";
  double upset_spacing = 10;
};

plot::Figure live_figure(const cn::LiveResult& r, const std::string& title) {
  plot::Figure f;
  f.title = title;
  f.x.label = "time since start [s]";
  f.y = {"|error| [us]", true, 0.01, 1e6};
  for (const auto& c : r.clients) {
    plot::Series s{"chronoscan " + c.name, {}, {}, plot::Series::Style::kLine, "", 1.4, 1};
    for (const auto& row : c.rows) {
      s.x.push_back(row.t_s);
      s.y.push_back(std::max(std::fabs(row.error_ns) / 1e3, 1e-3));
    }
    f.series.push_back(s);
    plot::Series b{c.name + " 95 % bound", {}, {}, plot::Series::Style::kDashed, "", 1.0, 1};
    for (const auto& row : c.rows) {
      b.x.push_back(row.t_s);
      b.y.push_back(std::isfinite(row.bound_ns) ? row.bound_ns / 1e3 : NAN);
    }
    f.series.push_back(b);
    for (const auto& d : c.detections) f.markers.push_back({d.at_s, d.what, "", true});
  }
  if (!r.chrony.offsets.empty()) {
    plot::Series s{
        "chronyd -x (tracking offset)", {}, {}, plot::Series::Style::kPoints, "#000000", 1, 2.5};
    for (const auto& [t, off] : r.chrony.offsets) {
      s.x.push_back(t);
      s.y.push_back(std::max(std::fabs(off) / 1e3, 1e-3));
    }
    f.series.push_back(s);
  }
  return f;
}

void run_experiment(const ExperimentArgs& a) {
  if (!(a.duration >= 10)) throw Error("--duration must be at least 10 s");
  if (!(a.upset_spacing > 0)) throw Error("--upset-spacing must be > 0");
  common::StagedDirectory dir(a.out);
  cn::LiveOptions o = a.o;
  o.executable = common::self_executable();
  o.work_dir = dir.staging_dir();
  o.duration_s = a.duration;
  // The steady client has the clock (100 PPM, 250 ms); the plain one runs at the
  // real monotonic rate, like chronyd's clock, for a like-for-like comparison; the upsets
  // client changes frequency by 50 PPM and is then stepped by +-8 ms and +-500 ms.
  const double sp = a.upset_spacing;
  auto at = [&](int k, double v) { return fmt::format("{}:{}", sp * k, v); };
  const cn::LiveClientSpec steady{"steady", 100, 250, {}, {}};
  const cn::LiveClientSpec plain{"plain", 0, 0, {}, {}};
  const cn::LiveClientSpec upsets{
      "upsets", -40, -120, {at(7, 8), at(8, -8), at(9, 500), at(10, -500)}, {at(3, 50)}};
  if (a.clients == "both" || a.clients == "all") {
    o.clients = {steady, plain, upsets};
  } else if (a.clients == "steady") {
    o.clients = {steady};
  } else if (a.clients == "upsets") {
    o.clients = {upsets};
  } else {
    throw Error("--clients: expected steady, upsets or all");
  }
  fmt::print(
      "live experiment: server + impairment proxy (Weibull k=2.52, lambda=350 us, min 0.5 ms; "
      "loss 10 %, duplicates 5 %, reordering 10 % by 150 ms) + {} emulated client(s){} for {:.0f} "
      "s\n",
      o.clients.size(), o.chrony ? " + chronyd -x" : "", a.duration);
  const cn::LiveResult r = cn::run_live_experiment(o, &g_log);
  fmt::print("{}", cn::live_table(r));
  const std::string j = cn::live_json(r);
  common::write_file_atomically(dir.path("results.json"), j);
  common::write_file_atomically(
      dir.path("error.svg"),
      plot::render_svg(live_figure(r, "Live: error against truth on an impaired loopback path")));
  dir.commit();
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j);
  fmt::print("wrote {}/ (results.json, error.svg, process logs)\n", a.out);
}

void add_experiment(CLI::App& sync) {
  auto a = std::make_shared<ExperimentArgs>();
  auto* c = sync.add_subcommand(
      "experiment",
      "Live: server, impairment proxy, emulated clients (and chronyd) as processes, scored");
  c->add_option("--out", a->out, "output directory (replaced atomically)")->capture_default_str();
  c->add_option("--duration", a->duration, "seconds")->capture_default_str();
  c->add_option("--seed", a->o.seed, "impairment seed")->capture_default_str();
  c->add_flag_callback(
      "--no-chrony", [a] { a->o.chrony = false; }, "do not run chronyd alongside");
  c->add_option("--json", a->json_path, "also write the results here");
  c->add_option("--clients", a->clients, "steady, upsets or all")->capture_default_str();
  c->add_option("--upset-spacing", a->upset_spacing, "seconds between the upsets client's upsets")
      ->capture_default_str();
  // A bad key file fails here, and an open one is warned about once.
  c->add_option_function<std::string>(
      "--key", [a](const std::string& path) { (void)load_key(path), a->o.key_file = path; },
      "authenticate the native protocol with this key file");
  c->footer("Example:\n  chronoscan sync experiment --duration 90 --json live.json");
  c->callback([a] { run_experiment(*a); });
}

}  // namespace

void add_net_commands(CLI::App& sync) {
  add_experiment(sync);
  add_serve(sync);
  add_client(sync);
  add_query(sync);
  add_restamp(sync);
  add_loadgen(sync);
}

}  // namespace chronoscan::cli
