// The foreground loops of `chronoscan sync serve|client|query|restamp|loadgen` as library
// calls: each takes the module's own Options, reports its log lines to a common::LogSink
// (the CLI prefixes them with "chronoscan: " on stderr) and returns its figures.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/common/log.hpp"
#include "chronoscan/net/load_generator.hpp"
#include "chronoscan/net/sync_client.hpp"
#include "chronoscan/net/time_client.hpp"
#include "chronoscan/net/time_server.hpp"

namespace chronoscan::net {

/// The address `sync serve` answers on when none is given (IPv4 and IPv6).
inline constexpr const char* kDefaultListen = "[::]:12300";

struct TimeServerDaemonOptions {
  TimeServerOptions server;  ///< listen empty: kDefaultListen
  std::string status_json;   ///< statistics, rewritten atomically every second ("" = none)
  double duration_s = 0;     ///< s; stop after this long (0 = until *stop)
  std::string validate() const;
};

/// Serves until `*stop` (may be nullptr) is set or the duration has passed; logs what it
/// serves on and, at the end, its counters. Throws std::invalid_argument for invalid
/// options, std::runtime_error when a socket or the status file fails.
ServerStats run_time_server_daemon(const TimeServerDaemonOptions& options,
                                   const std::atomic<bool>* stop, common::LogSink* log);
/// The two "stopped: ..." / "policy: ..." log lines for a server's final counters.
std::vector<std::string> server_summary_lines(const ServerStats& s);

/// Polls until `*stop` (may be nullptr) is set or options.duration_s has passed; logs the
/// start, the client's events (when options.on_event is empty) and the final counters.
SyncClientStats run_sync_client_daemon(const SyncClientOptions& options,
                                       const std::atomic<bool>* stop, common::LogSink* log);
/// The name table of SyncProtocol: "native", "ntp".
std::string_view to_string(SyncProtocol p);
std::optional<SyncProtocol> parse_sync_protocol(std::string_view name);

struct MappingQueryOptions {
  std::string socket_path;                         ///< ask the daemon over this socket ("" = no)
  std::string mapping_path = kDefaultMappingPath;  ///< else read its mapping file
  std::vector<uid_t> trusted_uids;                 ///< besides root and the caller
  std::string to_server_s;       ///< convert this local time (seconds, exact text) to server time
  std::string to_local_s;        ///< ... or this server time to local time
  int socket_timeout_ms = 2000;  ///< ms
};

struct MappingQueryResult {
  bool from_socket = false;  ///< `reply` is the daemon's answer, printed as it is
  std::string reply;
  std::string json;  ///< the mapping read from the file: one JSON object
  std::string text;  ///< ... and as "key: value" lines
};

/// Throws std::invalid_argument for an unparsable time (naming the field) and
/// std::runtime_error when the daemon or its mapping cannot be reached.
MappingQueryResult query_mapping(const MappingQueryOptions& options);

struct RestampOptions {
  std::string input;      ///< CSV with a column of local (client clock) times in seconds
  std::string exchanges;  ///< the exchange log recorded alongside (`sync client --log-exchanges`)
  std::string column;     ///< the column converted
  std::string out;        ///< the input plus <column>_server and <column>_error_bound
};

struct RestampResult {
  std::size_t rows = 0, segments_fitted = 0, exchanges = 0;
};

/// Fits an OfflineMapping on every exchange (MaxSep per stretch between upsets) and
/// writes the converted CSV atomically. Throws std::runtime_error naming file and line.
RestampResult restamp_csv(const RestampOptions& options);

/// The one-line report of `sync loadgen`.
std::string load_summary(const LoadOptions& options, const LoadReport& report);

}  // namespace chronoscan::net
