#include "chronoscan/net/clock_source.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "chronoscan/common/os_error.hpp"
#include "chronoscan/common/text.hpp"

namespace chronoscan::net {

namespace {

constexpr double kMaxPpm = 0.5e6;
constexpr double kMaxMs = 1e12;    // ~31.7 years
constexpr double kMaxTimeS = 1e9;  // ~31.7 years

using common::os_error;

std::int64_t ms_to_ns(double ms) { return sync::detail::saturating_round(ms * 1e6); }
std::int64_t s_to_ns(double s) { return sync::detail::saturating_round(s * 1e9); }

/// Splits "A:B" into two numbers; `what` names B in messages ("MS", "PPM").
bool parse_pair(std::string_view spec, const char* what, double* first, double* second,
                std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error != nullptr) {
      *error = "expected S:" + std::string(what) + " (seconds after start, a colon, " +
               (std::string(what) == "MS" ? "milliseconds" : "PPM") + "), got '" +
               std::string(spec) + "': " + why;
    }
    return false;
  };
  const auto colon = spec.find(':');
  if (colon == std::string_view::npos) return fail("no ':'");
  if (spec.find(':', colon + 1) != std::string_view::npos) return fail("more than one ':'");
  const auto a = common::parse_double(spec.substr(0, colon));
  if (!a) return fail("the time is not a finite number");
  const auto b = common::parse_double(spec.substr(colon + 1));
  if (!b) return fail(std::string("the ") + what + " value is not a finite number");
  if (*a < 0 || *a > kMaxTimeS) return fail("the time must lie in [0, 1e9] s");
  *first = *a;
  *second = *b;
  return true;
}

}  // namespace

std::optional<ServerClockKind> parse_server_clock(std::string_view name) {
  for (auto k : {ServerClockKind::kRealtime, ServerClockKind::kTai, ServerClockKind::kMonotonic,
                 ServerClockKind::kMonotonicRaw, ServerClockKind::kBoottime}) {
    if (name == to_string(k)) return k;
  }
  return std::nullopt;
}

std::string_view to_string(ServerClockKind kind) {
  switch (kind) {
    case ServerClockKind::kRealtime:
      return "realtime";
    case ServerClockKind::kTai:
      return "tai";
    case ServerClockKind::kMonotonic:
      return "monotonic";
    case ServerClockKind::kMonotonicRaw:
      return "monotonic-raw";
    case ServerClockKind::kBoottime:
      return "boottime";
  }
  return "realtime";
}

clockid_t clock_id(ServerClockKind kind) {
  switch (kind) {
    case ServerClockKind::kRealtime:
      return CLOCK_REALTIME;
    case ServerClockKind::kTai:
      return CLOCK_TAI;
    case ServerClockKind::kMonotonic:
      return CLOCK_MONOTONIC;
    case ServerClockKind::kMonotonicRaw:
      return CLOCK_MONOTONIC_RAW;
    case ServerClockKind::kBoottime:
      return CLOCK_BOOTTIME;
  }
  return CLOCK_REALTIME;
}

std::int64_t read_clock_ns(clockid_t id) {
  timespec ts{};
  if (::clock_gettime(id, &ts) != 0) {
    const int err = errno;
    throw std::runtime_error("clock_gettime(clock " + std::to_string(static_cast<long>(id)) +
                             "): " + os_error(err));
  }
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string ClockEmulation::validate() const {
  auto finite = [](double x) { return std::isfinite(x); };
  if (!finite(skew_ppm) || std::fabs(skew_ppm) > kMaxPpm) {
    return "emulated skew must be finite and within +-0.5e6 PPM";
  }
  if (!finite(offset_ms) || std::fabs(offset_ms) > kMaxMs) {
    return "emulated offset must be finite and within +-1e12 ms";
  }
  if (n_steps > kMaxEvents) return "at most 8 emulated steps";
  if (n_skew_changes > kMaxEvents) return "at most 8 emulated skew changes";
  if (start_raw_ns < 0) return "emulation start must be >= 0";
  for (std::size_t i = 0; i < n_steps; ++i) {
    const auto& s = steps[i];
    if (!finite(s.at_s) || s.at_s < 0 || s.at_s > kMaxTimeS) {
      return "emulated step times must lie in [0, 1e9] s";
    }
    if (!finite(s.ms) || std::fabs(s.ms) > kMaxMs) {
      return "emulated steps must be finite and within +-1e12 ms";
    }
  }
  for (std::size_t i = 0; i < n_skew_changes; ++i) {
    const auto& c = skew_changes[i];
    if (!finite(c.at_s) || c.at_s < 0 || c.at_s > kMaxTimeS) {
      return "emulated skew change times must lie in [0, 1e9] s";
    }
    if (!finite(c.ppm)) return "emulated skew changes must be finite";
  }
  // The rate just after each change time, with every change up to that time applied.
  for (std::size_t i = 0; i < n_skew_changes; ++i) {
    double rate = skew_ppm;
    for (std::size_t j = 0; j < n_skew_changes; ++j) {
      if (skew_changes[j].at_s <= skew_changes[i].at_s) rate += skew_changes[j].ppm;
    }
    if (std::fabs(rate) > kMaxPpm) {
      return "the emulated rate after each skew change must stay within +-0.5e6 PPM";
    }
  }
  return {};
}

std::optional<ClockEmulation::Step> ClockEmulation::parse_step(std::string_view spec,
                                                               std::string* error) {
  double at = 0;
  double ms = 0;
  if (!parse_pair(spec, "MS", &at, &ms, error)) return std::nullopt;
  if (std::fabs(ms) > kMaxMs) {
    if (error != nullptr) *error = "step '" + std::string(spec) + "': must be within +-1e12 ms";
    return std::nullopt;
  }
  return Step{at, ms};
}

std::optional<ClockEmulation::SkewChange> ClockEmulation::parse_skew_change(std::string_view spec,
                                                                            std::string* error) {
  double at = 0;
  double ppm = 0;
  if (!parse_pair(spec, "PPM", &at, &ppm, error)) return std::nullopt;
  if (std::fabs(ppm) > 2 * kMaxPpm) {
    if (error != nullptr) {
      *error = "skew change '" + std::string(spec) + "': must be within +-1e6 PPM";
    }
    return std::nullopt;
  }
  return SkewChange{at, ppm};
}

LocalClock::LocalClock(ClockEmulation emulation) : emulation_(emulation) {
  if (auto why = emulation_.validate(); !why.empty()) {
    throw std::invalid_argument("LocalClock: " + why);
  }
  if (!emulation_.enabled) return;
  if (emulation_.start_raw_ns == 0) emulation_.start_raw_ns = read_clock_ns(CLOCK_MONOTONIC_RAW);
  offset_ns_ = ms_to_ns(emulation_.offset_ms);
  for (std::size_t i = 0; i < emulation_.n_steps; ++i) {
    step_at_ns_[i] = s_to_ns(emulation_.steps[i].at_s);
    step_ns_[i] = ms_to_ns(emulation_.steps[i].ms);
  }
  for (std::size_t i = 0; i < emulation_.n_skew_changes; ++i) {
    change_at_ns_[i] = s_to_ns(emulation_.skew_changes[i].at_s);
  }
}

sync::ClientTime LocalClock::now() const { return from_raw(read_clock_ns(CLOCK_MONOTONIC_RAW)); }

sync::ClientTime LocalClock::from_raw(std::int64_t raw_ns) const {
  using sync::detail::saturating_add;
  if (!emulation_.enabled) return sync::ClientTime::from_ns(raw_ns);
  const std::int64_t e = sync::detail::saturating_sub(raw_ns, emulation_.start_raw_ns);
  std::int64_t local = saturating_add(raw_ns, offset_ns_);
  for (std::size_t i = 0; i < emulation_.n_steps; ++i) {
    if (e >= step_at_ns_[i]) local = saturating_add(local, step_ns_[i]);
  }
  // PPM * ns, divided by 1e6 once at the end: exact whenever the terms are integers.
  double rate_term = emulation_.skew_ppm * static_cast<double>(e);
  for (std::size_t i = 0; i < emulation_.n_skew_changes; ++i) {
    if (e > change_at_ns_[i]) {
      rate_term += emulation_.skew_changes[i].ppm * static_cast<double>(e - change_at_ns_[i]);
    }
  }
  return sync::ClientTime::from_ns(
      saturating_add(local, sync::detail::saturating_round(rate_term / 1e6)));
}

}  // namespace chronoscan::net
