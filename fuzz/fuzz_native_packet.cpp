// libFuzzer target: the native packet parser (docs/protocol.md), without a key, with a
// key, and with the tag of a 96-byte input made valid so that the accepted
// authenticated path is reached too. Whatever parses must re-encode to exactly the
// input bytes (the encoding is canonical) and parse back to the same packet.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/native_packet.hpp"

namespace net = chronoscan::net;

namespace {

/// Bytes 00 01 .. 1f, id 7: the key the authenticated seeds in fuzz/corpus/native_packet
/// were made with.
const net::Key& fuzz_key() {
  static const std::optional<net::Key> key = net::Key::from_hex(
      "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f", 7, nullptr);
  if (!key) __builtin_trap();
  return *key;
}

net::ParsedNative check(const std::uint8_t* data, std::size_t size, const net::Key* key) {
  const net::ParsedNative r = net::parse_native(data, size, key);
  if (net::to_string(r.error).empty()) __builtin_trap();
  if (!r.ok()) {
    if (r.packet != net::NativePacket{}) __builtin_trap();  // no partial packet on failure
    return r;
  }
  if (!net::looks_native(data, size)) __builtin_trap();
  if (r.packet.authenticated != (key != nullptr)) __builtin_trap();
  std::uint8_t out[net::kNativeAuthSize];
  const std::size_t n = net::encode_native(r.packet, key, out, sizeof out);
  if (n != size || std::memcmp(out, data, n) != 0) __builtin_trap();
  const net::ParsedNative again = net::parse_native(out, n, key);
  if (!again.ok() || again.packet != r.packet) __builtin_trap();
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const net::Key& key = fuzz_key();
  const auto plain = check(data, size, nullptr);
  const auto keyed = check(data, size, &key);
  // The same bytes can never be accepted both with and without a key.
  if (plain.ok() && keyed.ok()) __builtin_trap();

  if (size == net::kNativeAuthSize) {
    std::uint8_t signed_copy[net::kNativeAuthSize];
    std::memcpy(signed_copy, data, size);
    const auto tag = key.hmac(signed_copy, 64);
    std::memcpy(signed_copy + 64, tag.data(), tag.size());
    const auto r = check(signed_copy, size, &key);
    if (r.error == net::PacketError::kBadTag) __builtin_trap();  // the tag is right
  }
  return 0;
}
