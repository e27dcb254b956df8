// NTPv4 packets (RFC 5905) for the time service's NTP compatibility: the 48-byte header,
// timestamp conversion between Unix-epoch nanoseconds and NTP's era-relative 32.32 fixed
// point, a minimal server reply, and a client request with a random cookie.
//
// parse_ntp() is a parser of hostile input: malformed packets are error values and it
// never reads outside [data, data + size).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace chronoscan::net {

inline constexpr std::size_t kNtpHeaderSize = 48;
/// Seconds from the NTP prime epoch (1900-01-01 00:00 UTC, era 0) to the Unix epoch.
inline constexpr std::int64_t kNtpUnixOffsetSeconds = 2'208'988'800;

/// An NTP timestamp: seconds and 2^-32 s fractions since the start of its era (era 0
/// began 1900-01-01; era 1 begins 2036-02-07 06:28:16 UTC). The era is not on the wire.
struct NtpTimestamp {
  std::uint32_t seconds = 0;
  std::uint32_t fraction = 0;
  bool is_zero() const { return seconds == 0 && fraction == 0; }
};
inline bool operator==(NtpTimestamp a, NtpTimestamp b) {
  return a.seconds == b.seconds && a.fraction == b.fraction;
}
inline bool operator!=(NtpTimestamp a, NtpTimestamp b) { return !(a == b); }

/// The NTP timestamp of a Unix-epoch (CLOCK_REALTIME) reading in ns, the fraction
/// rounded to the nearest 2^-32 s. Total for every int64 (any era).
NtpTimestamp ntp_from_unix_ns(std::int64_t unix_ns);

/// The Unix-epoch ns of `t` (the fraction rounded to the nearest ns), choosing the era
/// that puts it nearest to `pivot_unix_ns` (RFC 5905 sec. 6: within 68 years), or the
/// nearest representable one when that would leave the int64 range. For every int64 x,
/// unix_ns_from_ntp(ntp_from_unix_ns(x), p) == x when |x - p| < 68 years.
std::int64_t unix_ns_from_ntp(NtpTimestamp t, std::int64_t pivot_unix_ns);

/// The NTP header. Root delay and dispersion are the raw 16.16 fixed-point words.
struct NtpPacket {
  std::uint8_t leap = 0;      ///< LI, 0..3 (3 = unsynchronised)
  std::uint8_t version = 4;   ///< VN, 1..4 accepted
  std::uint8_t mode = 3;      ///< 1 sym. active, 2 sym. passive, 3 client, 4 server, 5 bcast
  std::uint8_t stratum = 0;   ///< 0 = kiss-o'-death, 1 primary, 2..15 secondary, 16 unsync
  std::int8_t poll = 0;       ///< log2 s
  std::int8_t precision = 0;  ///< log2 s
  std::uint32_t root_delay = 0;
  std::uint32_t root_dispersion = 0;
  std::uint32_t reference_id = 0;
  NtpTimestamp reference, origin, receive, transmit;
};
bool operator==(const NtpPacket& a, const NtpPacket& b);
inline bool operator!=(const NtpPacket& a, const NtpPacket& b) { return !(a == b); }

enum class NtpError {
  kNone,
  kTooShort,      ///< fewer than 48 bytes
  kBadVersion,    ///< VN not 1..4
  kBadMode,       ///< mode 0 (reserved), 6 (control) or 7 (private): not a time packet
  kBadLength,     ///< what follows the header is not valid extension fields and/or a MAC
  kZeroTransmit,  ///< transmit timestamp 0 (RFC 5905: a bogus packet)
};
std::string_view to_string(NtpError error);

struct ParsedNtp {
  NtpError error = NtpError::kNone;
  NtpPacket packet;  ///< meaningful only when ok()
  /// Where the MAC (key id + digest) starts and its size; mac_size 0 = no MAC (then
  /// mac_offset is the packet size). The MAC covers data[0, mac_offset). Only when ok().
  std::size_t mac_offset = 0;
  std::size_t mac_size = 0;
  bool ok() const { return error == NtpError::kNone; }
  bool has_mac() const { return mac_size != 0; }
};

/// Parses the header and checks (but does not interpret) the trailer: either nothing, a
/// legacy MAC (key id + digest: 20 or 24 bytes), or, in NTPv4 only, RFC 7822 extension
/// fields (each a multiple of 4 bytes, at least 16, and while more than 24 bytes remain)
/// followed by nothing or such a MAC. In NTPv1..3, which have no extension fields, the
/// whole trailer is a MAC of 20..68 bytes (a multiple of 4): chrony sends untruncated
/// SHA-2 digests in NTPv3 (include/chronoscan/net/ntp_auth.hpp). `data` may be null only
/// when size is 0.
ParsedNtp parse_ntp(const std::uint8_t* data, std::size_t size);

/// Writes the 48-byte header into out[0, capacity) and returns 48. Throws
/// std::invalid_argument when out is null, capacity < 48, or leap > 3, version > 7 or
/// mode > 7 (they would not fit their bits).
std::size_t encode_ntp(const NtpPacket& p, std::uint8_t* out, std::size_t capacity);

/// What a server says about itself in replies.
struct NtpServerParams {
  std::uint8_t stratum = 1;                 ///< 1..16
  std::int8_t precision = -20;              ///< log2 s (-20 ~ 1 us)
  std::uint32_t reference_id = 0x43534E53;  ///< "CSNS"; an IPv4 address above stratum 1
  std::int64_t reference_unix_ns = 0;  ///< last time the clock was set; 0 = unknown (sent as 0)
  std::uint32_t root_delay = 0;        ///< 16.16 s
  std::uint32_t root_dispersion = 0;   ///< 16.16 s
  std::uint8_t leap = 0;               ///< 0..3
};

/// The server (mode 4) reply to a client (mode 3) request, RFC 5905 sec. 9.2/Appendix A:
/// version and poll copied from the request, origin = request.transmit, receive and
/// transmit from our receive/send times, the rest from `params`. Returns nullopt (drop)
/// for a request that is not client mode (symmetric modes need peer state this server
/// does not keep), has a version outside 1..4, or a zero transmit timestamp, and when the
/// reply's own transmit timestamp would be zero (xmit_unix_ns at an NTP era boundary). Throws
/// std::invalid_argument for params with leap > 3 or stratum outside 1..16.
std::optional<NtpPacket> make_ntp_reply(const NtpPacket& request, std::int64_t recv_unix_ns,
                                        std::int64_t xmit_unix_ns, const NtpServerParams& params);

/// A client (mode 3, version 4) request carrying nothing about the client: every field 0
/// except the transmit timestamp, which is `cookie` (a random value to match the reply
/// against, as chrony does, rather than the client's clock). Throws std::invalid_argument
/// for a zero cookie (a zero transmit timestamp is bogus).
NtpPacket make_ntp_request(NtpTimestamp cookie, std::int8_t poll = 0);

/// A cookie from random_u64(), never zero.
NtpTimestamp random_ntp_cookie();

struct NtpReplyTimes {
  std::int64_t t1_unix_ns;  ///< server receive
  std::int64_t t2_unix_ns;  ///< server transmit
};

/// Checks a reply to the request carrying `cookie`: mode 4, origin == cookie (checked
/// before anything else the reply says, so an off-path forgery cannot make us act on a
/// kiss-o'-death), version 1..4, stratum 1..15 (0 is a kiss-o'-death), leap != 3,
/// nonzero receive and transmit, and transmit not before receive. Returns the server's
/// receive and transmit times as Unix ns (eras resolved against `pivot_unix_ns`, e.g.
/// the local clock), or nullopt with the reason in `why` (when non-null).
std::optional<NtpReplyTimes> check_ntp_reply(const NtpPacket& reply, NtpTimestamp cookie,
                                             std::int64_t pivot_unix_ns,
                                             std::string* why = nullptr);

}  // namespace chronoscan::net
