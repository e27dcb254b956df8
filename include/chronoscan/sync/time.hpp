// Clock readings as strong types.
//
// Representation (documented choice, see docs/time-representation.md): every clock
// reading is a signed 64-bit count of nanoseconds on *its own* clock. One nanosecond
// over a day of uptime is a relative resolution of 1.2e-14, over a year 3.2e-17, and
// the range is +-292 years, so a CLOCK_REALTIME reading since 1970 fits with room to
// spare. All geometry on readings (convex hulls, the MaxSep search) is done on exact
// integer differences, with 128-bit products, so no rounding ever enters a hull
// decision; only the final slope of a fitted line is a double.
//
// A ClientTime and a ServerTime never convert into each other, nor into double,
// implicitly. Crossing clocks is a named operation (offset_between) and turning a
// reading into seconds is an explicit to_seconds().
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace chronoscan::sync {

/// A span of time on one clock, in integer nanoseconds.
using Duration = std::chrono::duration<std::int64_t, std::nano>;

namespace detail {
/// int64 addition and subtraction that saturate instead of overflowing (readings from
/// hostile input must never be undefined behaviour).
constexpr std::int64_t saturating_add(std::int64_t a, std::int64_t b) {
  std::int64_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) {
    return b > 0 ? std::numeric_limits<std::int64_t>::max()
                 : std::numeric_limits<std::int64_t>::min();
  }
  return r;
}
constexpr std::int64_t saturating_sub(std::int64_t a, std::int64_t b) {
  std::int64_t r = 0;
  if (__builtin_sub_overflow(a, b, &r)) {
    return b < 0 ? std::numeric_limits<std::int64_t>::max()
                 : std::numeric_limits<std::int64_t>::min();
  }
  return r;
}
/// Nearest int64 to x, saturating at the ends of the range (0 for NaN).
inline std::int64_t saturating_round(double x) {
  if (!(x == x)) return 0;
  if (x >= 9.2233720368547748e18) return std::numeric_limits<std::int64_t>::max();
  if (x <= -9.2233720368547748e18) return std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(std::llround(x));
}
}  // namespace detail

/// A reading of one particular clock, `Tag` naming which (ClientClock, ServerClock).
/// Arithmetic saturates at the ends of the int64 range (+-292 years) rather than wrap.
template <class Tag>
class ClockTime {
 public:
  constexpr ClockTime() = default;
  constexpr explicit ClockTime(Duration since_epoch) : ns_(since_epoch.count()) {}

  static constexpr ClockTime from_ns(std::int64_t ns) { return ClockTime(Duration(ns)); }
  /// Nearest nanosecond to `seconds` (a double has ~0.2 us resolution at 1.7e9 s:
  /// prefer parse_seconds() for text input).
  static ClockTime from_seconds(double seconds);

  constexpr std::int64_t ns() const { return ns_; }
  constexpr Duration since_epoch() const { return Duration(ns_); }
  double to_seconds() const { return static_cast<double>(ns_) * 1e-9; }

  constexpr ClockTime& operator+=(Duration d) {
    ns_ = detail::saturating_add(ns_, d.count());
    return *this;
  }
  constexpr ClockTime& operator-=(Duration d) {
    ns_ = detail::saturating_sub(ns_, d.count());
    return *this;
  }
  friend constexpr ClockTime operator+(ClockTime t, Duration d) { return t += d; }
  friend constexpr ClockTime operator-(ClockTime t, Duration d) { return t -= d; }
  friend constexpr Duration operator-(ClockTime a, ClockTime b) {
    return Duration(detail::saturating_sub(a.ns_, b.ns_));
  }

  friend constexpr bool operator==(ClockTime a, ClockTime b) { return a.ns_ == b.ns_; }
  friend constexpr bool operator!=(ClockTime a, ClockTime b) { return a.ns_ != b.ns_; }
  friend constexpr bool operator<(ClockTime a, ClockTime b) { return a.ns_ < b.ns_; }
  friend constexpr bool operator<=(ClockTime a, ClockTime b) { return a.ns_ <= b.ns_; }
  friend constexpr bool operator>(ClockTime a, ClockTime b) { return a.ns_ > b.ns_; }
  friend constexpr bool operator>=(ClockTime a, ClockTime b) { return a.ns_ >= b.ns_; }

 private:
  std::int64_t ns_ = 0;
};

struct ClientClock {};
struct ServerClock {};
/// A reading of the client's (local) clock, C_c in the thesis.
using ClientTime = ClockTime<ClientClock>;
/// A reading of the server's (reference) clock, C_s = t in the thesis.
using ServerTime = ClockTime<ServerClock>;

/// The offset tau = C_c - C_s (Eq. 6.1) between a client and a server reading, in ns.
/// This is the one sanctioned place where readings of the two clocks meet.
constexpr Duration offset_between(ClientTime client, ServerTime server) {
  return Duration(detail::saturating_sub(client.ns(), server.ns()));
}

/// One two-way exchange (Figure 6.1): client send t0, server receive t1, server send
/// t2, client receive t3, each read on the clock that took it.
struct Exchange {
  ClientTime client_send;  ///< t0 on the client clock
  ServerTime server_recv;  ///< t1 on the server clock
  ServerTime server_send;  ///< t2 on the server clock
  ClientTime client_recv;  ///< t3 on the client clock

  /// Lower bound on the offset at server_recv, Eq. (6.4).
  constexpr Duration lower_bound() const { return offset_between(client_send, server_recv); }
  /// Upper bound on the offset at server_send, Eq. (6.7).
  constexpr Duration upper_bound() const { return offset_between(client_recv, server_send); }
  /// Round-trip network time (t3 - t0) - (t2 - t1); the server's turnaround is excluded.
  constexpr Duration round_trip() const {
    return Duration(detail::saturating_sub((client_recv - client_send).count(),
                                           (server_send - server_recv).count()));
  }
};

/// Why an exchange cannot be used: the bounds must come from a causal exchange, and the
/// differences below must be representable. Returns an empty string when the exchange
/// is well formed; lower_bound(), upper_bound() and round_trip() require that.
std::string validate(const Exchange& e);

// ---------------------------------------------------------------------------------
// Text form of readings. Seconds are written and read as decimal strings, exactly, so
// that a CSV round trip of a CLOCK_REALTIME reading keeps every nanosecond.

/// Parses a decimal number of seconds ("1700000000.123456789", "-0.5", "12", "1e-3")
/// to the nearest nanosecond (ties away from zero). Returns nullopt on anything that
/// is not a finite number whose magnitude fits in int64 nanoseconds.
std::optional<std::int64_t> parse_seconds_ns(std::string_view text);

/// Formats integer nanoseconds as seconds with exactly nine decimals.
std::string format_seconds(std::int64_t ns);

template <class Tag>
ClockTime<Tag> ClockTime<Tag>::from_seconds(double seconds) {
  return ClockTime(Duration(detail::saturating_round(seconds * 1e9)));
}

}  // namespace chronoscan::sync
