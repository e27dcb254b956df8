// The clocks of the time service: the server's served clock (any POSIX clock) and the
// client's local time base (CLOCK_MONOTONIC_RAW, optionally put through a known
// transform so that tests can give the client a clock with offset, skew, steps and
// frequency changes of their choosing).
#pragma once

#include <time.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "chronoscan/sync/time.hpp"

namespace chronoscan::net {

/// The clock a time server serves.
enum class ServerClockKind { kRealtime, kTai, kMonotonic, kMonotonicRaw, kBoottime };

/// "realtime", "tai", "monotonic", "monotonic-raw", "boottime"; nullopt otherwise.
std::optional<ServerClockKind> parse_server_clock(std::string_view name);
/// The name parse_server_clock() accepts.
std::string_view to_string(ServerClockKind kind);
/// CLOCK_REALTIME, CLOCK_TAI, CLOCK_MONOTONIC, CLOCK_MONOTONIC_RAW, CLOCK_BOOTTIME.
clockid_t clock_id(ServerClockKind kind);

/// clock_gettime(id) in ns. Throws std::runtime_error naming the clock and the OS error.
std::int64_t read_clock_ns(clockid_t id);

/// The client's local time base: CLOCK_MONOTONIC_RAW, optionally transformed for tests.
/// With e = raw - start_raw_ns (ns since the daemon started) the local reading is
///
///   local(raw) = raw + offset + skew * e
///              + sum over steps with e >= at:          step
///              + sum over skew changes with e > at:    ppm * (e - at)
///
/// i.e. sync::ClockScenario::offset_at() with the emulated clock as the client and
/// CLOCK_MONOTONIC_RAW as true time. A skew change adds to the rate from its time on (the
/// rates accumulate), so the clock is continuous there; it steps only at the steps.
/// Offsets, steps and times are rounded to whole ns once (exact integer arithmetic for
/// them); the rate terms are summed in double and rounded once, so that at e where
/// ppm * e / 1e6 is an integer the result is exact.
///
/// Fixed size and trivially copyable: this struct is published in shared memory.
struct ClockEmulation {
  bool enabled = false;
  double skew_ppm = 0;   ///< initial rate error, PPM (1 = the local clock gains 1 us/s)
  double offset_ms = 0;  ///< local - raw at start, ms

  struct Step {
    double at_s;  ///< seconds after start (raw time)
    double ms;    ///< jump of the local clock, ms (any sign)
  };
  struct SkewChange {
    double at_s;  ///< seconds after start (raw time)
    double ppm;   ///< change of the rate from then on, PPM (adds to skew_ppm)
  };
  static constexpr std::size_t kMaxEvents = 8;

  std::array<Step, kMaxEvents> steps{};
  std::size_t n_steps = 0;
  std::array<SkewChange, kMaxEvents> skew_changes{};
  std::size_t n_skew_changes = 0;
  /// The CLOCK_MONOTONIC_RAW reading when the daemon started (LocalClock fills in the
  /// current reading if this is 0 and emulation is enabled).
  std::int64_t start_raw_ns = 0;

  /// Why these settings cannot be used ("" when they can): all values finite, every rate
  /// (the initial one and the one after each skew change) within +-0.5e6 PPM, offsets and
  /// steps within +-1e12 ms, times in [0, 1e9] s, counts <= kMaxEvents, start >= 0.
  /// Settings are checked whether or not `enabled` is set.
  std::string validate() const;

  /// Parses "S:MS" (`--emulate-step-at 30:8`: at 30 s the clock jumps by +8 ms). On
  /// failure returns nullopt and, if `error` is not null, says why.
  static std::optional<Step> parse_step(std::string_view spec, std::string* error);
  /// Parses "S:PPM" (`--emulate-skew-change-at 60:50`: from 60 s the rate is 50 PPM higher).
  static std::optional<SkewChange> parse_skew_change(std::string_view spec, std::string* error);
};

/// The local clock of the client daemon and of applications (see ClockEmulation).
/// Immutable after construction, so const methods may be called from any thread.
class LocalClock {
 public:
  /// Throws std::invalid_argument if `emulation` does not validate. If emulation is
  /// enabled and start_raw_ns is 0, the current CLOCK_MONOTONIC_RAW reading becomes the
  /// start (emulation() then shows it, for publishing).
  explicit LocalClock(ClockEmulation emulation = {});

  /// The local reading now.
  sync::ClientTime now() const;
  /// The local reading for a raw CLOCK_MONOTONIC_RAW value (for converting kernel
  /// timestamps). The identity when emulation is disabled.
  sync::ClientTime from_raw(std::int64_t raw_ns) const;
  const ClockEmulation& emulation() const { return emulation_; }

 private:
  ClockEmulation emulation_;
  // Precomputed in whole ns.
  std::int64_t offset_ns_ = 0;
  std::array<std::int64_t, ClockEmulation::kMaxEvents> step_at_ns_{};
  std::array<std::int64_t, ClockEmulation::kMaxEvents> step_ns_{};
  std::array<std::int64_t, ClockEmulation::kMaxEvents> change_at_ns_{};
};

}  // namespace chronoscan::net
