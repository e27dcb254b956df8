// libFuzzer target: the chrony key-file parser and NTP MAC verification.
//
// Input: key-file text, optionally followed by a NUL byte and a packet. The text is parsed
// (any outcome but a crash is fine); keys that parse must sign a packet that then parses
// with the MAC where it was put and verifies, and stops verifying when a byte changes. The
// packet, hostile, is verified against the parsed keys and against a fixed keyring.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "chronoscan/net/ntp_auth.hpp"
#include "chronoscan/net/ntp_packet.hpp"

namespace net = chronoscan::net;

namespace {

const net::NtpKeyring& fixed_ring() {
  static const net::NtpKeyring ring = [] {
    std::string error;
    auto r = net::NtpKeyring::parse(
        "1 SHA256 HEX:7EA62AE64D190114D46D5A082F948EC17EA62AE64D190114D46D5A082F948EC1\n"
        "2 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n"
        "3 SHA1 HEX:933F62BE1D604E68A81B557F18CFA200483F5B70\n"
        "4 MD5 tulip\n5 SHA512 ASCII:crocus\n"
        "6 AES256 HEX:37DDCBC67BB902BCB8E995977FAB4D2B5642F5B32EBCEEE421921D97E5CBFE39\n",
        "fixed", &error);
    if (!r) __builtin_trap();
    return *r;
  }();
  return ring;
}

void verify_hostile(const net::NtpKeyring& ring, const std::uint8_t* p, std::size_t n) {
  const net::ParsedNtp q = net::parse_ntp(p, n);
  if (!q.ok()) return;
  if (q.mac_offset + q.mac_size != n || q.mac_offset < net::kNtpHeaderSize) __builtin_trap();
  const auto r = ring.verify(p, n, q.mac_offset, q.packet.version);
  if ((r == net::NtpAuthResult::kNoMac) != !q.has_mac()) __builtin_trap();
  if (net::to_string(r).empty()) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto* nul = static_cast<const std::uint8_t*>(std::memchr(data, 0, size));
  const std::size_t text_size = nul ? static_cast<std::size_t>(nul - data) : size;
  const std::string_view text(reinterpret_cast<const char*>(data), text_size);
  const std::uint8_t* packet = nul ? nul + 1 : nullptr;
  const std::size_t packet_size = nul ? size - text_size - 1 : 0;

  std::string error;
  const auto ring = net::NtpKeyring::parse(text, "fuzz", &error);
  if (!ring && error.rfind("fuzz:", 0) != 0) __builtin_trap();  // errors name the origin
  if (packet) verify_hostile(fixed_ring(), packet, packet_size);
  if (!ring) return 0;
  if (ring->empty()) __builtin_trap();
  for (std::size_t i = 1; i < ring->size(); ++i) {
    if (ring->keys()[i - 1].id() >= ring->keys()[i].id()) __builtin_trap();  // sorted, unique
  }
  if (packet) verify_hostile(*ring, packet, packet_size);

  // Each parsed key (the first few) signs a client request that then verifies.
  std::size_t checked = 0;
  for (const net::NtpKey& key : ring->keys()) {
    if (++checked > 4) break;
    if (ring->find(key.id()) != &key) __builtin_trap();
    for (int version : {3, 4}) {
      net::NtpPacket req = net::make_ntp_request(net::NtpTimestamp{0x01020304, 0x05060708});
      req.version = static_cast<std::uint8_t>(version);
      std::uint8_t buf[128];
      net::encode_ntp(req, buf, sizeof buf);
      const std::size_t n = net::append_ntp_mac(key, version, buf, 48, sizeof buf);
      if (n != 48 + 4 + key.digest_size_for(version)) __builtin_trap();
      const net::ParsedNtp q = net::parse_ntp(buf, n);
      if (!q.ok() || q.mac_offset != 48 || q.mac_size != n - 48) __builtin_trap();
      std::uint32_t id = 0;
      if (ring->verify(buf, n, 48, version, &id) != net::NtpAuthResult::kOk || id != key.id()) {
        __builtin_trap();
      }
      const std::size_t flip = (text_size + static_cast<std::size_t>(version)) % n;
      buf[flip] ^= 0x80;
      if (ring->verify(buf, n, 48, version) == net::NtpAuthResult::kOk) __builtin_trap();
    }
  }
  return 0;
}
