#include "chronoscan/net/ntp_packet.hpp"

#include <cstdio>
#include <limits>
#include <stdexcept>

#include "chronoscan/net/auth.hpp"

namespace chronoscan::net {

namespace {

using i128 = __int128;

constexpr std::int64_t kNsPerSec = 1'000'000'000;
constexpr i128 kEraNs = (i128{1} << 32) * kNsPerSec;  // one NTP era (2^32 s) in ns
constexpr std::size_t kMaxMacSize = 24;               // key id + SHA-1 digest
constexpr std::size_t kMd5MacSize = 20;               // key id + 128-bit digest
constexpr std::size_t kMaxV3MacSize = 68;             // key id + SHA-512 digest (chrony)
constexpr std::size_t kMinExtensionField = 16;        // RFC 7822 sec. 3

i128 floor_div(i128 a, i128 b) {
  i128 q = a / b;
  if (a % b != 0 && ((a < 0) != (b < 0))) --q;
  return q;
}

std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
std::uint32_t get_u32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}
NtpTimestamp get_ts(const std::uint8_t* p) { return NtpTimestamp{get_u32(p), get_u32(p + 4)}; }
void put_ts(std::uint8_t* p, NtpTimestamp t) {
  put_u32(p, t.seconds);
  put_u32(p + 4, t.fraction);
}
/// int8 from its two's complement byte, without implementation-defined conversion.
std::int8_t to_i8(std::uint8_t b) {
  return b < 0x80 ? static_cast<std::int8_t>(b) : static_cast<std::int8_t>(int{b} - 256);
}

ParsedNtp failure(NtpError e) {
  ParsedNtp r;
  r.error = e;
  return r;
}

std::optional<NtpReplyTimes> reject(std::string* why, std::string message) {
  if (why) *why = std::move(message);
  return std::nullopt;
}

/// A kiss code for messages: four printable ASCII characters as text, else hex.
std::string kiss_code(std::uint32_t refid) {
  std::string s;
  for (int shift = 24; shift >= 0; shift -= 8) {
    const auto c = static_cast<unsigned char>((refid >> shift) & 0xFF);
    if (c < 0x20 || c > 0x7E) {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%08X", static_cast<unsigned>(refid));
      return hex;
    }
    s.push_back(static_cast<char>(c));
  }
  return s;
}

}  // namespace

NtpTimestamp ntp_from_unix_ns(std::int64_t unix_ns) {
  const i128 ns = unix_ns;
  const i128 sec = floor_div(ns, kNsPerSec);
  const auto sub = static_cast<std::uint64_t>(ns - sec * kNsPerSec);  // [0, 1e9)
  const i128 ntp_sec = sec + kNtpUnixOffsetSeconds;
  NtpTimestamp t;
  t.seconds = static_cast<std::uint32_t>(static_cast<std::uint64_t>(ntp_sec));
  // Nearest fraction; never a tie (2^32 * sub is never an odd multiple of 5e8), and
  // below 2^32 since sub < 1e9.
  t.fraction = static_cast<std::uint32_t>(((sub << 32) + kNsPerSec / 2) / kNsPerSec);
  return t;
}

std::int64_t unix_ns_from_ntp(NtpTimestamp t, std::int64_t pivot_unix_ns) {
  // Nearest ns to the fraction (ties up); 1e9 for the last few fractions of a second.
  const std::uint64_t sub =
      (std::uint64_t{t.fraction} * kNsPerSec + (std::uint64_t{1} << 31)) >> 32;
  const i128 in_era0 =
      (i128{t.seconds} - kNtpUnixOffsetSeconds) * kNsPerSec + static_cast<i128>(sub);
  const i128 era = floor_div(i128{pivot_unix_ns} - in_era0 + kEraNs / 2, kEraNs);
  i128 r = in_era0 + era * kEraNs;
  constexpr i128 kMax = std::numeric_limits<std::int64_t>::max();
  constexpr i128 kMin = std::numeric_limits<std::int64_t>::min();
  if (r > kMax) r -= kEraNs;
  if (r < kMin) r += kEraNs;
  return static_cast<std::int64_t>(r);
}

bool operator==(const NtpPacket& a, const NtpPacket& b) {
  return a.leap == b.leap && a.version == b.version && a.mode == b.mode && a.stratum == b.stratum &&
         a.poll == b.poll && a.precision == b.precision && a.root_delay == b.root_delay &&
         a.root_dispersion == b.root_dispersion && a.reference_id == b.reference_id &&
         a.reference == b.reference && a.origin == b.origin && a.receive == b.receive &&
         a.transmit == b.transmit;
}

std::string_view to_string(NtpError error) {
  switch (error) {
    case NtpError::kNone:
      return "ok";
    case NtpError::kTooShort:
      return "shorter than the NTP header";
    case NtpError::kBadVersion:
      return "unsupported NTP version";
    case NtpError::kBadMode:
      return "not a time packet (mode 0, 6 or 7)";
    case NtpError::kBadLength:
      return "malformed extension fields or MAC";
    case NtpError::kZeroTransmit:
      return "zero transmit timestamp";
  }
  return "unknown error";
}

ParsedNtp parse_ntp(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr && size != 0) throw std::invalid_argument("parse_ntp: null data");
  if (size < kNtpHeaderSize) return failure(NtpError::kTooShort);

  ParsedNtp r;
  NtpPacket& p = r.packet;
  p.leap = static_cast<std::uint8_t>(data[0] >> 6);
  p.version = static_cast<std::uint8_t>((data[0] >> 3) & 7);
  p.mode = static_cast<std::uint8_t>(data[0] & 7);
  if (p.version < 1 || p.version > 4) return failure(NtpError::kBadVersion);
  if (p.mode == 0 || p.mode == 6 || p.mode == 7) return failure(NtpError::kBadMode);
  p.stratum = data[1];
  p.poll = to_i8(data[2]);
  p.precision = to_i8(data[3]);
  p.root_delay = get_u32(data + 4);
  p.root_dispersion = get_u32(data + 8);
  p.reference_id = get_u32(data + 12);
  p.reference = get_ts(data + 16);
  p.origin = get_ts(data + 24);
  p.receive = get_ts(data + 32);
  p.transmit = get_ts(data + 40);

  // Trailer. RFC 7822: while more than a MAC's worth remains, what follows is an
  // extension field; the rest must be empty or a MAC. Extension fields are NTPv4 only.
  std::size_t pos = kNtpHeaderSize;
  std::size_t rest = size - kNtpHeaderSize;
  if (p.version == 4) {
    while (rest > kMaxMacSize) {
      const std::size_t length = get_u16(data + pos + 2);  // rest > 24: header in bounds
      if (length < kMinExtensionField || length % 4 != 0 || length > rest) {
        return failure(NtpError::kBadLength);
      }
      pos += length;
      rest -= length;
    }
  }
  if (p.version < 4) {
    // No extension fields before NTPv4: the trailer is a MAC, whole digests included.
    if (rest != 0 && (rest < kMd5MacSize || rest > kMaxV3MacSize || rest % 4 != 0)) {
      return failure(NtpError::kBadLength);
    }
  } else if (rest != 0 && rest != kMd5MacSize && rest != kMaxMacSize) {
    return failure(NtpError::kBadLength);
  }
  if (p.transmit.is_zero()) return failure(NtpError::kZeroTransmit);
  r.mac_offset = pos;
  r.mac_size = rest;
  return r;
}

std::size_t encode_ntp(const NtpPacket& p, std::uint8_t* out, std::size_t capacity) {
  if (out == nullptr) throw std::invalid_argument("encode_ntp: null output buffer");
  if (capacity < kNtpHeaderSize) throw std::invalid_argument("encode_ntp: buffer too small");
  if (p.leap > 3 || p.version > 7 || p.mode > 7) {
    throw std::invalid_argument("encode_ntp: leap, version or mode out of range");
  }
  out[0] = static_cast<std::uint8_t>((p.leap << 6) | (p.version << 3) | p.mode);
  out[1] = p.stratum;
  out[2] = static_cast<std::uint8_t>(p.poll);
  out[3] = static_cast<std::uint8_t>(p.precision);
  put_u32(out + 4, p.root_delay);
  put_u32(out + 8, p.root_dispersion);
  put_u32(out + 12, p.reference_id);
  put_ts(out + 16, p.reference);
  put_ts(out + 24, p.origin);
  put_ts(out + 32, p.receive);
  put_ts(out + 40, p.transmit);
  return kNtpHeaderSize;
}

std::optional<NtpPacket> make_ntp_reply(const NtpPacket& request, std::int64_t recv_unix_ns,
                                        std::int64_t xmit_unix_ns, const NtpServerParams& params) {
  if (params.leap > 3) throw std::invalid_argument("make_ntp_reply: leap must be 0..3");
  if (params.stratum < 1 || params.stratum > 16) {
    throw std::invalid_argument("make_ntp_reply: stratum must be 1..16");
  }
  if (request.mode != 3) return std::nullopt;
  if (request.version < 1 || request.version > 4) return std::nullopt;
  if (request.transmit.is_zero()) return std::nullopt;

  NtpPacket reply;
  reply.leap = params.leap;
  reply.version = request.version;
  reply.mode = 4;
  reply.stratum = params.stratum;
  reply.poll = request.poll;
  reply.precision = params.precision;
  reply.root_delay = params.root_delay;
  reply.root_dispersion = params.root_dispersion;
  reply.reference_id = params.reference_id;
  reply.reference =
      params.reference_unix_ns == 0 ? NtpTimestamp{} : ntp_from_unix_ns(params.reference_unix_ns);
  reply.origin = request.transmit;
  reply.receive = ntp_from_unix_ns(recv_unix_ns);
  reply.transmit = ntp_from_unix_ns(xmit_unix_ns);
  // A zero transmit timestamp means "no timestamp" (RFC 5905): at the one instant per era
  // whose NTP time is 0.0 (next: 2036-02-07 06:28:16 UTC) no valid reply exists; the client
  // retries. Found by fuzz_ntp_packet.
  if (reply.transmit.is_zero()) return std::nullopt;
  return reply;
}

NtpPacket make_ntp_request(NtpTimestamp cookie, std::int8_t poll) {
  if (cookie.is_zero()) throw std::invalid_argument("make_ntp_request: zero cookie");
  NtpPacket p;
  p.leap = 0;
  p.version = 4;
  p.mode = 3;
  p.poll = poll;
  p.transmit = cookie;
  return p;
}

NtpTimestamp random_ntp_cookie() {
  for (;;) {
    const std::uint64_t v = random_u64();
    if (v != 0) {
      return NtpTimestamp{static_cast<std::uint32_t>(v >> 32),
                          static_cast<std::uint32_t>(v & 0xFFFFFFFF)};
    }
  }
}

std::optional<NtpReplyTimes> check_ntp_reply(const NtpPacket& reply, NtpTimestamp cookie,
                                             std::int64_t pivot_unix_ns, std::string* why) {
  if (reply.mode != 4) {
    return reject(why, "mode " + std::to_string(reply.mode) + ", not a server reply (4)");
  }
  if (reply.origin != cookie) return reject(why, "origin timestamp does not match the request");
  if (reply.version < 1 || reply.version > 4) {
    return reject(why, "unsupported version " + std::to_string(reply.version));
  }
  if (reply.stratum == 0) {
    return reject(why, "kiss-o'-death " + kiss_code(reply.reference_id));
  }
  if (reply.stratum > 15) {
    return reject(why, "server unsynchronised (stratum " + std::to_string(reply.stratum) + ")");
  }
  if (reply.leap == 3) return reject(why, "server unsynchronised (leap indicator 3)");
  if (reply.receive.is_zero()) return reject(why, "zero receive timestamp");
  if (reply.transmit.is_zero()) return reject(why, "zero transmit timestamp");
  NtpReplyTimes t{unix_ns_from_ntp(reply.receive, pivot_unix_ns),
                  unix_ns_from_ntp(reply.transmit, pivot_unix_ns)};
  if (t.t2_unix_ns < t.t1_unix_ns) return reject(why, "server transmit before its receive");
  return t;
}

}  // namespace chronoscan::net
