#include "chronoscan/net/outage_experiment.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <thread>

#include "chronoscan/net/time_client.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/sync/exchange_csv.hpp"

namespace chronoscan::net {

namespace {

bool in_range(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

std::int64_t raw_now() { return read_clock_ns(CLOCK_MONOTONIC_RAW); }

void sleep_until_raw(std::int64_t raw_ns) {
  for (;;) {
    const std::int64_t left = raw_ns - raw_now();
    if (left <= 0) return;
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(left, 50'000'000)));
  }
}

// A TimeServer serving CLOCK_REALTIME on `where`, answering in its own thread.
class ServerThread {
 public:
  explicit ServerThread(const Endpoint& where) {
    TimeServerOptions o;
    o.listen = {where};
    server_ = std::make_unique<TimeServer>(o);
    thread_ = std::thread([this] { server_->run(stop_); });
  }
  ~ServerThread() {
    stop_ = true;
    thread_.join();
  }
  Endpoint endpoint() const { return server_->endpoints().at(0); }

 private:
  std::unique_ptr<TimeServer> server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

OutagePhase phase_at(const OutageExperimentOptions& o, double t_s) {
  if (t_s < o.before_s) return OutagePhase::kBefore;
  if (t_s < o.before_s + o.outage_s) return OutagePhase::kDuring;
  return OutagePhase::kAfter;
}

}  // namespace

std::string OutageExperimentOptions::validate() const {
  if (!in_range(before_s, 1, 86400)) return "before_s must lie in [1, 86400]";
  if (!in_range(outage_s, 0, 86400)) return "outage_s must lie in [0, 86400]";
  if (!in_range(after_s, 1, 86400)) return "after_s must lie in [1, 86400]";
  if (!in_range(skew_change_ppm, -1000, 1000)) return "skew_change_ppm must lie in [-1000, 1000]";
  if (!in_range(skew_ppm, -400, 400)) return "skew_ppm must lie in [-400, 400]";
  if (!in_range(offset_ms, -1e9, 1e9)) return "offset_ms must lie in [-1e9, 1e9]";
  if (!in_range(rate_hz, 0.1, 1000)) return "rate_hz must lie in [0.1, 1000]";
  if (!in_range(sample_hz, 0.1, 1000)) return "sample_hz must lie in [0.1, 1000]";
  if (!in_range(holdover_wander_ppm, 0, 1e4)) return "holdover_wander_ppm must lie in [0, 1e4]";
  return {};
}

std::string_view to_string(OutagePhase p) {
  switch (p) {
    case OutagePhase::kBefore:
      return "before";
    case OutagePhase::kDuring:
      return "during";
    case OutagePhase::kAfter:
      return "after";
  }
  return "before";
}

namespace {

// The application's samples and the daemon's exchanges, scored per phase: how often the
// bound covered the true error, how often the status was holdover.
void score_phases(const OutageExperimentOptions& o, std::int64_t start,
                  const std::string& estimates, OutageExperimentResult& result) {
  for (std::size_t i = 0; i < 3; ++i) result.phases[i].phase = static_cast<OutagePhase>(i);
  std::array<std::size_t, 3> covered{}, holdover{}, ex_covered{};
  for (const OutageSample& s : result.samples) {
    const auto i = static_cast<std::size_t>(s.phase);
    OutagePhaseResult& p = result.phases[i];
    ++p.samples;
    holdover[i] += s.status == sync::SyncStatus::kHoldover;
    if (!s.valid) continue;
    ++p.valid;
    covered[i] += s.covered();
    p.max_abs_error_ns = std::max(p.max_abs_error_ns, std::fabs(s.error_ns));
    p.max_bound_ns = std::max(p.max_bound_ns, s.bound_ns);
  }
  // The daemon's exchanges: local_time,server_time,error_bound,offset,skew,event,true.
  std::ifstream in(estimates);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    const auto f = sync::split_csv_line(line);
    if (f.size() < 7 || f[1].empty() || f[2].empty()) continue;
    const auto local = sync::parse_seconds_ns(f[0]);
    const auto server = sync::parse_seconds_ns(f[1]);
    const auto bound = sync::parse_seconds_ns(f[2]);
    const auto truth = sync::parse_seconds_ns(f[6]);
    if (!local || !server || !bound || !truth) continue;
    // The phase by the local clock's reading since the start (its emulated skew moves
    // that by at most a few ms here).
    const double t_s = 1e-9 * (static_cast<double>(*local - start) - o.offset_ms * 1e6);
    const auto i = static_cast<std::size_t>(phase_at(o, t_s));
    ++result.phases[i].exchanges;
    ex_covered[i] += std::llabs(*server - *truth) <= *bound;
  }
  for (std::size_t i = 0; i < 3; ++i) {
    OutagePhaseResult& p = result.phases[i];
    if (p.valid > 0)
      p.covered_fraction = static_cast<double>(covered[i]) / static_cast<double>(p.valid);
    if (p.samples > 0) {
      p.holdover_fraction = static_cast<double>(holdover[i]) / static_cast<double>(p.samples);
    }
    if (p.exchanges > 0) {
      p.exchanges_covered_fraction =
          static_cast<double>(ex_covered[i]) / static_cast<double>(p.exchanges);
    }
  }
}
}  // namespace

OutageExperimentResult run_outage_experiment(const OutageExperimentOptions& o) {
  if (auto m = o.validate(); !m.empty())
    throw std::invalid_argument("OutageExperimentOptions: " + m);

  // A private directory for the mapping (only we can create objects in it, which the
  // readers' trust rules require) and the daemon's log.
  std::string dir = o.work_dir;
  const bool own_dir = dir.empty();
  if (own_dir) {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/chronoscan-outage-XXXXXX";
    if (mkdtemp(templ.data()) == nullptr) throw std::runtime_error("mkdtemp " + templ + " failed");
    dir = templ;
  }
  const std::string mapping = dir + "/sync.mapping";
  const std::string estimates = dir + "/estimates.csv";

  OutageExperimentResult result;
  const std::int64_t start = raw_now();
  {
    auto server = std::make_unique<ServerThread>(*parse_endpoint("127.0.0.1:0", nullptr));
    const Endpoint where = server->endpoint();

    SyncClientOptions c;
    c.server = where;
    c.rate_hz = o.rate_hz;
    c.fast_rate_hz = std::max(o.rate_hz, SyncClientOptions{}.fast_rate_hz);
    c.shm_name = mapping;
    c.log_estimates = estimates;
    c.holdover_wander_ppm = o.holdover_wander_ppm;
    c.client_id = static_cast<std::uint32_t>(o.seed | 1u);
    c.truth_clock = ServerClockKind::kRealtime;
    ClockEmulation& em = c.emulation;
    em.enabled = true;
    em.skew_ppm = o.skew_ppm;
    em.offset_ms = o.offset_ms;
    em.skew_changes[0] = {o.before_s, o.skew_change_ppm};  // at the outage start
    em.n_skew_changes = 1;
    em.start_raw_ns = start;
    SyncClient client(c);

    std::atomic<bool> stop{false};
    std::thread daemon([&] { client.run(stop); });
    std::thread sampler([&] {
      std::optional<TimeClient> app;
      const auto period = static_cast<std::int64_t>(1e9 / o.sample_hz);
      for (std::int64_t next = start; !stop.load(); next += period) {
        sleep_until_raw(next);
        if (stop.load()) break;
        if (!app) {
          app = TimeClient::open(mapping, &result.mapping_error);
          if (!app) continue;
          result.mapping_error.clear();
        }
        // The true server time is CLOCK_REALTIME, read on both sides of the application's
        // read: its midpoint is the truth to within half the bracket.
        const std::int64_t rt0 = read_clock_ns(CLOCK_REALTIME);
        const auto st = app->now_server();
        const std::int64_t rt1 = read_clock_ns(CLOCK_REALTIME);
        OutageSample s;
        s.t_s = 1e-9 * static_cast<double>(raw_now() - start);
        s.phase = phase_at(o, s.t_s);
        s.valid = st.valid;
        s.status = st.status;
        s.read_error_ns = 0.5 * static_cast<double>(rt1 - rt0);
        if (st.valid) {
          s.error_ns = static_cast<double>(st.time.ns() - rt0) - s.read_error_ns;
          s.bound_ns = st.error_bound_ns;
        }
        result.samples.push_back(s);
      }
    });

    sleep_until_raw(start + static_cast<std::int64_t>(o.before_s * 1e9));
    server.reset();  // the port now refuses
    sleep_until_raw(start + static_cast<std::int64_t>((o.before_s + o.outage_s) * 1e9));
    server = std::make_unique<ServerThread>(where);
    sleep_until_raw(start + static_cast<std::int64_t>((o.before_s + o.outage_s + o.after_s) * 1e9));
    stop = true;
    sampler.join();
    daemon.join();
    result.client = client.stats();
  }

  score_phases(o, start, estimates, result);
  if (own_dir) {
    std::remove(mapping.c_str());
    std::remove(estimates.c_str());
    rmdir(dir.c_str());
  }
  return result;
}

}  // namespace chronoscan::net
