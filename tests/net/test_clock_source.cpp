#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/net/clock_source.hpp"

namespace cn = chronoscan::net;

namespace {

cn::ClockEmulation emulation(double skew_ppm, double offset_ms,
                             std::vector<cn::ClockEmulation::Step> steps = {},
                             std::vector<cn::ClockEmulation::SkewChange> changes = {},
                             std::int64_t start = 5'000'000'000) {
  cn::ClockEmulation e;
  e.enabled = true;
  e.skew_ppm = skew_ppm;
  e.offset_ms = offset_ms;
  for (const auto& s : steps) e.steps[e.n_steps++] = s;
  for (const auto& c : changes) e.skew_changes[e.n_skew_changes++] = c;
  e.start_raw_ns = start;
  return e;
}

/// The closed form, in exact integer arithmetic, for whole-PPM rates and times that are
/// whole milliseconds: ppm * e_ns / 1e6 = ppm * e_ms exactly.
std::int64_t reference_local(const cn::ClockEmulation& e, std::int64_t raw) {
  using I = __int128;
  if (!e.enabled) return raw;
  const I elapsed = I(raw) - e.start_raw_ns;
  EXPECT_EQ(elapsed % 1'000'000, 0) << "reference needs whole milliseconds";
  const I elapsed_ms = elapsed / 1'000'000;
  I local = I(raw) + I(std::llround(e.offset_ms * 1e6));
  local += I(std::llround(e.skew_ppm)) * elapsed_ms;
  for (std::size_t i = 0; i < e.n_steps; ++i) {
    if (elapsed >= I(std::llround(e.steps[i].at_s * 1e9))) {
      local += I(std::llround(e.steps[i].ms * 1e6));
    }
  }
  for (std::size_t i = 0; i < e.n_skew_changes; ++i) {
    const I at_ms = I(std::llround(e.skew_changes[i].at_s * 1e3));
    if (elapsed_ms > at_ms) local += I(std::llround(e.skew_changes[i].ppm)) * (elapsed_ms - at_ms);
  }
  return static_cast<std::int64_t>(local);
}

/// The same closed form in long double for arbitrary points (to ~1e-3 ns).
long double reference_local_ld(const cn::ClockEmulation& e, std::int64_t raw) {
  using L = long double;
  const L elapsed = L(raw - e.start_raw_ns);
  L local = L(raw) + L(e.offset_ms) * 1e6L + L(e.skew_ppm) * elapsed / 1e6L;
  for (std::size_t i = 0; i < e.n_steps; ++i) {
    if (elapsed >= L(e.steps[i].at_s) * 1e9L) local += L(e.steps[i].ms) * 1e6L;
  }
  for (std::size_t i = 0; i < e.n_skew_changes; ++i) {
    const L at = L(e.skew_changes[i].at_s) * 1e9L;
    if (elapsed > at) local += L(e.skew_changes[i].ppm) * (elapsed - at) / 1e6L;
  }
  return local;
}

}  // namespace

TEST(ServerClock, ParseAndNameRoundTrip) {
  const struct {
    const char* name;
    cn::ServerClockKind kind;
    clockid_t id;
  } cases[] = {
      {"realtime", cn::ServerClockKind::kRealtime, CLOCK_REALTIME},
      {"tai", cn::ServerClockKind::kTai, CLOCK_TAI},
      {"monotonic", cn::ServerClockKind::kMonotonic, CLOCK_MONOTONIC},
      {"monotonic-raw", cn::ServerClockKind::kMonotonicRaw, CLOCK_MONOTONIC_RAW},
      {"boottime", cn::ServerClockKind::kBoottime, CLOCK_BOOTTIME},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto parsed = cn::parse_server_clock(c.name);
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, c.kind);
    EXPECT_EQ(cn::to_string(c.kind), c.name);
    EXPECT_EQ(cn::clock_id(c.kind), c.id);
    EXPECT_GT(cn::read_clock_ns(c.id), 0);
  }
  for (const char* bad : {"", "REALTIME", "monotonic_raw", "realtime ", "utc", "raw"}) {
    EXPECT_FALSE(cn::parse_server_clock(bad).has_value()) << bad;
  }
}

TEST(ServerClock, ReadClockMatchesClockGettimeAndFailsLoudly) {
  timespec ts{};
  ASSERT_EQ(::clock_gettime(CLOCK_REALTIME, &ts), 0);
  const std::int64_t before = std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  const std::int64_t now = cn::read_clock_ns(CLOCK_REALTIME);
  EXPECT_GE(now, before);
  EXPECT_LT(now - before, 1'000'000'000);
  EXPECT_THROW(cn::read_clock_ns(static_cast<clockid_t>(12345)), std::runtime_error);
}

TEST(ClockEmulation, ExactAgainstClosedFormTable) {
  struct Case {
    const char* name;
    cn::ClockEmulation e;
  };
  const std::int64_t big_start = 1'000'000'000'000'000;  // ~11.6 days of uptime
  const Case cases[] = {
      {"offset only", emulation(0, 1000)},
      {"negative fractional offset", emulation(0, -2.5)},
      {"skew", emulation(50, 0)},
      {"negative skew and offset", emulation(-100, -7)},
      {"large skew", emulation(400'000, 3)},
      {"steps", emulation(0, 0, {{30, 8}, {60, -3}})},
      {"sub-ms step", emulation(0, 0, {{1.5, 0.000001}})},
      {"skew changes", emulation(0, 0, {}, {{10, 50}, {20, -20}})},
      {"everything", emulation(25, 12, {{5, -1}, {30, 8}, {7.25, 2}},
                               {{10, 50}, {20, -20}, {0, 3}, {3600, 1}}, big_start)},
      {"unordered events", emulation(-3, 0, {{60, 1}, {30, 2}}, {{20, 5}, {10, -5}})},
  };
  const std::int64_t elapsed_ms[] = {
      0,      1,      999,    5'000,  7'250,     9'999,     10'000,     10'001,          20'000,
      29'999, 30'000, 59'999, 60'000, 3'600'000, 3'600'001, 86'400'000, 7 * 86'400'000LL};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    ASSERT_EQ(c.e.validate(), "");
    const cn::LocalClock clock(c.e);
    for (const std::int64_t ms : elapsed_ms) {
      const std::int64_t raw = c.e.start_raw_ns + ms * 1'000'000;
      EXPECT_EQ(clock.from_raw(raw).ns(), reference_local(c.e, raw)) << "at " << ms << " ms";
    }
    // Before the start the initial line extends backwards (no events apply).
    const std::int64_t raw = c.e.start_raw_ns - 2'000'000'000;
    EXPECT_EQ(clock.from_raw(raw).ns(),
              raw + std::llround(c.e.offset_ms * 1e6) - std::llround(c.e.skew_ppm) * 2000);
  }
}

TEST(ClockEmulation, ArbitraryPointsWithinOneNanosecond) {
  const auto e = emulation(12.345, 0.123456, {{1.000000001, 0.5}}, {{2.5, -7.75}, {3.1, 0.01}});
  ASSERT_EQ(e.validate(), "");
  const cn::LocalClock clock(e);
  for (std::int64_t raw = e.start_raw_ns - 1'000'000'007; raw < e.start_raw_ns + 10'000'000'000;
       raw += 123'456'789) {
    const long double expected = reference_local_ld(e, raw);
    EXPECT_LE(std::fabs(static_cast<long double>(clock.from_raw(raw).ns()) - expected), 0.51L)
        << raw;
  }
}

TEST(ClockEmulation, StepsAtTheirTimeExactlyAndNowhereElse) {
  const auto e = emulation(10, 0, {{30, 8}, {45, -20}}, {{40, 100}});
  const cn::LocalClock clock(e);
  const std::int64_t at = e.start_raw_ns + 30'000'000'000;
  // The step applies from its own nanosecond on.
  EXPECT_EQ((clock.from_raw(at) - clock.from_raw(at - 1)).count(), 1 + 8'000'000);
  // Everywhere else the clock advances by 1 ns per ns, give or take the rate's rounding.
  for (const std::int64_t t : {e.start_raw_ns, at + 1, e.start_raw_ns + 40'000'000'000,
                               e.start_raw_ns + 40'000'000'001, e.start_raw_ns + 44'000'000'000}) {
    const auto d = (clock.from_raw(t + 1) - clock.from_raw(t)).count();
    EXPECT_GE(d, 0) << t;
    EXPECT_LE(d, 2) << t;
  }
  const std::int64_t back = e.start_raw_ns + 45'000'000'000;
  EXPECT_EQ((clock.from_raw(back) - clock.from_raw(back - 1)).count(), 1 - 20'000'000);
  // A skew change bends the line without a jump: the rate after it is 110 PPM.
  const std::int64_t change = e.start_raw_ns + 40'000'000'000;
  EXPECT_EQ((clock.from_raw(change + 1'000'000'000) - clock.from_raw(change)).count(),
            1'000'000'000 + 110'000);
  EXPECT_EQ((clock.from_raw(change) - clock.from_raw(change - 1'000'000'000)).count(),
            1'000'000'000 + 10'000);
}

TEST(ClockEmulation, DisabledIsTheIdentity) {
  auto e = emulation(100, 1000, {{1, 5}}, {{1, 5}});
  e.enabled = false;
  const cn::LocalClock clock(e);
  for (const std::int64_t raw : {std::int64_t{0}, std::int64_t{1}, e.start_raw_ns + 10'000'000'000,
                                 std::numeric_limits<std::int64_t>::max()}) {
    EXPECT_EQ(clock.from_raw(raw).ns(), raw);
  }
  const cn::LocalClock plain;
  EXPECT_FALSE(plain.emulation().enabled);
  const std::int64_t before = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  const std::int64_t now = plain.now().ns();
  const std::int64_t after = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  EXPECT_LE(before, now);
  EXPECT_LE(now, after);
}

TEST(ClockEmulation, SaturatesInsteadOfOverflowing) {
  const auto e = emulation(0, 1e12, {{0, 1e12}}, {}, 1);
  const cn::LocalClock clock(e);
  EXPECT_EQ(clock.from_raw(std::numeric_limits<std::int64_t>::max()).ns(),
            std::numeric_limits<std::int64_t>::max());
  const auto n = emulation(400'000, -1e12, {}, {}, 0x7000000000000000);
  const cn::LocalClock negative(n);
  EXPECT_EQ(negative.from_raw(std::numeric_limits<std::int64_t>::min()).ns(),
            std::numeric_limits<std::int64_t>::min());
}

TEST(LocalClock, NowFollowsTheRawClockAndFillsInTheStart) {
  auto e = emulation(200, 1000, {}, {}, 0);
  const std::int64_t before = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  const cn::LocalClock clock(e);
  const std::int64_t after = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  ASSERT_GE(clock.emulation().start_raw_ns, before);
  ASSERT_LE(clock.emulation().start_raw_ns, after);
  const std::int64_t raw0 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  const std::int64_t local = clock.now().ns();
  const std::int64_t raw1 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  EXPECT_GE(local, clock.from_raw(raw0).ns());
  EXPECT_LE(local, clock.from_raw(raw1).ns());
  EXPECT_NEAR(static_cast<double>(local - raw0), 1e9, 1e7);
  // Without steps the emulated clock never goes backwards.
  std::int64_t last = clock.now().ns();
  for (int i = 0; i < 10000; ++i) {
    const std::int64_t t = clock.now().ns();
    ASSERT_GE(t, last);
    last = t;
  }
}

TEST(LocalClock, RejectsInvalidEmulation) {
  auto e = emulation(600'000, 0);
  EXPECT_THROW(cn::LocalClock{e}, std::invalid_argument);
  e.enabled = false;  // checked either way: a disabled emulation may be enabled later
  EXPECT_THROW(cn::LocalClock{e}, std::invalid_argument);
}

TEST(ClockEmulation, Validate) {
  EXPECT_EQ(cn::ClockEmulation{}.validate(), "");
  EXPECT_EQ(emulation(500'000, 0).validate(), "");
  EXPECT_EQ(emulation(-500'000, 0).validate(), "");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::pair<const char*, cn::ClockEmulation>> bad = {
      {"skew", emulation(500'001, 0)},
      {"skew", emulation(nan, 0)},
      {"offset", emulation(0, inf)},
      {"offset", emulation(0, 2e12)},
      {"step time", emulation(0, 0, {{-1, 1}})},
      {"step time", emulation(0, 0, {{nan, 1}})},
      {"step time", emulation(0, 0, {{2e9, 1}})},
      {"step", emulation(0, 0, {{1, inf}})},
      {"skew change time", emulation(0, 0, {}, {{-0.5, 1}})},
      {"skew change", emulation(0, 0, {}, {{1, nan}})},
      // The rate after each change counts, in time order (not in array order).
      {"rate", emulation(400'000, 0, {}, {{20, -300'000}, {10, 200'000}})},
      {"start", emulation(0, 0, {}, {}, -1)},
  };
  auto too_many = emulation(0, 0);
  too_many.n_steps = 9;
  bad.emplace_back("steps", too_many);
  too_many = emulation(0, 0);
  too_many.n_skew_changes = 9;
  bad.emplace_back("skew changes", too_many);
  for (const auto& [what, e] : bad) EXPECT_NE(e.validate(), "") << what;
  // The same changes in the other time order stay within bounds all along.
  EXPECT_EQ(emulation(400'000, 0, {}, {{10, -300'000}, {20, 200'000}}).validate(), "");
}

TEST(ClockEmulation, ParseStep) {
  std::string error;
  auto s = cn::ClockEmulation::parse_step("30:8", &error);
  ASSERT_TRUE(s.has_value()) << error;
  EXPECT_EQ(s->at_s, 30);
  EXPECT_EQ(s->ms, 8);
  s = cn::ClockEmulation::parse_step("0.5:-1.25", &error);
  ASSERT_TRUE(s.has_value()) << error;
  EXPECT_EQ(s->at_s, 0.5);
  EXPECT_EQ(s->ms, -1.25);
  s = cn::ClockEmulation::parse_step("1e2:+3e-3", &error);
  ASSERT_TRUE(s.has_value()) << error;
  EXPECT_EQ(s->at_s, 100);
  EXPECT_EQ(s->ms, 0.003);
  for (const char* bad : {"", "30", "30:", ":8", "30:8:1", "a:1", "1:b", "-1:5", "nan:1", "1:inf",
                          " 30:8", "30 :8", "30:8 ", "++1:2", "1:2e13", "2e9:1"}) {
    error.clear();
    EXPECT_FALSE(cn::ClockEmulation::parse_step(bad, &error).has_value()) << bad;
    EXPECT_NE(error, "") << bad;
  }
  EXPECT_FALSE(cn::ClockEmulation::parse_step("x", nullptr).has_value());
}

TEST(ClockEmulation, ParseSkewChange) {
  std::string error;
  auto c = cn::ClockEmulation::parse_skew_change("60:50", &error);
  ASSERT_TRUE(c.has_value()) << error;
  EXPECT_EQ(c->at_s, 60);
  EXPECT_EQ(c->ppm, 50);
  c = cn::ClockEmulation::parse_skew_change("0:-0.25", &error);
  ASSERT_TRUE(c.has_value()) << error;
  EXPECT_EQ(c->ppm, -0.25);
  for (const char* bad : {"60", "60:", "60:x", "-5:1", "1:1e7", "1:50ppm", "1;50"}) {
    error.clear();
    EXPECT_FALSE(cn::ClockEmulation::parse_skew_change(bad, &error).has_value()) << bad;
    EXPECT_NE(error.find(bad), std::string::npos) << error;
  }
}
