// NTPv4 (RFC 5905): timestamp conversion across eras, a hand-built header, trailers
// (RFC 7822 extension fields, legacy MACs), the server reply and the client's check.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <iterator>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/net/ntp_packet.hpp"

namespace net = chronoscan::net;
using net::NtpError;
using net::NtpTimestamp;

namespace {

constexpr std::int64_t kSec = 1'000'000'000;
constexpr std::int64_t kYear = 31'556'952 * kSec;  // mean Gregorian year
constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kEra1Unix = 2'085'978'496;    // 2036-02-07 06:28:16 UTC: NTP era 1 begins
constexpr std::int64_t kNow = 1'710'633'808 * kSec;  // 2024-03-17, a pivot

std::int64_t saturating_add(std::int64_t a, std::int64_t b) {
  std::int64_t r = 0;
  if (__builtin_add_overflow(a, b, &r)) return b > 0 ? kMax : kMin;
  return r;
}

net::ParsedNtp parse_exact(const std::vector<std::uint8_t>& bytes) {
  // A heap buffer of exactly the packet's size: ASan reports any read past its end.
  std::unique_ptr<std::uint8_t[]> exact(new std::uint8_t[bytes.size() ? bytes.size() : 1]);
  std::copy(bytes.begin(), bytes.end(), exact.get());
  return net::parse_ntp(bytes.empty() ? nullptr : exact.get(), bytes.size());
}

std::vector<std::uint8_t> encode(const net::NtpPacket& p) {
  std::vector<std::uint8_t> out(net::kNtpHeaderSize);
  EXPECT_EQ(net::encode_ntp(p, out.data(), out.size()), net::kNtpHeaderSize);
  return out;
}

// ---- timestamps ------------------------------------------------------------------------

TEST(NtpTimestamp, KnownInstants) {
  struct Case {
    const char* name;
    std::int64_t unix_ns;
    std::uint32_t seconds, fraction;
  };
  const Case cases[] = {
      {"1900 (NTP prime epoch)", -2'208'988'800 * kSec, 0, 0},
      {"1968-01-01", -63'158'400 * kSec, 2'145'830'400u, 0},
      {"1970 (Unix epoch)", 0, 2'208'988'800u, 0},
      {"1970 + 0.5 s", kSec / 2, 2'208'988'800u, 0x80000000u},
      {"1970 + 1 ns", 1, 2'208'988'800u, 4},  // 4.29 -> 4
      {"1970 - 1 ns", -1, 2'208'988'799u, 4'294'967'292u},
      {"2036 rollover - 1 ns", kEra1Unix * kSec - 1, 0xFFFFFFFFu, 4'294'967'292u},
      {"2036 rollover (era 1)", kEra1Unix * kSec, 0, 0},
      {"2036 rollover + 1 s", kEra1Unix * kSec + kSec, 1, 0},
      {"2100-01-01 (era 1)", 4'102'444'800 * kSec, 2'016'466'304u, 0},
      {"2024-03-17", kNow + kSec / 4, 0xE9A0B1D0u, 0x40000000u},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto t = net::ntp_from_unix_ns(c.unix_ns);
    EXPECT_EQ(t.seconds, c.seconds);
    EXPECT_EQ(t.fraction, c.fraction);
    for (const std::int64_t offset : {std::int64_t{0}, 60 * kYear, -60 * kYear, kSec}) {
      const std::int64_t pivot = c.unix_ns + offset;
      EXPECT_EQ(net::unix_ns_from_ntp(t, pivot), c.unix_ns) << "pivot offset " << offset;
    }
  }
}

TEST(NtpTimestamp, EraChosenByThePivot) {
  const NtpTimestamp zero{0, 0};
  EXPECT_EQ(net::unix_ns_from_ntp(zero, -50 * kYear), -2'208'988'800 * kSec);             // 1900
  EXPECT_EQ(net::unix_ns_from_ntp(zero, kNow), kEra1Unix * kSec);                         // 2036
  EXPECT_EQ(net::unix_ns_from_ntp(zero, 180 * kYear), (kEra1Unix + (1LL << 32)) * kSec);  // 2172
  // Just past the 2036 rollover, read with a 2024 pivot: era 1, not 1900.
  EXPECT_EQ(net::unix_ns_from_ntp(NtpTimestamp{5, 0}, kNow), (kEra1Unix + 5) * kSec);
  // Late in era 0, read with a pivot after the rollover: still era 0.
  EXPECT_EQ(net::unix_ns_from_ntp(NtpTimestamp{0xFFFFFFF0u, 0}, (kEra1Unix + 100) * kSec),
            (kEra1Unix - 16) * kSec);
}

TEST(NtpTimestamp, FractionRoundsToTheNearestNanosecond) {
  const std::int64_t base = 2'208'988'800;  // NTP seconds of the Unix epoch
  struct Case {
    std::uint32_t fraction;
    std::int64_t ns;
  };
  const Case cases[] = {
      {0, 0},
      {1, 0},               // 0.23 ns
      {2, 0},               // 0.47 ns
      {3, 1},               // 0.70 ns
      {4, 1},               // 0.93 ns
      {1u << 22, 976'563},  // exactly 976562.5 ns: ties round up
      {0x80000000u, 500'000'000},
      {0xFFFFFFFBu, 999'999'999},  // 999999998.9 ns
      {0xFFFFFFFFu, kSec},         // 999999999.77 ns: rounds into the next second
  };
  for (const auto& c : cases) {
    EXPECT_EQ(net::unix_ns_from_ntp(NtpTimestamp{static_cast<std::uint32_t>(base), c.fraction}, 0),
              c.ns)
        << "fraction " << c.fraction;
  }
}

TEST(NtpTimestamp, RoundTripToTheNanosecondForRandomInstantsAndPivots) {
  constexpr std::int64_t kHalfEra = (std::int64_t{1} << 31) * kSec;  // 68 years
  for (std::uint64_t seed = 0; seed < 200'000; ++seed) {
    std::mt19937_64 rng(seed);
    std::int64_t x = 0;
    switch (seed % 4) {
      case 0:
        x = static_cast<std::int64_t>(rng());  // anywhere in +-292 years
        break;
      case 1:  // around the 2036 rollover
        x = kEra1Unix * kSec + static_cast<std::int64_t>(rng() % (2 * kYear)) - kYear;
        break;
      case 2:  // 1900..2150
        x = -2'208'988'800 * kSec + static_cast<std::int64_t>(rng() % (250 * kYear));
        break;
      default:  // near the ends of the int64 range
        x = rng() % 2 ? kMax - static_cast<std::int64_t>(rng() % (10 * kSec))
                      : kMin + static_cast<std::int64_t>(rng() % (10 * kSec));
    }
    const std::int64_t d = static_cast<std::int64_t>(rng() % (2 * kHalfEra - 2)) - kHalfEra + 1;
    const std::int64_t pivot = saturating_add(x, d);
    const auto t = net::ntp_from_unix_ns(x);
    ASSERT_EQ(net::unix_ns_from_ntp(t, pivot), x)
        << "seed " << seed << " x " << x << " pivot " << pivot;
  }
}

TEST(NtpTimestamp, NearestRepresentableEraAtTheEndsOfTheRange) {
  constexpr std::int64_t kEraNs = (std::int64_t{1} << 32) * kSec;
  // Candidates x0 and x0 + one era; the second is nearer the pivot but not an int64.
  const std::int64_t x0 = kMax - kEraNs + 10 * kSec;
  EXPECT_EQ(net::unix_ns_from_ntp(net::ntp_from_unix_ns(x0), kMax), x0);
  const std::int64_t y0 = kMin + kEraNs - 10 * kSec;
  EXPECT_EQ(net::unix_ns_from_ntp(net::ntp_from_unix_ns(y0), kMin), y0);
  EXPECT_EQ(net::unix_ns_from_ntp(net::ntp_from_unix_ns(kMax), kMax), kMax);
  EXPECT_EQ(net::unix_ns_from_ntp(net::ntp_from_unix_ns(kMin), kMin), kMin);
  // Any timestamp and any pivot give an answer within an era of the pivot (no UB).
  std::mt19937_64 rng(7);
  for (int i = 0; i < 100'000; ++i) {
    const NtpTimestamp t{static_cast<std::uint32_t>(rng()), static_cast<std::uint32_t>(rng())};
    const auto pivot = static_cast<std::int64_t>(rng());
    const std::int64_t r = net::unix_ns_from_ntp(t, pivot);
    // Back to NTP: the same timestamp, up to the nanosecond rounding (< 3 fractions).
    const auto back = net::ntp_from_unix_ns(r);
    const std::uint64_t a = (std::uint64_t{t.seconds} << 32) | t.fraction;
    const std::uint64_t b = (std::uint64_t{back.seconds} << 32) | back.fraction;
    ASSERT_LE(std::min(a - b, b - a), 3u) << "iteration " << i;
    const __int128 dist = static_cast<__int128>(r) - pivot;
    ASSERT_LE(dist < 0 ? -dist : dist, static_cast<__int128>(kEraNs)) << "iteration " << i;
  }
}

// ---- the header ------------------------------------------------------------------------

/// A server reply written out byte by byte from RFC 5905 Figure 8.
const std::uint8_t kHandBuilt[48] = {
    0x64,                                            // LI 1 (+1 s leap), VN 4, mode 4: 01 100 100
    0x02,                                            // stratum 2
    0x06,                                            // poll 2^6 s
    0xE9,                                            // precision -23
    0x00, 0x01, 0x23, 0x45,                          // root delay 0x00012345 (16.16: 1.137 s)
    0x00, 0x00, 0x0A, 0x3D,                          // root dispersion 0x00000A3D (0.04 s)
    0xC0, 0x00, 0x02, 0x01,                          // reference id 192.0.2.1
    0xE9, 0xA0, 0xB1, 0xC2, 0x80, 0x00, 0x00, 0x00,  // reference timestamp
    0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF,  // origin (the client's cookie)
    0xE9, 0xA0, 0xB1, 0xD0, 0x40, 0x00, 0x00, 0x00,  // receive
    0xE9, 0xA0, 0xB1, 0xD0, 0x40, 0x00, 0x10, 0x00,  // transmit
};

TEST(NtpPacket, ParsesAHandBuiltHeaderFieldByField) {
  const std::vector<std::uint8_t> bytes(std::begin(kHandBuilt), std::end(kHandBuilt));
  const auto r = parse_exact(bytes);
  ASSERT_TRUE(r.ok()) << net::to_string(r.error);
  const auto& p = r.packet;
  EXPECT_EQ(p.leap, 1);
  EXPECT_EQ(p.version, 4);
  EXPECT_EQ(p.mode, 4);
  EXPECT_EQ(p.stratum, 2);
  EXPECT_EQ(p.poll, 6);
  EXPECT_EQ(p.precision, -23);
  EXPECT_EQ(p.root_delay, 0x00012345u);
  EXPECT_EQ(p.root_dispersion, 0x00000A3Du);
  EXPECT_EQ(p.reference_id, 0xC0000201u);
  EXPECT_EQ(p.reference, (NtpTimestamp{0xE9A0B1C2u, 0x80000000u}));
  EXPECT_EQ(p.origin, (NtpTimestamp{0x01234567u, 0x89ABCDEFu}));
  EXPECT_EQ(p.receive, (NtpTimestamp{0xE9A0B1D0u, 0x40000000u}));
  EXPECT_EQ(p.transmit, (NtpTimestamp{0xE9A0B1D0u, 0x40001000u}));
  EXPECT_EQ(net::unix_ns_from_ntp(p.receive, kNow), kNow + kSec / 4);
  EXPECT_EQ(encode(p), bytes);
}

TEST(NtpPacket, SignedPollAndPrecisionBytes) {
  std::vector<std::uint8_t> bytes(std::begin(kHandBuilt), std::end(kHandBuilt));
  bytes[2] = 0x80;
  bytes[3] = 0x7F;
  const auto r = parse_exact(bytes);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.packet.poll, -128);
  EXPECT_EQ(r.packet.precision, 127);
  EXPECT_EQ(encode(r.packet), bytes);
}

TEST(NtpPacket, RandomHeadersRoundTrip) {
  for (std::uint64_t seed = 0; seed < 5000; ++seed) {
    std::mt19937_64 rng(seed);
    net::NtpPacket p;
    p.leap = static_cast<std::uint8_t>(rng() % 4);
    p.version = static_cast<std::uint8_t>(1 + rng() % 4);
    p.mode = static_cast<std::uint8_t>(1 + rng() % 5);
    p.stratum = static_cast<std::uint8_t>(rng());
    p.poll = static_cast<std::int8_t>(static_cast<int>(rng() % 256) - 128);
    p.precision = static_cast<std::int8_t>(static_cast<int>(rng() % 256) - 128);
    p.root_delay = static_cast<std::uint32_t>(rng());
    p.root_dispersion = static_cast<std::uint32_t>(rng());
    p.reference_id = static_cast<std::uint32_t>(rng());
    for (auto* t : {&p.reference, &p.origin, &p.receive, &p.transmit}) {
      *t = NtpTimestamp{static_cast<std::uint32_t>(rng()), static_cast<std::uint32_t>(rng())};
    }
    if (p.transmit.is_zero()) p.transmit.fraction = 1;
    const auto r = parse_exact(encode(p));
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << net::to_string(r.error);
    ASSERT_EQ(r.packet, p) << "seed " << seed;
  }
}

TEST(NtpPacket, MalformedHeaders) {
  const std::vector<std::uint8_t> good(std::begin(kHandBuilt), std::end(kHandBuilt));
  for (std::size_t n = 0; n < good.size(); ++n) {
    EXPECT_EQ(parse_exact(std::vector<std::uint8_t>(good.begin(), good.begin() + n)).error,
              NtpError::kTooShort)
        << n;
  }
  for (int vn = 0; vn < 8; ++vn) {
    for (int mode = 0; mode < 8; ++mode) {
      auto b = good;
      b[0] = static_cast<std::uint8_t>((1 << 6) | (vn << 3) | mode);
      const auto expected = vn < 1 || vn > 4                      ? NtpError::kBadVersion
                            : mode == 0 || mode == 6 || mode == 7 ? NtpError::kBadMode
                                                                  : NtpError::kNone;
      EXPECT_EQ(parse_exact(b).error, expected) << "version " << vn << " mode " << mode;
    }
  }
  auto zero = good;
  std::fill(zero.begin() + 40, zero.end(), 0);
  EXPECT_EQ(parse_exact(zero).error, NtpError::kZeroTransmit);
  zero[47] = 1;
  EXPECT_TRUE(parse_exact(zero).ok());
  EXPECT_THROW(net::parse_ntp(nullptr, 48), std::invalid_argument);
  EXPECT_EQ(net::parse_ntp(nullptr, 0).error, NtpError::kTooShort);
}

/// An extension field of `length` bytes (type 0x0104, zero value).
std::vector<std::uint8_t> extension_field(std::size_t length, std::size_t claimed) {
  std::vector<std::uint8_t> ef(length, 0);
  if (length >= 4) {
    ef[0] = 0x01;
    ef[1] = 0x04;
    ef[2] = static_cast<std::uint8_t>(claimed >> 8);
    ef[3] = static_cast<std::uint8_t>(claimed);
  }
  return ef;
}
std::vector<std::uint8_t> ef(std::size_t length) { return extension_field(length, length); }
std::vector<std::uint8_t> mac(std::size_t length) {
  return std::vector<std::uint8_t>(length, 0xA5);
}

TEST(NtpPacket, Trailers) {
  struct Case {
    const char* name;
    int version;
    std::vector<std::vector<std::uint8_t>> parts;
    NtpError expected;
  };
  const Case cases[] = {
      {"none", 4, {}, NtpError::kNone},
      {"MD5/AES-CMAC MAC", 4, {mac(20)}, NtpError::kNone},
      {"SHA-1 MAC", 4, {mac(24)}, NtpError::kNone},
      {"v3 MD5 MAC", 3, {mac(20)}, NtpError::kNone},
      {"v1 SHA-1 MAC", 1, {mac(24)}, NtpError::kNone},
      {"crypto-NAK (4 bytes)", 4, {mac(4)}, NtpError::kBadLength},
      {"one byte", 4, {mac(1)}, NtpError::kBadLength},
      {"three bytes", 4, {mac(3)}, NtpError::kBadLength},
      {"16-byte MAC", 4, {mac(16)}, NtpError::kBadLength},
      {"28-byte EF", 4, {ef(28)}, NtpError::kNone},
      {"28-byte EF + MAC", 4, {ef(28), mac(24)}, NtpError::kNone},
      {"16-byte EF + MAC", 4, {ef(16), mac(20)}, NtpError::kNone},
      {"16-byte EF alone (could be a MAC)", 4, {ef(16)}, NtpError::kBadLength},
      {"24-byte EF alone is a MAC", 4, {ef(24)}, NtpError::kNone},
      {"two EFs", 4, {ef(16), ef(32)}, NtpError::kNone},
      {"three EFs + MAC", 4, {ef(16), ef(20), ef(1024), mac(20)}, NtpError::kNone},
      {"EF then bad tail", 4, {ef(28), mac(8)}, NtpError::kBadLength},
      {"EF length 0", 4, {extension_field(32, 0)}, NtpError::kBadLength},
      {"EF length 12", 4, {extension_field(32, 12), mac(20)}, NtpError::kBadLength},
      {"EF length not a multiple of 4", 4, {extension_field(32, 30)}, NtpError::kBadLength},
      {"EF longer than the packet", 4, {extension_field(32, 36)}, NtpError::kBadLength},
      {"EF length 65532", 4, {extension_field(32, 65532)}, NtpError::kBadLength},
      // No EFs before NTPv4: the whole trailer is a MAC, 20..68 bytes, a multiple of 4
      // (chrony sends whole SHA-2 digests in NTPv3).
      {"v3: 28 bytes are a MAC (SHA3-224), not an EF", 3, {ef(28)}, NtpError::kNone},
      {"v3 SHA256 MAC (chrony)", 3, {mac(36)}, NtpError::kNone},
      {"v2 SHA512 MAC", 2, {mac(68)}, NtpError::kNone},
      {"v3 EF + MAC: longer than any MAC", 3, {ef(52), mac(20)}, NtpError::kBadLength},
      {"v3 16-byte MAC", 3, {mac(16)}, NtpError::kBadLength},
      {"v3 MAC not a multiple of 4", 3, {mac(30)}, NtpError::kBadLength},
      {"v4 untruncated SHA256 MAC", 4, {mac(36)}, NtpError::kBadLength},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::vector<std::uint8_t> b(std::begin(kHandBuilt), std::end(kHandBuilt));
    b[0] = static_cast<std::uint8_t>((b[0] & 0xC7) | (c.version << 3));
    for (const auto& part : c.parts) b.insert(b.end(), part.begin(), part.end());
    const auto r = parse_exact(b);
    EXPECT_EQ(r.error, c.expected) << net::to_string(r.error);
    if (r.ok()) {
      EXPECT_EQ(r.packet.version, c.version);
    }
    // Every truncation of it is handled too (and never read past: parse_exact).
    for (std::size_t n = 0; n < b.size(); ++n) {
      (void)parse_exact(std::vector<std::uint8_t>(b.begin(), b.begin() + n));
    }
  }
}

// Where the MAC is: after the header and any extension fields; none without one.
TEST(NtpPacket, MacOffset) {
  struct Case {
    int version;
    std::vector<std::vector<std::uint8_t>> parts;
    std::size_t offset, size;
  };
  const Case cases[] = {
      {4, {}, 48, 0},
      {4, {mac(20)}, 48, 20},
      {4, {mac(24)}, 48, 24},
      {4, {ef(28)}, 76, 0},
      {4, {ef(16), ef(32), mac(24)}, 96, 24},
      {3, {mac(36)}, 48, 36},
      {1, {mac(68)}, 48, 68},
  };
  for (const auto& c : cases) {
    std::vector<std::uint8_t> b(std::begin(kHandBuilt), std::end(kHandBuilt));
    b[0] = static_cast<std::uint8_t>((b[0] & 0xC7) | (c.version << 3));
    for (const auto& part : c.parts) b.insert(b.end(), part.begin(), part.end());
    const auto r = parse_exact(b);
    ASSERT_TRUE(r.ok()) << net::to_string(r.error);
    EXPECT_EQ(r.mac_offset, c.offset) << "version " << c.version << ", " << b.size() << " bytes";
    EXPECT_EQ(r.mac_size, c.size) << "version " << c.version << ", " << b.size() << " bytes";
    EXPECT_EQ(r.has_mac(), c.size != 0);
  }
}

TEST(NtpPacket, RandomTrailersNeverReadPastTheEnd) {
  std::size_t accepted = 0;
  for (std::uint64_t seed = 0; seed < 30000; ++seed) {
    std::mt19937_64 rng(seed);
    std::vector<std::uint8_t> b(std::begin(kHandBuilt), std::end(kHandBuilt));
    const std::size_t extra = rng() % 3 == 0 ? rng() % 200 : 4 * (rng() % 40);
    for (std::size_t i = 0; i < extra; ++i) b.push_back(static_cast<std::uint8_t>(rng()));
    // Plant plausible extension-field lengths.
    for (std::size_t pos = 48; pos + 4 <= b.size() && rng() % 4; pos += 4 * (1 + rng() % 8)) {
      const std::size_t len = 4 * (rng() % 12);
      b[pos + 2] = static_cast<std::uint8_t>(len >> 8);
      b[pos + 3] = static_cast<std::uint8_t>(len);
    }
    const auto r = parse_exact(b);
    if (r.ok()) {
      ++accepted;
      ASSERT_EQ(encode(r.packet), std::vector<std::uint8_t>(b.begin(), b.begin() + 48))
          << "seed " << seed;
    }
  }
  EXPECT_GT(accepted, 0u);
}

TEST(NtpPacket, EncodePreconditions) {
  net::NtpPacket p;
  std::array<std::uint8_t, 48> out{};
  EXPECT_THROW(net::encode_ntp(p, nullptr, 48), std::invalid_argument);
  EXPECT_THROW(net::encode_ntp(p, out.data(), 47), std::invalid_argument);
  p.leap = 4;
  EXPECT_THROW(net::encode_ntp(p, out.data(), out.size()), std::invalid_argument);
  p.leap = 0;
  p.mode = 8;
  EXPECT_THROW(net::encode_ntp(p, out.data(), out.size()), std::invalid_argument);
  p.mode = 3;
  p.version = 8;
  EXPECT_THROW(net::encode_ntp(p, out.data(), out.size()), std::invalid_argument);
}

TEST(NtpPacket, ErrorNamesAreDistinct) {
  std::set<std::string_view> names;
  for (int e = 0; e <= static_cast<int>(NtpError::kZeroTransmit); ++e) {
    names.insert(net::to_string(static_cast<NtpError>(e)));
  }
  EXPECT_EQ(names.size(), 6u);
}

// ---- server reply ----------------------------------------------------------------------

net::NtpPacket client_request(std::uint8_t version, std::uint8_t mode) {
  net::NtpPacket q;
  q.leap = 3;
  q.version = version;
  q.mode = mode;
  q.stratum = 0;
  q.poll = 10;
  q.precision = -6;
  q.root_delay = 0x11111111;
  q.reference_id = 0x22222222;
  q.origin = NtpTimestamp{7, 7};
  q.receive = NtpTimestamp{8, 8};
  q.transmit = NtpTimestamp{0xE9A0B1CFu, 0x12345678u};
  return q;
}

TEST(NtpServer, ReplyFieldsFollowRfc5905) {
  net::NtpServerParams params;
  params.stratum = 1;
  params.precision = -24;
  params.reference_id = 0x47505300;  // "GPS\0"
  params.reference_unix_ns = kNow - 16 * kSec;
  params.root_delay = 0x00000010;
  params.root_dispersion = 0x00000020;
  params.leap = 2;
  const std::int64_t recv = kNow + 123'456'789;
  const std::int64_t xmit = recv + 25'000;
  for (const std::uint8_t version : {1, 2, 3, 4}) {
    SCOPED_TRACE("version " + std::to_string(version));
    const auto request = client_request(version, 3);
    const auto reply = net::make_ntp_reply(request, recv, xmit, params);
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->leap, 2);
    EXPECT_EQ(reply->version, version);  // copied from the request
    EXPECT_EQ(reply->mode, 4);           // server
    EXPECT_EQ(reply->stratum, 1);
    EXPECT_EQ(reply->poll, 10);  // copied from the request
    EXPECT_EQ(reply->precision, -24);
    EXPECT_EQ(reply->root_delay, 0x10u);
    EXPECT_EQ(reply->root_dispersion, 0x20u);
    EXPECT_EQ(reply->reference_id, 0x47505300u);
    EXPECT_EQ(reply->reference, net::ntp_from_unix_ns(kNow - 16 * kSec));
    EXPECT_EQ(reply->origin, request.transmit);  // the client's transmit, echoed
    EXPECT_EQ(reply->receive, net::ntp_from_unix_ns(recv));
    EXPECT_EQ(reply->transmit, net::ntp_from_unix_ns(xmit));
    // On the wire and back.
    const auto parsed = parse_exact(encode(*reply));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(parsed.packet, *reply);
  }
}

TEST(NtpServer, DefaultsAndUnknownReferenceTime) {
  const auto reply = net::make_ntp_reply(client_request(4, 3), kNow, kNow, {});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->reference_id, 0x43534E53u);  // "CSNS"
  EXPECT_EQ(reply->stratum, 1);
  EXPECT_EQ(reply->precision, -20);
  EXPECT_TRUE(reply->reference.is_zero());
}

TEST(NtpServer, DropsWhatIsNotAClientRequest) {
  for (const std::uint8_t mode : {0, 1, 2, 4, 5, 6, 7}) {
    EXPECT_FALSE(net::make_ntp_reply(client_request(4, mode), kNow, kNow, {})) << int{mode};
  }
  EXPECT_FALSE(net::make_ntp_reply(client_request(0, 3), kNow, kNow, {}));
  EXPECT_FALSE(net::make_ntp_reply(client_request(5, 3), kNow, kNow, {}));
  auto zero = client_request(4, 3);
  zero.transmit = {};
  EXPECT_FALSE(net::make_ntp_reply(zero, kNow, kNow, {}));
  // No reply whose own transmit timestamp would read as "none": the instant NTP 0.0 of era 1
  // (2036-02-07 06:28:16 UTC), and of era 0 (1900-01-01).
  const std::int64_t era1 = (std::int64_t{1} << 32) * 1'000'000'000 - 2'208'988'800'000'000'000;
  EXPECT_TRUE(net::ntp_from_unix_ns(era1).is_zero());
  EXPECT_FALSE(net::make_ntp_reply(client_request(4, 3), kNow, era1, {}));
  EXPECT_FALSE(net::make_ntp_reply(client_request(4, 3), kNow, -2'208'988'800'000'000'000, {}));
  EXPECT_TRUE(net::make_ntp_reply(client_request(4, 3), kNow, era1 + 1, {}));
}

TEST(NtpServer, InvalidParamsAreAPreconditionViolation) {
  net::NtpServerParams params;
  params.leap = 4;
  EXPECT_THROW(net::make_ntp_reply(client_request(4, 3), kNow, kNow, params),
               std::invalid_argument);
  params.leap = 0;
  params.stratum = 0;
  EXPECT_THROW(net::make_ntp_reply(client_request(4, 3), kNow, kNow, params),
               std::invalid_argument);
  params.stratum = 17;
  EXPECT_THROW(net::make_ntp_reply(client_request(4, 3), kNow, kNow, params),
               std::invalid_argument);
  params.stratum = 16;
  EXPECT_TRUE(net::make_ntp_reply(client_request(4, 3), kNow, kNow, params));
}

// ---- client request and reply check ------------------------------------------------------

TEST(NtpClient, RequestCarriesOnlyTheCookie) {
  const NtpTimestamp cookie{0xDEADBEEFu, 0x01020304u};
  const auto q = net::make_ntp_request(cookie, 6);
  EXPECT_EQ(q.leap, 0);
  EXPECT_EQ(q.version, 4);
  EXPECT_EQ(q.mode, 3);
  EXPECT_EQ(q.stratum, 0);
  EXPECT_EQ(q.poll, 6);
  EXPECT_EQ(q.precision, 0);
  EXPECT_EQ(q.root_delay, 0u);
  EXPECT_EQ(q.root_dispersion, 0u);
  EXPECT_EQ(q.reference_id, 0u);
  EXPECT_TRUE(q.reference.is_zero());
  EXPECT_TRUE(q.origin.is_zero());
  EXPECT_TRUE(q.receive.is_zero());
  EXPECT_EQ(q.transmit, cookie);
  const auto bytes = encode(q);
  EXPECT_EQ(bytes[0], 0x23);  // LI 0, VN 4, mode 3
  EXPECT_TRUE(parse_exact(bytes).ok());
  EXPECT_THROW(net::make_ntp_request(NtpTimestamp{}), std::invalid_argument);
  std::set<std::uint64_t> cookies;
  for (int i = 0; i < 32; ++i) {
    const auto c = net::random_ntp_cookie();
    EXPECT_FALSE(c.is_zero());
    cookies.insert((std::uint64_t{c.seconds} << 32) | c.fraction);
  }
  EXPECT_EQ(cookies.size(), 32u);
}

TEST(NtpClient, FullExchangeThroughTheWire) {
  const auto cookie = net::random_ntp_cookie();
  const auto request_bytes = encode(net::make_ntp_request(cookie));
  const auto request = parse_exact(request_bytes);
  ASSERT_TRUE(request.ok());
  const std::int64_t t1 = kEra1Unix * kSec - 3;  // straddling the 2036 rollover
  const std::int64_t t2 = kEra1Unix * kSec + 40'001;
  const auto reply = net::make_ntp_reply(request.packet, t1, t2, {});
  ASSERT_TRUE(reply);
  const auto parsed = parse_exact(encode(*reply));
  ASSERT_TRUE(parsed.ok());
  std::string why;
  const auto times = net::check_ntp_reply(parsed.packet, cookie, kEra1Unix * kSec - kYear, &why);
  ASSERT_TRUE(times) << why;
  EXPECT_EQ(times->t1_unix_ns, t1);
  EXPECT_EQ(times->t2_unix_ns, t2);
}

net::NtpPacket good_reply(NtpTimestamp cookie) {
  auto r = net::make_ntp_reply(net::make_ntp_request(cookie), kNow, kNow + 1000, {});
  if (!r) throw std::logic_error("reply");
  return *r;
}

TEST(NtpClient, CheckRejectsBadReplies) {
  const NtpTimestamp cookie{0x01234567u, 0x89ABCDEFu};
  struct Case {
    const char* name;
    void (*damage)(net::NtpPacket&);
    const char* why;
  };
  const Case cases[] = {
      {"wrong origin", [](net::NtpPacket& p) { p.origin.fraction ^= 1; }, "origin"},
      {"client mode", [](net::NtpPacket& p) { p.mode = 3; }, "mode 3"},
      {"broadcast mode", [](net::NtpPacket& p) { p.mode = 5; }, "mode 5"},
      {"symmetric passive", [](net::NtpPacket& p) { p.mode = 2; }, "mode 2"},
      {"kiss-o'-death RATE",
       [](net::NtpPacket& p) {
         p.stratum = 0;
         p.reference_id = 0x52415445;  // "RATE"
       },
       "kiss-o'-death RATE"},
      {"kiss-o'-death, unprintable code",
       [](net::NtpPacket& p) {
         p.stratum = 0;
         p.reference_id = 0x00FF0102;
       },
       "0x00FF0102"},
      {"stratum 16", [](net::NtpPacket& p) { p.stratum = 16; }, "stratum 16"},
      {"stratum 200", [](net::NtpPacket& p) { p.stratum = 200; }, "stratum 200"},
      {"leap 3", [](net::NtpPacket& p) { p.leap = 3; }, "leap"},
      {"zero receive", [](net::NtpPacket& p) { p.receive = {}; }, "receive"},
      {"zero transmit", [](net::NtpPacket& p) { p.transmit = {}; }, "transmit"},
      {"transmit before receive",
       [](net::NtpPacket& p) { p.transmit = net::ntp_from_unix_ns(kNow - 1); }, "before"},
      {"version 0", [](net::NtpPacket& p) { p.version = 0; }, "version"},
      // A kiss-o'-death that does not echo our cookie is a forgery: report the origin.
      {"forged kiss-o'-death",
       [](net::NtpPacket& p) {
         p.stratum = 0;
         p.origin = {};
       },
       "origin"},
  };
  std::string why;
  ASSERT_TRUE(net::check_ntp_reply(good_reply(cookie), cookie, kNow, &why)) << why;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    auto reply = good_reply(cookie);
    c.damage(reply);
    why.clear();
    EXPECT_FALSE(net::check_ntp_reply(reply, cookie, kNow, &why));
    EXPECT_NE(why.find(c.why), std::string::npos) << why;
    EXPECT_FALSE(net::check_ntp_reply(reply, cookie, kNow));  // why may be null
  }
  // Leap 1 and 2 (a leap second today) are fine; so are strata 2..15.
  for (const std::uint8_t leap : {1, 2}) {
    auto reply = good_reply(cookie);
    reply.leap = leap;
    EXPECT_TRUE(net::check_ntp_reply(reply, cookie, kNow));
  }
  auto reply = good_reply(cookie);
  reply.stratum = 15;
  EXPECT_TRUE(net::check_ntp_reply(reply, cookie, kNow));
}

}  // namespace
