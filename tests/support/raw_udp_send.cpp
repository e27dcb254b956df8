// Test helper: sends one time request as a hand-built IPv4+UDP datagram through a raw
// socket (IP_HDRINCL), so the source address and port can be anything, port 0 and the
// limited broadcast included. Needs CAP_NET_RAW; meant to run inside a throw-away network
// namespace (`unshare -n`), never on a real network.
//
//   chronoscan-raw-udp-send SRC_IP SRC_PORT DST_IP DST_PORT native|ntp [COUNT]
//
// Exit status 0 when every datagram was handed to the kernel, 1 on an error (printed),
// 2 on bad arguments.
#include <arpa/inet.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "support/raw_udp.hpp"

namespace cn = chronoscan::net;

namespace {

bool parse_port(const char* s, std::uint16_t* out) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < 0 || v > 65535) return false;
  *out = static_cast<std::uint16_t>(v);
  return true;
}

std::vector<std::uint8_t> payload(const std::string& kind, std::uint64_t sequence) {
  std::vector<std::uint8_t> out(128);
  if (kind == "native") {
    cn::NativePacket p;
    p.client_id = 0xC0FFEE;
    p.sequence = sequence;
    p.t0 = 1'000'000'000LL;
    out.resize(cn::encode_native(p, nullptr, out.data(), out.size()));
  } else {
    const auto q =
        cn::make_ntp_request(cn::NtpTimestamp{0x01020304u, static_cast<std::uint32_t>(sequence)});
    out.resize(cn::encode_ntp(q, out.data(), out.size()));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6 || argc > 7) {
    std::fprintf(stderr, "usage: %s SRC_IP SRC_PORT DST_IP DST_PORT native|ntp [COUNT]\n", argv[0]);
    return 2;
  }
  in_addr src{}, dst{};
  std::uint16_t sport = 0, dport = 0;
  const std::string kind = argv[5];
  const long count = argc == 7 ? std::strtol(argv[6], nullptr, 10) : 1;
  if (inet_pton(AF_INET, argv[1], &src) != 1 || inet_pton(AF_INET, argv[3], &dst) != 1 ||
      !parse_port(argv[2], &sport) || !parse_port(argv[4], &dport) ||
      (kind != "native" && kind != "ntp") || count < 1 || count > 1000) {
    std::fprintf(stderr, "%s: bad arguments\n", argv[0]);
    return 2;
  }
  const std::string error = chronoscan::testing::send_raw_udp(
      src, sport, dst, dport, count,
      [&](long k) { return payload(kind, static_cast<std::uint64_t>(k + 1)); });
  if (!error.empty()) {
    std::fprintf(stderr, "%s: %s\n", argv[0], error.c_str());
    return 1;
  }
  return 0;
}
