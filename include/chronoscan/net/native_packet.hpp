// The native chronoscan time packet, version 1: a fixed-width big-endian request/response
// carrying the four timestamps of one exchange, optionally authenticated with
// HMAC-SHA256. The wire format is specified in docs/protocol.md.
//
// parse_native() is a parser of hostile input: every malformed packet is an error value,
// and it never reads outside [data, data + size).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::net {

inline constexpr std::uint32_t kNativeMagic = 0x43534E53;  // "CSNS"
inline constexpr std::uint8_t kNativeVersion = 1;
inline constexpr std::size_t kNativeSize = 56;      // unauthenticated
inline constexpr std::size_t kNativeAuthSize = 96;  // + nonce (8) + HMAC-SHA256 tag (32)
inline constexpr std::uint8_t kNativeFlagAuthenticated = 0x01;

enum class NativeType : std::uint8_t { kRequest = 1, kResponse = 2 };

/// One packet. t0 and t3 are client-clock nanoseconds, t1 and t2 server-clock nanoseconds
/// (see sync::Exchange); t3 never travels (it is 0 on the wire and the client fills it in
/// locally), and t1, t2 are 0 in requests.
struct NativePacket {
  NativeType type = NativeType::kRequest;
  bool authenticated = false;
  std::uint32_t client_id = 0;
  std::uint32_t key_id = 0;  ///< 0 when not authenticated
  std::uint64_t sequence = 0;
  std::int64_t t0 = 0;      ///< client send (client clock; echoed by the server)
  std::int64_t t1 = 0;      ///< server receive (server clock)
  std::int64_t t2 = 0;      ///< server send (server clock)
  std::int64_t t3 = 0;      ///< client receive (client clock; local only)
  std::uint64_t nonce = 0;  ///< only on the wire when authenticated
};

bool operator==(const NativePacket& a, const NativePacket& b);
inline bool operator!=(const NativePacket& a, const NativePacket& b) { return !(a == b); }

enum class PacketError {
  kNone,
  kTooShort,         ///< fewer bytes than the fixed header, or than kNativeSize
  kTooLong,          ///< more than kNativeAuthSize bytes
  kBadMagic,         ///< does not start with kNativeMagic
  kBadVersion,       ///< version other than kNativeVersion
  kBadType,          ///< type neither request nor response
  kBadFlags,         ///< a flag bit other than bit 0 is set
  kBadReserved,      ///< the reserved byte, or a field that must be 0 on the wire, is not 0
  kBadLength,        ///< size does not match the auth flag (56 without, 96 with)
  kNoKey,            ///< authenticated packet but no key configured
  kUnauthenticated,  ///< key configured but the packet is not authenticated
  kWrongKeyId,       ///< authenticated with a key id other than the configured key's
  kBadTag,           ///< the HMAC does not verify
};

/// A short lower-case description ("too short", "bad tag", ...).
std::string_view to_string(PacketError error);

struct ParsedNative {
  PacketError error = PacketError::kNone;
  NativePacket packet;  ///< meaningful only when ok(); default-constructed otherwise
  bool ok() const { return error == PacketError::kNone; }
};

/// Encodes `p` into out[0, capacity) and returns the size written: kNativeSize without a
/// key, kNativeAuthSize with one (kNativeAuthSize of capacity always suffices). With a
/// key the packet is authenticated: the flag is set, key_id is key->id() (p.key_id and
/// p.authenticated are not consulted), the nonce is p.nonce and the tag covers bytes
/// 0..63. Without a key, key_id is written as 0 and p.nonce is not sent. Fields that
/// are 0 on the wire are written as 0 whatever `p` holds: t3 always, t1 and t2 in a
/// request. Throws std::invalid_argument when out is null, capacity is too small, p.type
/// is not a NativeType, or p.authenticated is set but no key is given.
std::size_t encode_native(const NativePacket& p, const Key* key, std::uint8_t* out,
                          std::size_t capacity);

/// Parses data[0, size). With `key` non-null the packet must be authenticated with that
/// key (its id and a tag compared in constant time); with key == nullptr an authenticated
/// packet is kNoKey. Fields that must be 0 on the wire (the reserved byte, t3, t1 and t2
/// in a request, key_id when not authenticated) are checked: kBadReserved. The first
/// problem found is reported, checking in this order: the 8-byte fixed header (kTooShort
/// if shorter; magic, version, type, flags, reserved byte), then the size (kTooShort,
/// kTooLong, kBadLength), the must-be-zero fields, and last the authentication (kNoKey,
/// kUnauthenticated, kWrongKeyId, kBadTag), so the tag is only computed for a packet
/// that is otherwise well formed. `data` may be null only when size is 0.
ParsedNative parse_native(const std::uint8_t* data, std::size_t size, const Key* key);

/// Cheap classification for a socket shared with NTP: true if data starts with the native
/// magic. (An NTP header starting with the magic's first byte 0x43 would have version 0,
/// which no NTP version uses.)
bool looks_native(const std::uint8_t* data, std::size_t size);

/// The exchange a response completes: t0, t3 on the client clock, t1, t2 on the server
/// clock (t3 as filled in by the client). Check it with sync::validate().
sync::Exchange to_exchange(const NativePacket& response);

}  // namespace chronoscan::net
