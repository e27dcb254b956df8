#include "chronoscan/net/native_packet.hpp"

#include <stdexcept>

namespace chronoscan::net {

namespace {

constexpr std::size_t kHeaderSize = 8;   // magic, version, type, flags, reserved
constexpr std::size_t kSignedSize = 64;  // bytes covered by the tag
constexpr std::size_t kOffClientId = 8;
constexpr std::size_t kOffKeyId = 12;
constexpr std::size_t kOffSequence = 16;
constexpr std::size_t kOffT0 = 24;
constexpr std::size_t kOffT1 = 32;
constexpr std::size_t kOffT2 = 40;
constexpr std::size_t kOffT3 = 48;
constexpr std::size_t kOffNonce = 56;
constexpr std::size_t kOffTag = 64;
static_assert(kOffTag + Key::kTagSize == kNativeAuthSize);
static_assert(kOffNonce == kNativeSize);

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) {
    p[i] = static_cast<std::uint8_t>(v & 0xFF);
    v >>= 8;
  }
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 7; i >= 0; --i) {
    p[i] = static_cast<std::uint8_t>(v & 0xFF);
    v >>= 8;
  }
}
void put_i64(std::uint8_t* p, std::int64_t v) { put_u64(p, static_cast<std::uint64_t>(v)); }

std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}
/// Two's complement reinterpretation, without relying on implementation-defined
/// unsigned-to-signed conversion.
std::int64_t get_i64(const std::uint8_t* p) {
  const std::uint64_t u = get_u64(p);
  if (u <= static_cast<std::uint64_t>(INT64_MAX)) return static_cast<std::int64_t>(u);
  return -static_cast<std::int64_t>(~u) - 1;
}

ParsedNative failure(PacketError e) {
  ParsedNative r;
  r.error = e;
  return r;
}

}  // namespace

bool operator==(const NativePacket& a, const NativePacket& b) {
  return a.type == b.type && a.authenticated == b.authenticated && a.client_id == b.client_id &&
         a.key_id == b.key_id && a.sequence == b.sequence && a.t0 == b.t0 && a.t1 == b.t1 &&
         a.t2 == b.t2 && a.t3 == b.t3 && a.nonce == b.nonce;
}

std::string_view to_string(PacketError error) {
  switch (error) {
    case PacketError::kNone:
      return "ok";
    case PacketError::kTooShort:
      return "too short";
    case PacketError::kTooLong:
      return "too long";
    case PacketError::kBadMagic:
      return "bad magic";
    case PacketError::kBadVersion:
      return "unsupported version";
    case PacketError::kBadType:
      return "bad type";
    case PacketError::kBadFlags:
      return "unknown flags";
    case PacketError::kBadReserved:
      return "nonzero reserved field";
    case PacketError::kBadLength:
      return "length does not match the authentication flag";
    case PacketError::kNoKey:
      return "authenticated packet but no key configured";
    case PacketError::kUnauthenticated:
      return "packet not authenticated";
    case PacketError::kWrongKeyId:
      return "wrong key id";
    case PacketError::kBadTag:
      return "bad authentication tag";
  }
  return "unknown error";
}

std::size_t encode_native(const NativePacket& p, const Key* key, std::uint8_t* out,
                          std::size_t capacity) {
  if (out == nullptr) throw std::invalid_argument("encode_native: null output buffer");
  if (p.type != NativeType::kRequest && p.type != NativeType::kResponse) {
    throw std::invalid_argument("encode_native: type is neither request nor response");
  }
  if (p.authenticated && key == nullptr) {
    throw std::invalid_argument("encode_native: packet marked authenticated but no key given");
  }
  const std::size_t size = key ? kNativeAuthSize : kNativeSize;
  if (capacity < size) throw std::invalid_argument("encode_native: output buffer too small");

  const bool response = p.type == NativeType::kResponse;
  put_u32(out, kNativeMagic);
  out[4] = kNativeVersion;
  out[5] = static_cast<std::uint8_t>(p.type);
  out[6] = key ? kNativeFlagAuthenticated : 0;
  out[7] = 0;
  put_u32(out + kOffClientId, p.client_id);
  put_u32(out + kOffKeyId, key ? key->id() : 0);
  put_u64(out + kOffSequence, p.sequence);
  put_i64(out + kOffT0, p.t0);
  put_i64(out + kOffT1, response ? p.t1 : 0);
  put_i64(out + kOffT2, response ? p.t2 : 0);
  put_i64(out + kOffT3, 0);
  if (key) {
    put_u64(out + kOffNonce, p.nonce);
    const auto tag = key->hmac(out, kSignedSize);
    for (std::size_t i = 0; i < tag.size(); ++i) out[kOffTag + i] = tag[i];
  }
  return size;
}

ParsedNative parse_native(const std::uint8_t* data, std::size_t size, const Key* key) {
  if (data == nullptr && size != 0) throw std::invalid_argument("parse_native: null data");
  if (size < kHeaderSize) return failure(PacketError::kTooShort);
  if (get_u32(data) != kNativeMagic) return failure(PacketError::kBadMagic);
  if (data[4] != kNativeVersion) return failure(PacketError::kBadVersion);
  const std::uint8_t type = data[5];
  if (type != static_cast<std::uint8_t>(NativeType::kRequest) &&
      type != static_cast<std::uint8_t>(NativeType::kResponse)) {
    return failure(PacketError::kBadType);
  }
  const std::uint8_t flags = data[6];
  if ((flags & ~kNativeFlagAuthenticated) != 0) return failure(PacketError::kBadFlags);
  if (data[7] != 0) return failure(PacketError::kBadReserved);

  if (size < kNativeSize) return failure(PacketError::kTooShort);
  if (size > kNativeAuthSize) return failure(PacketError::kTooLong);
  const bool authenticated = (flags & kNativeFlagAuthenticated) != 0;
  if (size != (authenticated ? kNativeAuthSize : kNativeSize)) {
    return failure(PacketError::kBadLength);
  }

  ParsedNative r;
  NativePacket& p = r.packet;
  p.type = static_cast<NativeType>(type);
  p.authenticated = authenticated;
  p.client_id = get_u32(data + kOffClientId);
  p.key_id = get_u32(data + kOffKeyId);
  p.sequence = get_u64(data + kOffSequence);
  p.t0 = get_i64(data + kOffT0);
  p.t1 = get_i64(data + kOffT1);
  p.t2 = get_i64(data + kOffT2);
  p.t3 = 0;
  p.nonce = authenticated ? get_u64(data + kOffNonce) : 0;

  const bool request = p.type == NativeType::kRequest;
  if (get_u64(data + kOffT3) != 0 || (request && (p.t1 != 0 || p.t2 != 0)) ||
      (!authenticated && p.key_id != 0)) {
    return failure(PacketError::kBadReserved);
  }

  if (authenticated && key == nullptr) return failure(PacketError::kNoKey);
  if (!authenticated && key != nullptr) return failure(PacketError::kUnauthenticated);
  if (authenticated) {
    if (p.key_id != key->id()) return failure(PacketError::kWrongKeyId);
    if (!key->verify(data, kSignedSize, data + kOffTag)) return failure(PacketError::kBadTag);
  }
  return r;
}

bool looks_native(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr && size != 0) throw std::invalid_argument("looks_native: null data");
  return size >= 4 && get_u32(data) == kNativeMagic;
}

sync::Exchange to_exchange(const NativePacket& response) {
  return sync::Exchange{
      sync::ClientTime::from_ns(response.t0), sync::ServerTime::from_ns(response.t1),
      sync::ServerTime::from_ns(response.t2), sync::ClientTime::from_ns(response.t3)};
}

}  // namespace chronoscan::net
