// A Unix-domain query socket for tools and non-C++ clients (`chronoscan sync query`).
//
// Protocol: the client connects (SOCK_STREAM), sends one line, receives one line of JSON
// and the server closes the connection.
//
//   "status\n"             -> {"status": "synchronised", "valid": true, "skew": ...,
//                              "offset_s": ..., "error_bound_s": ..., "exchanges": ...,
//                              "upsets": ..., "local_now_ns": ..., "server_now_ns": ...,
//                              "error_bound_now_s": ..., "updated_local_ns": ...,
//                              "generation": ...}
//   "to_server <local_ns>\n" -> {"local_ns": ..., "server_ns": ..., "error_bound_s": ...,
//                                "status": "...", "valid": true}
//   "to_local <server_ns>\n" -> the same fields
//   anything else          -> {"error": "..."}
//
// offset_s and error_bound_s of "status" are tau and the bound at the latest update;
// error_bound_now_s is the bound at server_now_ns (what TimeClient::now_server reports).
// "status" is what TimeClient reports for the same snapshot at the same instant:
// effective_status() (shared_mapping.hpp), so "holdover" once no exchange has been used
// for the snapshot's holdover_after_ns.
// Numbers are integers or shortest round-trip decimals; a value that does not exist
// (no mapping yet, an unbounded error) is null. A trailing "\r" is accepted, and so is a
// last line without "\n" if the client shuts down its sending side.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "chronoscan/net/shared_mapping.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::net {

class QueryServer {
 public:
  /// Binds and listens on `path` (non-blocking). A stale socket file that no process
  /// listens on is unlinked and reused; a live one is refused (std::runtime_error), and so
  /// is a path that exists and is not a socket. Throws std::invalid_argument for an empty
  /// path or one too long for sockaddr_un, or empty functions; std::runtime_error naming
  /// the path and the OS error if the socket cannot be set up.
  ///
  /// `snapshot` and `local_now` are called from handle() only (on the caller's thread).
  QueryServer(std::string path, std::function<MappingSnapshot()> snapshot,
              std::function<sync::ClientTime()> local_now);
  /// Closes all connections and unlinks the socket file (if it is still this server's).
  ~QueryServer();

  QueryServer(const QueryServer&) = delete;
  QueryServer& operator=(const QueryServer&) = delete;

  /// One descriptor to poll for readability: it becomes readable when a connection is
  /// pending, a client has sent data or can take the rest of a reply, or a slow client's
  /// time is up. (It is an epoll descriptor covering the listening socket, the open
  /// connections and a timer.)
  int fd() const;

  /// Accepts and serves what is ready, without ever waiting. A connection that has not
  /// completed its exchange ~10 ms after it was accepted is dropped; at most 64 are open
  /// at once (more wait in the listen backlog). Malformed requests get {"error": "..."}.
  /// Never throws on client misbehaviour; exceptions from the callbacks propagate.
  void handle();

  const std::string& path() const;
  /// Connections open right now (for tests and statistics).
  std::size_t open_connections() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Client helper: connects to `path`, sends `request` (a "\n" is appended if missing) and
/// returns the reply line without its "\n". Waits at most `timeout_ms` in all. On failure
/// returns nullopt and, if `error` is not null, a message naming the path.
std::optional<std::string> query_socket(const std::string& path, std::string_view request,
                                        int timeout_ms, std::string* error);

/// The JSON replies, exposed for tests and for the daemon's other outputs.
/// `local_now` is the daemon's local clock now (for the status, see effective_status).
std::string query_status_json(const MappingSnapshot& snapshot, sync::ClientTime local_now);
std::string query_to_server_json(const MappingSnapshot& snapshot, sync::ClientTime local,
                                 sync::ClientTime local_now);
std::string query_to_local_json(const MappingSnapshot& snapshot, sync::ServerTime server,
                                sync::ClientTime local_now);
/// The reply to one request line (without its "\n"); never throws on bad input.
std::string query_reply(std::string_view request, const MappingSnapshot& snapshot,
                        sync::ClientTime local_now);
/// `text` as a JSON string literal, quotes included (invalid UTF-8 becomes U+FFFD).
std::string json_quote(std::string_view text);

}  // namespace chronoscan::net
