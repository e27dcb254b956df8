// libFuzzer target: the NTP parser (RFC 5905 header, RFC 7822 extension fields, legacy
// MACs), the server reply built from whatever parses, the client's reply check, and the
// timestamp conversions fed with raw input bytes.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "chronoscan/net/ntp_packet.hpp"

namespace net = chronoscan::net;

namespace {

constexpr std::int64_t kSec = 1'000'000'000;
constexpr __int128 kEraNs = (__int128{1} << 32) * kSec;

std::int64_t read_i64(const std::uint8_t* p) {
  std::int64_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

std::uint64_t bits(net::NtpTimestamp t) { return (std::uint64_t{t.seconds} << 32) | t.fraction; }

/// NTP -> ns -> NTP is the identity up to the nanosecond rounding, and the era chosen is
/// within one era of the pivot.
void check_timestamp(net::NtpTimestamp t, std::int64_t pivot) {
  const std::int64_t ns = net::unix_ns_from_ntp(t, pivot);
  const __int128 dist = static_cast<__int128>(ns) - pivot;
  if (dist > kEraNs || dist < -kEraNs) __builtin_trap();
  const std::uint64_t a = bits(t), b = bits(net::ntp_from_unix_ns(ns));
  if (a - b > 3 && b - a > 3) __builtin_trap();
}

/// ns -> NTP -> ns is exact when the pivot is within 68 years.
void check_ns(std::int64_t x, std::int64_t offset) {
  const std::int64_t half_era = (std::int64_t{1} << 31) * kSec;
  offset %= half_era;  // |offset| < 68 years
  std::int64_t pivot = 0;
  if (__builtin_add_overflow(x, offset, &pivot)) pivot = x;
  if (net::unix_ns_from_ntp(net::ntp_from_unix_ns(x), pivot) != x) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size >= 16) check_ns(read_i64(data), read_i64(data + 8));

  const net::ParsedNtp r = net::parse_ntp(data, size);
  if (net::to_string(r.error).empty()) __builtin_trap();
  if (!r.ok()) return 0;
  const net::NtpPacket& p = r.packet;

  // The header re-encodes to exactly the input's first 48 bytes.
  std::uint8_t out[net::kNtpHeaderSize];
  if (net::encode_ntp(p, out, sizeof out) != net::kNtpHeaderSize) __builtin_trap();
  if (std::memcmp(out, data, sizeof out) != 0) __builtin_trap();
  const net::ParsedNtp again = net::parse_ntp(out, sizeof out);
  if (!again.ok() || again.packet != p) __builtin_trap();

  const std::int64_t pivot = read_i64(data + 16);  // reference timestamp bytes
  for (const auto& t : {p.reference, p.origin, p.receive, p.transmit}) check_timestamp(t, pivot);

  // As a server: answer it (client mode only), and check the answer as its client would.
  const std::int64_t recv = read_i64(data + 24);  // origin bytes
  std::int64_t xmit = 0;
  if (__builtin_add_overflow(recv, static_cast<std::int64_t>(p.root_delay), &xmit)) xmit = recv;
  net::NtpServerParams params;
  params.stratum = static_cast<std::uint8_t>(1 + p.stratum % 15);
  params.precision = p.precision;
  params.reference_id = p.reference_id;
  params.reference_unix_ns = read_i64(data + 32);
  params.leap = static_cast<std::uint8_t>(p.leap == 3 ? 0 : p.leap);
  const auto reply = net::make_ntp_reply(p, recv, xmit, params);
  // parse_ntp gave VN 1..4 and xmt != 0; no reply only for other modes or a reply transmit
  // time that would be zero (an NTP era boundary).
  if (reply.has_value() != (p.mode == 3 && !net::ntp_from_unix_ns(xmit).is_zero()))
    __builtin_trap();
  if (reply) {
    std::uint8_t wire[net::kNtpHeaderSize];
    net::encode_ntp(*reply, wire, sizeof wire);
    const net::ParsedNtp parsed = net::parse_ntp(wire, sizeof wire);
    if (!parsed.ok() || parsed.packet != *reply) __builtin_trap();
    std::string why;
    const auto times = net::check_ntp_reply(parsed.packet, p.transmit, recv, &why);
    const bool expect_ok =
        !net::ntp_from_unix_ns(recv).is_zero() && !net::ntp_from_unix_ns(xmit).is_zero();
    if (times.has_value() != expect_ok) __builtin_trap();
    if (times && (times->t1_unix_ns != recv || times->t2_unix_ns != xmit)) __builtin_trap();
    if (!times && why.empty()) __builtin_trap();
  }

  // As a client: whatever it says, a reply that passes has ordered, representable times.
  std::string why;
  const auto times = net::check_ntp_reply(p, p.origin, pivot, &why);
  if (times && times->t2_unix_ns < times->t1_unix_ns) __builtin_trap();
  if (!times && why.empty()) __builtin_trap();
  return 0;
}
