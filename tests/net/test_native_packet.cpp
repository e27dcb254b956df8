// The native packet: a golden encoding, round trips of random packets with and without a
// key, and every malformed case (truncation, oversize, each header field, auth flag vs
// size, wrong key, a flipped bit anywhere).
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

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/native_packet.hpp"

namespace net = chronoscan::net;
using net::PacketError;

namespace {

constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();

net::Key make_key(std::uint32_t id, char digit = '3') {
  auto k = net::Key::from_hex(std::string(64, digit), id, nullptr);
  if (!k) throw std::logic_error("test key");
  return *k;
}

/// The key of the golden vectors: bytes 00 01 .. 1f.
net::Key golden_key() {
  auto k = net::Key::from_hex("000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f", 7,
                              nullptr);
  if (!k) throw std::logic_error("golden key");
  return *k;
}

net::NativePacket golden_packet() {
  net::NativePacket p;
  p.type = net::NativeType::kResponse;
  p.client_id = 0x01020304;
  p.sequence = 0x1122334455667788;
  p.t0 = 1'700'000'000'123'456'789;
  p.t1 = -2;
  p.t2 = kMax;
  return p;
}

// The golden bytes were written out by hand from the layout in docs/protocol.md; the tag
// is HMAC-SHA256 of bytes 0..63 under golden_key(), computed independently.
const std::uint8_t kGoldenPlain[56] = {
    0x43, 0x53, 0x4e, 0x53, 0x01, 0x02, 0x00, 0x00,  // magic, version 1, response, flags, rsv
    0x01, 0x02, 0x03, 0x04, 0x00, 0x00, 0x00, 0x00,  // client id, key id 0
    0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88,  // sequence
    0x17, 0x97, 0x9c, 0xfe, 0x3d, 0x85, 0xcd, 0x15,  // t0 = 1700000000123456789
    0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xfe,  // t1 = -2
    0x7f, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,  // t2 = INT64_MAX
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // t3 = 0 on the wire
};
const std::uint8_t kGoldenNonce[8] = {0xa1, 0xb2, 0xc3, 0xd4, 0xe5, 0xf6, 0x07, 0x18};
const std::uint8_t kGoldenTag[32] = {
    0x94, 0x7e, 0xa4, 0xdc, 0x51, 0xb8, 0xa6, 0xb4, 0x19, 0x7a, 0x31, 0xbe, 0xe3, 0x18, 0x01, 0x81,
    0xea, 0x63, 0xf8, 0xa4, 0x15, 0xbd, 0x5c, 0xd4, 0x32, 0xe9, 0x7a, 0x8a, 0x6e, 0x4b, 0x05, 0x7f};

std::vector<std::uint8_t> golden_auth_bytes() {
  std::vector<std::uint8_t> b(net::kNativeAuthSize);
  std::copy(std::begin(kGoldenPlain), std::end(kGoldenPlain), b.begin());
  std::copy(std::begin(kGoldenNonce), std::end(kGoldenNonce), b.begin() + 56);
  std::copy(std::begin(kGoldenTag), std::end(kGoldenTag), b.begin() + 64);
  b[6] = 0x01;   // authenticated
  b[15] = 0x07;  // key id 7
  return b;
}

std::vector<std::uint8_t> encode(const net::NativePacket& p, const net::Key* key) {
  std::vector<std::uint8_t> out(net::kNativeAuthSize);
  out.resize(net::encode_native(p, key, out.data(), out.size()));
  return out;
}

/// Parses from a heap buffer of exactly `bytes.size()` bytes, so that ASan catches any
/// read past the end.
net::ParsedNative parse_exact(const std::vector<std::uint8_t>& bytes, const net::Key* key) {
  std::unique_ptr<std::uint8_t[]> exact(new std::uint8_t[bytes.size() ? bytes.size() : 1]);
  std::copy(bytes.begin(), bytes.end(), exact.get());
  return net::parse_native(bytes.empty() ? nullptr : exact.get(), bytes.size(), key);
}

std::int64_t random_i64(std::mt19937_64& rng) {
  switch (rng() % 6) {
    case 0: {
      const std::int64_t special[] = {0, 1, -1, kMin, kMax, kMin + 1, kMax - 1};
      return special[rng() % std::size(special)];
    }
    case 1:
      return static_cast<std::int64_t>(rng() % 2'000'000'000'000'000'000) -
             1'000'000'000'000'000'000;
    default:
      return static_cast<std::int64_t>(rng());
  }
}

net::NativePacket random_packet(std::mt19937_64& rng) {
  net::NativePacket p;
  p.type = rng() % 2 ? net::NativeType::kRequest : net::NativeType::kResponse;
  p.client_id = static_cast<std::uint32_t>(rng());
  p.sequence = rng() % 4 ? rng() : rng() % 3;
  p.t0 = random_i64(rng);
  if (p.type == net::NativeType::kResponse) {
    p.t1 = random_i64(rng);
    p.t2 = random_i64(rng);
  }
  p.nonce = rng();
  return p;
}

/// What parsing an encoding of `p` must give back.
net::NativePacket as_parsed(net::NativePacket p, const net::Key* key) {
  p.authenticated = key != nullptr;
  p.key_id = key ? key->id() : 0;
  if (!key) p.nonce = 0;
  p.t3 = 0;
  return p;
}

std::string describe(const net::NativePacket& p) {
  return "type " + std::to_string(static_cast<int>(p.type)) + " auth " +
         std::to_string(p.authenticated) + " client " + std::to_string(p.client_id) + " key " +
         std::to_string(p.key_id) + " seq " + std::to_string(p.sequence) + " t0 " +
         std::to_string(p.t0) + " t1 " + std::to_string(p.t1) + " t2 " + std::to_string(p.t2) +
         " t3 " + std::to_string(p.t3) + " nonce " + std::to_string(p.nonce);
}

// ---- golden vectors -----------------------------------------------------------------

TEST(NativePacket, GoldenUnauthenticatedEncoding) {
  const auto bytes = encode(golden_packet(), nullptr);
  ASSERT_EQ(bytes.size(), net::kNativeSize);
  EXPECT_EQ(bytes, std::vector<std::uint8_t>(std::begin(kGoldenPlain), std::end(kGoldenPlain)));
  const auto r = parse_exact(bytes, nullptr);
  ASSERT_TRUE(r.ok()) << net::to_string(r.error);
  EXPECT_EQ(r.packet, golden_packet()) << describe(r.packet);
}

TEST(NativePacket, GoldenAuthenticatedEncoding) {
  const auto key = golden_key();
  auto p = golden_packet();
  p.nonce = 0xa1b2c3d4e5f60718;
  const auto bytes = encode(p, &key);
  ASSERT_EQ(bytes.size(), net::kNativeAuthSize);
  EXPECT_EQ(bytes, golden_auth_bytes());
  const auto r = parse_exact(bytes, &key);
  ASSERT_TRUE(r.ok()) << net::to_string(r.error);
  EXPECT_EQ(r.packet, as_parsed(p, &key)) << describe(r.packet);
  EXPECT_TRUE(r.packet.authenticated);
  EXPECT_EQ(r.packet.key_id, 7u);
}

// ---- round trips --------------------------------------------------------------------

TEST(NativePacket, RandomPacketsRoundTripWithAndWithoutKey) {
  const auto key = make_key(0xDEADBEEF);
  for (std::uint64_t seed = 0; seed < 3000; ++seed) {
    std::mt19937_64 rng(seed);
    auto p = random_packet(rng);
    // Whatever the caller left in the fields the wire derives must not matter.
    p.t3 = random_i64(rng);
    p.key_id = static_cast<std::uint32_t>(rng());
    const bool with_key = seed % 2 == 1;
    p.authenticated = with_key && rng() % 2;
    const net::Key* k = with_key ? &key : nullptr;
    const auto bytes = encode(p, k);
    ASSERT_EQ(bytes.size(), with_key ? net::kNativeAuthSize : net::kNativeSize) << "seed " << seed;
    EXPECT_TRUE(net::looks_native(bytes.data(), bytes.size()));
    const auto r = parse_exact(bytes, k);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << net::to_string(r.error);
    ASSERT_EQ(r.packet, as_parsed(p, k)) << "seed " << seed << "\n got " << describe(r.packet)
                                         << "\nwant " << describe(as_parsed(p, k));
    EXPECT_EQ(encode(r.packet, k), bytes) << "seed " << seed;  // the encoding is canonical
  }
}

TEST(NativePacket, RequestsCarryNoServerTimesAndNoClientReceiveTime) {
  net::NativePacket p;
  p.t0 = 5;
  p.t1 = 6;
  p.t2 = 7;
  p.t3 = 8;
  const auto r = parse_exact(encode(p, nullptr), nullptr);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.packet.t0, 5);
  EXPECT_EQ(r.packet.t1, 0);
  EXPECT_EQ(r.packet.t2, 0);
  EXPECT_EQ(r.packet.t3, 0);
}

TEST(NativePacket, EncodePreconditions) {
  const auto key = make_key(1);
  net::NativePacket p;
  std::array<std::uint8_t, net::kNativeAuthSize> out{};
  EXPECT_THROW(net::encode_native(p, nullptr, nullptr, 96), std::invalid_argument);
  EXPECT_THROW(net::encode_native(p, nullptr, out.data(), net::kNativeSize - 1),
               std::invalid_argument);
  EXPECT_EQ(net::encode_native(p, nullptr, out.data(), net::kNativeSize), net::kNativeSize);
  EXPECT_THROW(net::encode_native(p, &key, out.data(), net::kNativeAuthSize - 1),
               std::invalid_argument);
  p.type = static_cast<net::NativeType>(3);
  EXPECT_THROW(net::encode_native(p, nullptr, out.data(), out.size()), std::invalid_argument);
  p.type = net::NativeType::kResponse;
  p.authenticated = true;  // asks for authentication but gives no key
  EXPECT_THROW(net::encode_native(p, nullptr, out.data(), out.size()), std::invalid_argument);
  EXPECT_EQ(net::encode_native(p, &key, out.data(), out.size()), net::kNativeAuthSize);
  EXPECT_THROW(net::parse_native(nullptr, 1, nullptr), std::invalid_argument);
  EXPECT_EQ(net::parse_native(nullptr, 0, nullptr).error, PacketError::kTooShort);
}

// ---- malformed packets ----------------------------------------------------------------

TEST(NativePacket, TruncatedAtEveryLength) {
  const auto key = golden_key();
  const std::vector<std::uint8_t> plain(std::begin(kGoldenPlain), std::end(kGoldenPlain));
  const auto authed = golden_auth_bytes();
  for (std::size_t n = 0; n < authed.size(); ++n) {
    SCOPED_TRACE("length " + std::to_string(n));
    const std::vector<std::uint8_t> a(authed.begin(), authed.begin() + n);
    const auto expected = n < net::kNativeSize ? PacketError::kTooShort : PacketError::kBadLength;
    EXPECT_EQ(parse_exact(a, &key).error, expected);
    EXPECT_EQ(parse_exact(a, nullptr).error, expected);
    if (n < plain.size()) {
      const std::vector<std::uint8_t> u(plain.begin(), plain.begin() + n);
      EXPECT_EQ(parse_exact(u, nullptr).error, PacketError::kTooShort);
      EXPECT_EQ(parse_exact(u, &key).error, PacketError::kTooShort);
    }
  }
}

TEST(NativePacket, OversizedAndPadded) {
  const auto key = golden_key();
  for (const std::size_t n : {97, 100, 128, 1500, 65535}) {
    SCOPED_TRACE("length " + std::to_string(n));
    auto a = golden_auth_bytes();
    a.resize(n, 0);
    EXPECT_EQ(parse_exact(a, &key).error, PacketError::kTooLong);
    std::vector<std::uint8_t> u(std::begin(kGoldenPlain), std::end(kGoldenPlain));
    u.resize(n, 0);
    EXPECT_EQ(parse_exact(u, nullptr).error, PacketError::kTooLong);
  }
  // An unauthenticated packet padded up to (and past) the authenticated size.
  for (std::size_t n = net::kNativeSize + 1; n <= net::kNativeAuthSize; ++n) {
    std::vector<std::uint8_t> u(std::begin(kGoldenPlain), std::end(kGoldenPlain));
    u.resize(n, 0);
    EXPECT_EQ(parse_exact(u, nullptr).error, PacketError::kBadLength) << n;
    EXPECT_EQ(parse_exact(u, &key).error, PacketError::kBadLength) << n;
  }
}

TEST(NativePacket, EachHeaderFieldAndMustBeZeroField) {
  struct Case {
    const char* name;
    std::size_t offset;
    std::uint8_t value;
    PacketError expected;
  };
  const Case cases[] = {
      {"magic byte 0", 0, 0x44, PacketError::kBadMagic},
      {"magic byte 1", 1, 0x00, PacketError::kBadMagic},
      {"magic byte 2", 2, 0x4d, PacketError::kBadMagic},
      {"magic byte 3", 3, 0xff, PacketError::kBadMagic},
      {"version 0", 4, 0, PacketError::kBadVersion},
      {"version 2", 4, 2, PacketError::kBadVersion},
      {"version 255", 4, 255, PacketError::kBadVersion},
      {"type 0", 5, 0, PacketError::kBadType},
      {"type 3", 5, 3, PacketError::kBadType},
      {"type 255", 5, 255, PacketError::kBadType},
      {"flag bit 1", 6, 0x02, PacketError::kBadFlags},
      {"flag bit 7", 6, 0x80, PacketError::kBadFlags},
      {"flags auth+bit 4", 6, 0x11, PacketError::kBadFlags},
      {"reserved", 7, 0x01, PacketError::kBadReserved},
      {"key id in an unauthenticated packet", 15, 0x01, PacketError::kBadReserved},
      {"t3 on the wire", 55, 0x01, PacketError::kBadReserved},
      {"t3 high byte", 48, 0x80, PacketError::kBadReserved},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::vector<std::uint8_t> u(std::begin(kGoldenPlain), std::end(kGoldenPlain));
    u[c.offset] = c.value;
    EXPECT_EQ(parse_exact(u, nullptr).error, c.expected);
    // A header error is found before the size is looked at.
    if (c.offset < 8) {
      u.resize(8);
      EXPECT_EQ(parse_exact(u, nullptr).error, c.expected);
    }
  }
  // A request carries no server timestamps.
  for (const std::size_t offset : {32, 39, 40, 47}) {
    std::vector<std::uint8_t> u(std::begin(kGoldenPlain), std::end(kGoldenPlain));
    u[5] = 1;  // request
    std::fill(u.begin() + 32, u.begin() + 48, 0);
    ASSERT_TRUE(parse_exact(u, nullptr).ok());
    u[offset] = 1;
    EXPECT_EQ(parse_exact(u, nullptr).error, PacketError::kBadReserved) << offset;
  }
}

TEST(NativePacket, AuthenticationFlagMustMatchTheSize) {
  const auto key = golden_key();
  std::vector<std::uint8_t> u(std::begin(kGoldenPlain), std::end(kGoldenPlain));
  u[6] = 0x01;  // says authenticated, but 56 bytes
  EXPECT_EQ(parse_exact(u, nullptr).error, PacketError::kBadLength);
  EXPECT_EQ(parse_exact(u, &key).error, PacketError::kBadLength);
  auto a = golden_auth_bytes();
  a[6] = 0x00;  // says unauthenticated, but 96 bytes
  EXPECT_EQ(parse_exact(a, nullptr).error, PacketError::kBadLength);
  EXPECT_EQ(parse_exact(a, &key).error, PacketError::kBadLength);
}

TEST(NativePacket, KeyConfigurationMismatches) {
  const auto key = golden_key();
  const auto authed = golden_auth_bytes();
  const std::vector<std::uint8_t> plain(std::begin(kGoldenPlain), std::end(kGoldenPlain));
  EXPECT_TRUE(parse_exact(authed, &key).ok());
  EXPECT_EQ(parse_exact(authed, nullptr).error, PacketError::kNoKey);
  EXPECT_EQ(parse_exact(plain, &key).error, PacketError::kUnauthenticated);
  const auto other_id = net::Key::from_hex(
      "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f", 8, nullptr);
  EXPECT_EQ(parse_exact(authed, &*other_id).error, PacketError::kWrongKeyId);
  const auto other_key = make_key(7, 'c');  // same id, different secret
  EXPECT_EQ(parse_exact(authed, &other_key).error, PacketError::kBadTag);
}

/// The error a single flipped bit must give in the golden authenticated response (or,
/// with `request`, the same packet as a request with t1 = t2 = 0).
PacketError flipped_bit_error(std::size_t byte, int bit, bool request) {
  if (byte < 4) return PacketError::kBadMagic;
  if (byte == 4) return PacketError::kBadVersion;
  if (byte == 5) return PacketError::kBadType;  // 1 or 2 ^ any bit is never the other
  if (byte == 6) return bit == 0 ? PacketError::kBadLength : PacketError::kBadFlags;
  if (byte == 7) return PacketError::kBadReserved;
  if (byte >= 12 && byte < 16) return PacketError::kWrongKeyId;
  if (byte >= 48 && byte < 56) return PacketError::kBadReserved;             // t3
  if (request && byte >= 32 && byte < 48) return PacketError::kBadReserved;  // t1, t2
  return PacketError::kBadTag;  // client id, sequence, timestamps, nonce, tag
}

TEST(NativePacket, EveryFlippedBitOfAnAuthenticatedPacketIsRejected) {
  const auto key = golden_key();
  for (const bool request : {false, true}) {
    auto p = golden_packet();
    p.nonce = 0xa1b2c3d4e5f60718;
    if (request) p.type = net::NativeType::kRequest;
    const auto good = encode(p, &key);
    ASSERT_TRUE(parse_exact(good, &key).ok());
    std::set<PacketError> seen;
    for (std::size_t byte = 0; byte < good.size(); ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        auto bad = good;
        bad[byte] ^= static_cast<std::uint8_t>(1u << bit);
        const auto r = parse_exact(bad, &key);
        EXPECT_EQ(r.error, flipped_bit_error(byte, bit, request))
            << (request ? "request" : "response") << " byte " << byte << " bit " << bit << ": "
            << net::to_string(r.error);
        seen.insert(r.error);
      }
    }
    EXPECT_EQ(seen.count(PacketError::kBadTag), 1u);
    EXPECT_EQ(seen.count(PacketError::kNone), 0u);
  }
}

TEST(NativePacket, RandomBytesNeverParseUnlessCanonical) {
  // Garbage, and valid packets with random damage: parsing must not crash (ASan/UBSan),
  // and whatever parses must re-encode to exactly the input.
  const auto key = golden_key();
  std::size_t parsed = 0;
  for (std::uint64_t seed = 0; seed < 20000; ++seed) {
    std::mt19937_64 rng(seed);
    std::vector<std::uint8_t> bytes;
    const net::Key* k = seed % 3 == 0 ? nullptr : &key;
    if (seed % 2 == 0) {
      bytes.resize(rng() % 130);
      for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
      if (bytes.size() >= 8 && rng() % 2) std::copy(kGoldenPlain, kGoldenPlain + 8, bytes.begin());
    } else {
      bytes = encode(random_packet(rng), k ? k : (rng() % 2 ? &key : nullptr));
      const int damage = static_cast<int>(rng() % 3);
      for (int i = 0; i < damage; ++i)
        bytes[rng() % bytes.size()] ^= static_cast<std::uint8_t>(rng());
      if (rng() % 8 == 0) bytes.resize(rng() % 120, 0);
    }
    const auto r = parse_exact(bytes, k);
    if (!r.ok()) {
      EXPECT_EQ(r.packet, net::NativePacket{}) << "seed " << seed;  // no partial packet
      continue;
    }
    ++parsed;
    ASSERT_EQ(encode(r.packet, k), bytes) << "seed " << seed;
  }
  EXPECT_GT(parsed, 1000u);
}

TEST(NativePacket, ErrorNamesAreDistinct) {
  std::set<std::string_view> names;
  for (int e = static_cast<int>(PacketError::kNone); e <= static_cast<int>(PacketError::kBadTag);
       ++e) {
    const auto name = net::to_string(static_cast<PacketError>(e));
    EXPECT_FALSE(name.empty());
    names.insert(name);
  }
  EXPECT_EQ(names.size(), 13u);
}

// ---- classification and exchanges ---------------------------------------------------------

TEST(NativePacket, LooksNativeSeparatesNativeFromNtp) {
  const std::uint8_t ntp_request[48] = {0x23};  // LI 0, VN 4, mode 3
  EXPECT_FALSE(net::looks_native(ntp_request, sizeof ntp_request));
  EXPECT_TRUE(net::looks_native(kGoldenPlain, sizeof kGoldenPlain));
  EXPECT_TRUE(net::looks_native(kGoldenPlain, 4));
  EXPECT_FALSE(net::looks_native(kGoldenPlain, 3));
  EXPECT_FALSE(net::looks_native(nullptr, 0));
  // Every NTP first byte with a version 1..4 differs from the magic's first byte.
  for (int vn = 1; vn <= 4; ++vn) {
    for (int li = 0; li < 4; ++li) {
      for (int mode = 0; mode < 8; ++mode) {
        EXPECT_NE((li << 6) | (vn << 3) | mode, 0x43);
      }
    }
  }
}

TEST(NativePacket, ResponseToExchange) {
  net::NativePacket p = golden_packet();
  p.t0 = 100;
  p.t1 = 1'000'150;
  p.t2 = 1'000'170;
  p.t3 = 230;
  const auto e = net::to_exchange(p);
  EXPECT_EQ(e.client_send.ns(), 100);
  EXPECT_EQ(e.server_recv.ns(), 1'000'150);
  EXPECT_EQ(e.server_send.ns(), 1'000'170);
  EXPECT_EQ(e.client_recv.ns(), 230);
  EXPECT_EQ(e.round_trip().count(), 110);
  EXPECT_TRUE(chronoscan::sync::validate(e).empty());
}

}  // namespace
