// The foreground relay of `chronoscan sync impair`: an ImpairmentProxy (impairment.hpp) run
// until stopped or for a duration, with its counters rewritten to a JSON file once a second
// and a summary at the end. The library never prints: the listening address is handed to
// `on_listening` once bound, warnings go to a common::LogSink, the summary is returned text.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "chronoscan/common/log.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/impairment.hpp"

namespace chronoscan::net {

struct ImpairmentProxyOptions {
  Endpoint listen;                     ///< receive clients here (port 0: an ephemeral port)
  Endpoint forward;                    ///< the server relayed to (a specific address, port != 0)
  ImpairmentOptions impairment;        ///< delays, loss, duplication, reordering, seed
  double duration_s = 0;               ///< s; stop after this long (0: until *stop)
  std::string stats_json;              ///< counters as JSON, rewritten once a second ("" = none)
  bool raise_descriptor_limit = true;  ///< raise RLIMIT_NOFILE for max_clients sockets
  /// Called once the proxy is bound and its first stats file is written, before relaying
  /// starts (the CLI prints the "relaying ..." line here).
  std::function<void(const Endpoint& listen, const Endpoint& forward)> on_listening;
  /// "" when valid; otherwise the first problem, naming the field.
  std::string validate() const;
};

struct ImpairmentProxyResult {
  ImpairmentStats stats;  ///< the final counters
  double elapsed_s = 0;   ///< s, from binding to the end of the relay
  /// Why the relay stopped early: a receive failure or an unwritable stats file ("" =
  /// stopped as asked). The final stats file is written only when this is empty.
  std::string failure;
  /// The "impair: ..." summary lines (each ending in '\n').
  std::string summary() const;
};

/// Runs the relay until `*stop` (may be nullptr) is set or duration_s has passed. Throws
/// std::invalid_argument for invalid options (the message names the field) and
/// std::runtime_error when the socket or the first stats file cannot be set up.
ImpairmentProxyResult run_impairment_proxy(const ImpairmentProxyOptions& options,
                                           const std::atomic<bool>* stop,
                                           common::LogSink* log = nullptr);

/// The stats file's content (a JSON object, indented by 2).
std::string impairment_stats_json(const ImpairmentStats& stats, const ImpairmentOptions& options,
                                  const Endpoint& listen, const Endpoint& forward, double elapsed_s,
                                  bool running);

}  // namespace chronoscan::net
