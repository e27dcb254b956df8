#include "chronoscan/net/impairment_proxy.hpp"

#include <fmt/core.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"

namespace chronoscan::net {

using nlohmann::json;

namespace {

double us(double ns) { return ns / 1e3; }

/// Room for one upstream socket per client: raise the soft descriptor limit (best effort).
void raise_descriptor_limit(std::size_t max_clients) {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0) return;
  const rlim_t want = static_cast<rlim_t>(max_clients) + 64;
  if (r.rlim_cur >= want) return;
  r.rlim_cur = r.rlim_max == RLIM_INFINITY ? want : std::min(want, r.rlim_max);
  (void)setrlimit(RLIMIT_NOFILE, &r);
}

json direction_json(const DirectionImpairment& d) {
  return json{{"min_delay_s", d.min_delay_s},
              {"weibull_k", d.excess.shape},
              {"weibull_lambda_s", d.excess.scale}};
}

json lateness_json(const ImpairmentStats& s) {
  json hist = json::array();
  for (std::size_t i = 0; i < s.late_histogram.size(); ++i) {
    hist.push_back({{"below_us", i < ImpairmentStats::kLateEdgesNs.size()
                                     ? json(us(ImpairmentStats::kLateEdgesNs[i]))
                                     : json(nullptr)},
                    {"count", s.late_histogram[i]}});
  }
  const auto n = s.late_count();
  return {{"sends", n},
          {"mean_us", n ? json(us(static_cast<double>(s.late_sum_ns) / static_cast<double>(n)))
                        : json(nullptr)},
          {"p50_at_most_us", us(static_cast<double>(s.late_quantile_bound_ns(0.5)))},
          {"p99_at_most_us", us(static_cast<double>(s.late_quantile_bound_ns(0.99)))},
          {"max_us", us(static_cast<double>(s.late_max_ns))},
          {"histogram", hist}};
}

/// The relay thread, the polling loop and the stats writer of run_impairment_proxy().
class ProxyRun {
 public:
  ProxyRun(const ImpairmentProxyOptions& o, const std::atomic<bool>* stop, common::LogSink* log)
      : o_(o), stop_(stop), log_(log), proxy_(o.listen, o.forward, o.impairment) {}

  ImpairmentProxyResult run() {
    write_stats(true);  // fails early if the file cannot be written
    if (o_.on_listening) o_.on_listening(proxy_.listen_endpoint(), proxy_.forward_endpoint());
    std::exception_ptr failure;
    std::thread relay([&] {
      try {
        proxy_.run(halt_);
      } catch (...) {
        failure = std::current_exception();
        halt_ = true;
      }
    });
    std::exception_ptr writer_failure = poll();
    halt_ = true;
    relay.join();
    ImpairmentProxyResult r;
    r.stats = proxy_.stats();
    r.elapsed_s = elapsed();
    for (const auto& f : {failure, writer_failure}) {
      if (!f || !r.failure.empty()) continue;
      try {
        std::rethrow_exception(f);
      } catch (const std::exception& e) {
        r.failure = e.what();
      }
    }
    if (r.failure.empty()) write_stats(false);
    return r;
  }

 private:
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }

  void write_stats(bool running) {
    if (o_.stats_json.empty()) return;
    common::write_file_atomically(
        o_.stats_json,
        impairment_stats_json(proxy_.stats(), o_.impairment, proxy_.listen_endpoint(),
                              proxy_.forward_endpoint(), elapsed(), running));
  }

  /// Until stopped: the realtime check, the duration and the stats file once a second.
  std::exception_ptr poll() {
    auto next_write = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    bool realtime_checked = o_.impairment.realtime_priority == 0;
    while (!halt_.load() && !(stop_ && stop_->load())) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (!realtime_checked && elapsed() > 0.2) {
        realtime_checked = true;
        if (!proxy_.stats().realtime) {
          common::note(log_, fmt::format("impair: warning: SCHED_FIFO priority {} refused (needs "
                                         "CAP_SYS_NICE); running with normal scheduling",
                                         o_.impairment.realtime_priority));
        }
      }
      if (o_.duration_s > 0 && elapsed() >= o_.duration_s) break;
      if (!o_.stats_json.empty() && std::chrono::steady_clock::now() >= next_write) {
        next_write += std::chrono::seconds(1);
        try {
          write_stats(true);
        } catch (...) {
          return std::current_exception();
        }
      }
    }
    return nullptr;
  }

  const ImpairmentProxyOptions& o_;
  const std::atomic<bool>* stop_;
  common::LogSink* log_;
  std::atomic<bool> halt_{false};
  ImpairmentProxy proxy_;
  const std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

}  // namespace

std::string ImpairmentProxyOptions::validate() const {
  if (forward.port() == 0) return "forward: the port must not be 0";
  if (!(duration_s >= 0 && duration_s < 1e12)) return "duration_s must be >= 0 (0: until stopped)";
  if (auto m = impairment.validate(); !m.empty()) return "impairment options: " + m;
  return {};
}

std::string ImpairmentProxyResult::summary() const {
  const ImpairmentStats& s = stats;
  std::string out = fmt::format(
      "impair: {:.1f} s; up: received {} forwarded {}; down: received {} forwarded {}; lost {}, "
      "duplicated {}, reordered {}; dropped: queue {}, send {}, no socket {}, foreign {}, "
      "truncated {}; clients {} (evicted {})\n",
      elapsed_s, s.received_up, s.forwarded_up, s.received_down, s.forwarded_down, s.dropped_loss,
      s.duplicated, s.reordered, s.dropped_queue, s.dropped_send, s.dropped_no_socket,
      s.dropped_foreign, s.dropped_truncated, s.clients, s.clients_evicted);
  if (const auto n = s.late_count()) {
    out += fmt::format(
        "impair: send lateness (scheduling jitter added to the modelled delay): mean {:.1f} us, "
        "p50 <= {:.0f} us, p99 <= {:.0f} us, max {:.1f} us over {} sends\n",
        us(static_cast<double>(s.late_sum_ns) / static_cast<double>(n)),
        us(static_cast<double>(s.late_quantile_bound_ns(0.5))),
        us(static_cast<double>(s.late_quantile_bound_ns(0.99))),
        us(static_cast<double>(s.late_max_ns)), n);
  }
  if (!s.last_send_error.empty())
    out += fmt::format("impair: last send error: {}\n", s.last_send_error);
  return out;
}

std::string impairment_stats_json(const ImpairmentStats& s, const ImpairmentOptions& o,
                                  const Endpoint& listen, const Endpoint& forward, double elapsed_s,
                                  bool running) {
  const json j{{"listen", listen.to_string()},
               {"forward", forward.to_string()},
               {"running", running},
               {"elapsed_s", elapsed_s},
               {"config",
                {{"up", direction_json(o.up)},
                 {"down", direction_json(o.down)},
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
               {"lateness", lateness_json(s)}};
  return j.dump(2) + "\n";
}

ImpairmentProxyResult run_impairment_proxy(const ImpairmentProxyOptions& options,
                                           const std::atomic<bool>* stop, common::LogSink* log) {
  if (auto m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  if (options.raise_descriptor_limit) raise_descriptor_limit(options.impairment.max_clients);
  ProxyRun run(options, stop, log);
  return run.run();
}

}  // namespace chronoscan::net
