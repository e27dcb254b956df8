// NTP symmetric-key MACs: AES-CMAC (RFC 4493 / NIST SP 800-38B vectors), H(key || packet)
// for the hash types (FIPS 180 / RFC 1321 "abc" vectors), chrony's truncation rule, MAC
// round trips, the chrony key-file parser, and the server's NTP authentication (in
// process; tests/live/test_live_chrony_auth.cpp does it with chronyd).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/ntp_auth.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/net/udp_socket.hpp"
#include "support/bytes.hpp"

namespace net = chronoscan::net;
using net::NtpAuthResult;
using net::NtpKeyType;

namespace {

using chronoscan::testing::bytes_of;
using chronoscan::testing::from_hex;
using chronoscan::testing::to_hex;

// ---- AES-CMAC ----------------------------------------------------------------------

TEST(NtpAuth, AesCmacRfc4493Vectors) {
  const auto k128 = from_hex("2b7e151628aed2a6abf7158809cf4f3c");
  const auto k256 = from_hex("603deb1015ca71be2b73aef0857d77811f352c073b6108d72d9810a30914dff4");
  const std::string m =
      "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
      "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710";
  struct Case {
    const std::vector<std::uint8_t>* key;
    std::size_t bytes;
    const char* tag;
  };
  const Case cases[] = {
      // RFC 4493 sec. 4, examples 1-4 (AES-128).
      {&k128, 0, "bb1d6929e95937287fa37d129b756746"},
      {&k128, 16, "070a16b46b4d4144f79bdd9dd04a287c"},
      {&k128, 40, "dfa66747de9ae63030ca32611497c827"},
      {&k128, 64, "51f0bebf7e3b9d92fc49741779363cfe"},
      // NIST SP 800-38B appendix D.3 (AES-256).
      {&k256, 0, "028962f61b7bf89efc6b551f4667d983"},
      {&k256, 16, "28a7023f452e8f82bd4bf28d8c37c35c"},
      {&k256, 40, "aaf3d8f1de5640c232f5b169b9c911e6"},
      {&k256, 64, "e1992190549f6ed5696a2c056c315410"},
  };
  const auto msg = from_hex(m);
  for (const auto& c : cases) {
    SCOPED_TRACE(std::to_string(c.key->size() * 8) + "-bit key, " + std::to_string(c.bytes));
    EXPECT_EQ(to_hex(net::aes_cmac(c.key->data(), c.key->size(), msg.data(), c.bytes)), c.tag);
    // The same through an NtpKey (the digest is the whole CMAC, 16 bytes).
    const net::NtpKey key(1, c.key->size() == 16 ? NtpKeyType::kAes128 : NtpKeyType::kAes256,
                          *c.key);
    std::uint8_t out[64];
    ASSERT_EQ(key.digest(msg.data(), c.bytes, out, sizeof out), 16u);
    EXPECT_EQ(to_hex(out, 16), c.tag);
  }
  EXPECT_THROW(net::aes_cmac(k128.data(), 15, msg.data(), 1), std::invalid_argument);
}

// ---- Hash types: H(key || data) ------------------------------------------------------

TEST(NtpAuth, HashOfKeyThenData) {
  // With key "ab" and data "c" the digest is H("abc"): the FIPS 180-4 / RFC 1321 vectors.
  struct Case {
    NtpKeyType type;
    const char* abc;
  };
  const Case cases[] = {
      {NtpKeyType::kMd5, "900150983cd24fb0d6963f7d28e17f72"},
      {NtpKeyType::kSha1, "a9993e364706816aba3e25717850c26c9cd0d89d"},
      {NtpKeyType::kSha256, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"},
      {NtpKeyType::kSha512,
       "ddaf35a193617abacc417349ae20413112e6fa4e89a97ea20a9eeee64b55d39a"
       "2192992a274fc1a836ba3c23a3feebbd454d4423643ce80e2a9ac94fa54ca49f"},
      {NtpKeyType::kSha3_256, "3a985da74fe225b2045c172d6bd390bd855f086e3e9d525b46bfe24511431532"},
  };
  const auto c_byte = bytes_of("c");
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(net::to_string(c.type)));
    const net::NtpKey key(7, c.type, bytes_of("ab"));
    std::uint8_t out[64];
    const std::size_t n = key.digest(c_byte.data(), 1, out, sizeof out);
    EXPECT_EQ(n, net::ntp_digest_size(c.type));
    EXPECT_EQ(to_hex(out, n), c.abc);
    // Truncated on request: the prefix.
    EXPECT_EQ(key.digest(c_byte.data(), 1, out, 10), 10u);
    EXPECT_EQ(to_hex(out, 10), std::string(c.abc).substr(0, 20));
  }
}

// chrony's rule: at most 20 digest bytes in NTPv4, the whole digest in NTPv1..3.
TEST(NtpAuth, DigestSizePerVersion) {
  struct Case {
    NtpKeyType type;
    std::size_t v4, v3;
  };
  const Case cases[] = {
      {NtpKeyType::kMd5, 16, 16},    {NtpKeyType::kSha1, 20, 20},   {NtpKeyType::kSha256, 20, 32},
      {NtpKeyType::kSha384, 20, 48}, {NtpKeyType::kSha512, 20, 64}, {NtpKeyType::kSha3_224, 20, 28},
      {NtpKeyType::kAes128, 16, 16}, {NtpKeyType::kAes256, 16, 16},
  };
  for (const auto& c : cases) {
    const std::size_t key_size = c.type == NtpKeyType::kAes256 ? 32 : 16;
    const net::NtpKey key(1, c.type, std::vector<std::uint8_t>(key_size, 0x11));
    EXPECT_EQ(key.digest_size_for(4), c.v4) << net::to_string(c.type);
    EXPECT_EQ(key.digest_size_for(3), c.v3) << net::to_string(c.type);
  }
}

// ---- MAC round trips and verification ---------------------------------------------

net::NtpKeyring ring_of(const std::string& text) {
  std::string error;
  auto ring = net::NtpKeyring::parse(text, "test", &error);
  EXPECT_TRUE(ring.has_value()) << error;
  return ring ? *ring : net::NtpKeyring();
}

std::vector<std::uint8_t> request(int version) {
  net::NtpPacket p = net::make_ntp_request(net::NtpTimestamp{0x12345678, 0x9abcdef0});
  p.version = static_cast<std::uint8_t>(version);
  std::vector<std::uint8_t> b(128);
  net::encode_ntp(p, b.data(), b.size());
  return b;
}

TEST(NtpAuth, MacRoundTripAndTampering) {
  const auto ring = ring_of(
      "1 SHA1 HEX:933F62BE1D604E68A81B557F18CFA200483F5B70\n"
      "2 SHA256 HEX:7EA62AE64D190114D46D5A082F948EC17EA62AE64D190114\n"
      "3 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n"
      "4 AES256 HEX:37DDCBC67BB902BCB8E995977FAB4D2B5642F5B32EBCEEE421921D97E5CBFE39\n"
      "5 SHA512 ASCII:a-long-enough-passphrase\n"
      "6 MD5 tulip-hyacinth-crocus\n");
  for (const auto& key : ring.keys()) {
    for (int version : {1, 2, 3, 4}) {
      SCOPED_TRACE(std::string(net::to_string(key.type())) + " v" + std::to_string(version));
      auto b = request(version);
      const std::size_t n = net::append_ntp_mac(key, version, b.data(), 48, b.size());
      EXPECT_EQ(n, 48 + 4 + key.digest_size_for(version));
      b.resize(n);
      // It parses as a packet with that MAC, and verifies.
      const auto parsed = net::parse_ntp(b.data(), b.size());
      ASSERT_TRUE(parsed.ok()) << net::to_string(parsed.error);
      ASSERT_EQ(parsed.mac_offset, 48u);
      ASSERT_EQ(parsed.mac_size, n - 48);
      std::uint32_t id = 0;
      EXPECT_EQ(ring.verify(b.data(), b.size(), 48, version, &id), NtpAuthResult::kOk);
      EXPECT_EQ(id, key.id());
      // Every flipped bit, in the header, the key id or the digest, is caught.
      for (std::size_t i = 0; i < b.size(); ++i) {
        auto t = b;
        t[i] ^= 0x01;
        const auto r = ring.verify(t.data(), t.size(), 48, version);
        EXPECT_TRUE(r == NtpAuthResult::kBadMac || (i >= 48 && i < 52)) << "byte " << i;
        EXPECT_NE(r, NtpAuthResult::kOk) << "byte " << i;
      }
      // A digest cut short or padded is not this key's MAC.
      EXPECT_EQ(ring.verify(b.data(), b.size() - 4, 48, version), NtpAuthResult::kBadMac);
      auto longer = b;
      longer.insert(longer.end(), 4, 0);
      EXPECT_EQ(ring.verify(longer.data(), longer.size(), 48, version), NtpAuthResult::kBadMac);
    }
  }
}

TEST(NtpAuth, VerifyOutcomes) {
  const auto ring = ring_of("1 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n");
  auto b = request(4);
  EXPECT_EQ(ring.verify(b.data(), 48, 48, 4), NtpAuthResult::kNoMac);
  const std::size_t n = net::append_ntp_mac(*ring.find(1), 4, b.data(), 48, b.size());
  b[48 + 3] = 9;  // key id 9
  std::uint32_t id = 0;
  EXPECT_EQ(ring.verify(b.data(), n, 48, 4, &id), NtpAuthResult::kUnknownKey);
  EXPECT_EQ(id, 9u);
  EXPECT_EQ(ring.verify(b.data(), 50, 48, 4), NtpAuthResult::kBadMac);  // no room for an id
  EXPECT_EQ(ring.verify(b.data(), 40, 48, 4), NtpAuthResult::kBadMac);  // offset past the end
  // The same key under another name (a different key file) does not verify.
  const auto other = ring_of("1 AES128 HEX:7EA62AE64D190114D46D5A082F948EC2\n");
  b[48 + 3] = 1;
  EXPECT_EQ(ring.verify(b.data(), n, 48, 4), NtpAuthResult::kOk);
  EXPECT_EQ(other.verify(b.data(), n, 48, 4), NtpAuthResult::kBadMac);
}

// chrony accepts an untruncated digest in NTPv4 too (older chrony clients sent one), but
// only when it is whole: a MAC longer than 24 bytes is checked against the full digest.
TEST(NtpAuth, LongMacInNtpv4LikeChrony) {
  const auto ring = ring_of("2 SHA256 HEX:7EA62AE64D190114D46D5A082F948EC17EA62AE64D190114\n");
  auto b = request(4);
  const std::size_t n = net::append_ntp_mac(*ring.find(2), 3, b.data(), 48, b.size());  // 32 B
  ASSERT_EQ(n, 48u + 36u);
  EXPECT_EQ(ring.verify(b.data(), n, 48, 4), NtpAuthResult::kOk);
  // 24 of those bytes (an NTPv4-sized MAC with 20 digest bytes) verify too; 28 do not.
  EXPECT_EQ(ring.verify(b.data(), 48 + 24, 48, 4), NtpAuthResult::kOk);
  EXPECT_EQ(ring.verify(b.data(), 48 + 28, 48, 4), NtpAuthResult::kBadMac);
  // In NTPv3 the digest must be whole.
  EXPECT_EQ(ring.verify(b.data(), 48 + 24, 48, 3), NtpAuthResult::kBadMac);
}

TEST(NtpAuth, AppendPreconditions) {
  const auto ring = ring_of("1 SHA1 HEX:933F62BE1D604E68A81B557F18CFA200483F5B70\n");
  const net::NtpKey& key = *ring.find(1);
  std::vector<std::uint8_t> b(72);
  EXPECT_THROW(net::append_ntp_mac(key, 4, b.data(), 48, 71), std::invalid_argument);
  EXPECT_THROW(net::append_ntp_mac(key, 4, b.data(), 47, 72), std::invalid_argument);
  EXPECT_THROW(net::append_ntp_mac(key, 4, nullptr, 48, 72), std::invalid_argument);
  EXPECT_EQ(net::append_ntp_mac(key, 4, b.data(), 48, 72), 72u);
}

// ---- Key-file parser ---------------------------------------------------------------

// The secret used in malformed lines: no error message may contain it.
constexpr const char* kSecret = "S3CRETS3CRET";

TEST(NtpAuth, KeyFileParser) {
  struct Case {
    const char* name;
    std::string text;
    const char* error;  ///< substring of the error; null = parses
    std::size_t keys = 0;
  };
  const std::string sec = kSecret;
  const std::string l2047 = "1 ASCII:" + std::string(2047 - 8, 'k');
  const std::string l2048 = "1 ASCII:" + std::string(2048 - 8, 'k');
  const Case cases[] = {
      {"chrony.conf(5) example",
       "10 tulip\n11 hyacinth\n20 MD5 ASCII:crocus\n"
       "25 SHA1 HEX:933F62BE1D604E68A81B557F18CFA200483F5B70\n"
       "30 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n"
       "31 AES256 HEX:37DDCBC67BB902BCB8E995977FAB4D2B5642F5B32EBCEEE421921D97E5CBFE39\n",
       nullptr, 6},
      {"comments, blanks, CRLF, tabs",
       "# c\n! c\n; c\n% c\n\n   \n\t2\tSHA256\tHEX:00112233445566778899aabbccddeeff\r\n", nullptr,
       1},
      {"lower-case hex, no final newline", "4294967295 SHA1 HEX:00112233445566778899aabbccddeeff",
       nullptr, 1},
      {"line of 2047 characters", l2047 + "\n", nullptr, 1},
      {"line of 2048 characters", l2048 + "\n", "test:1: line longer than 2047", 0},
      {"empty", "", "test: no keys", 0},
      {"only comments", "# nothing\n", "test: no keys", 0},
      {"one word", "1\n", "test:1: expected \"ID [TYPE] KEY\"", 0},
      {"four words", "1 SHA1 " + sec + " extra\n", "test:1: expected \"ID [TYPE] KEY\"", 0},
      {"trailing comment is a fourth word", "1 SHA1 " + sec + " #c\n", "test:1: expected", 0},
      {"key id 0", "0 SHA1 " + sec + "\n", "test:1: key id must be", 0},
      {"key id 2^32", "4294967296 SHA1 " + sec + "\n", "test:1: key id must be", 0},
      {"key id not decimal", "0x10 SHA1 " + sec + "\n", "test:1: key id must be", 0},
      {"negative key id", "-1 SHA1 " + sec + "\n", "test:1: key id must be", 0},
      {"bad type", "# k\n1 SHA2 " + sec + "\n", "test:2: key 1: unknown key type", 0},
      {"type in lower case", "1 sha256 " + sec + "\n", "key type must be upper case", 0},
      {"TIGER unsupported", "1 TIGER " + sec + "\n", "key type not supported here", 0},
      {"key in the type's place", "1 HEX:" + sec + " HEX:" + sec + "\n", "unknown key type", 0},
      {"bad hex", "1 SHA1 HEX:00112233445566778899aabbccddeefg\n",
       "test:1: key 1: HEX: key has a character that is not a hex digit at position 32", 0},
      {"odd hex", "1 SHA1 HEX:001\n", "even, nonzero number of hex digits (has 3)", 0},
      {"empty hex", "1 SHA1 HEX:\n", "even, nonzero number of hex digits (has 0)", 0},
      {"empty ASCII", "1 SHA1 ASCII:\n", "test:1: key 1: empty key", 0},
      {"AES128 key of 15 bytes", "1 AES128 HEX:00112233445566778899aabbccddee\n",
       "AES128 needs a key of exactly 128 bits (has 120)", 0},
      {"AES256 key of 16 bytes", "1 AES256 HEX:00112233445566778899aabbccddeeff\n",
       "AES256 needs a key of exactly 256 bits (has 128)", 0},
      {"duplicate id", "5 SHA1 " + sec + "\n\n5 AES128 HEX:00112233445566778899aabbccddeeff\n",
       "test:3: duplicate key id 5 (also on line 1)", 0},
      {"NUL in a line", std::string("1 SHA1 ab\0cd\n", 13), "test:1: NUL character", 0},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::string error;
    const auto ring = net::NtpKeyring::parse(c.text, "test", &error);
    if (c.error == nullptr) {
      ASSERT_TRUE(ring.has_value()) << error;
      EXPECT_EQ(ring->size(), c.keys);
    } else {
      EXPECT_FALSE(ring.has_value());
      EXPECT_NE(error.find(c.error), std::string::npos) << error;
      EXPECT_EQ(error.find(kSecret), std::string::npos) << error;
      EXPECT_EQ(error.find("kkkkkkkk"), std::string::npos) << error;
    }
  }
}

TEST(NtpAuth, KeyFileContentAndOrder) {
  const auto ring = ring_of(
      "31 AES256 HEX:37DDCBC67BB902BCB8E995977FAB4D2B5642F5B32EBCEEE421921D97E5CBFE39\n"
      "10 tulip\n20 SHA512 ASCII:crocus\n");
  ASSERT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring.keys()[0].id(), 10u);
  EXPECT_EQ(ring.keys()[2].id(), 31u);
  EXPECT_EQ(ring.find(10)->type(), NtpKeyType::kMd5);  // chrony's default type
  EXPECT_EQ(ring.find(10)->size(), 5u);                // "tulip"
  EXPECT_EQ(ring.find(20)->size(), 6u);                // "crocus" after ASCII:
  EXPECT_EQ(ring.find(31)->type(), NtpKeyType::kAes256);
  EXPECT_EQ(ring.find(31)->size(), 32u);
  EXPECT_EQ(ring.find(11), nullptr);
  EXPECT_EQ(ring.find(0), nullptr);
}

class NtpKeyFile : public ::testing::Test {
 protected:
  void SetUp() override { path_ = ::testing::TempDir() + "ntp_keys_" + std::to_string(::getpid()); }
  void TearDown() override { ::unlink(path_.c_str()); }
  void write(const std::string& text, mode_t mode) {
    std::ofstream(path_, std::ios::trunc) << text;
    ASSERT_EQ(::chmod(path_.c_str(), mode), 0);
  }
  std::string path_;
};

TEST_F(NtpKeyFile, PermissionAndWeakKeyWarnings) {
  write("1 AES128 HEX:00112233445566778899aabbccddeeff\n", 0600);
  std::string error;
  std::vector<std::string> warnings{"stale"};
  auto ring = net::NtpKeyring::load(path_, &error, &warnings);
  ASSERT_TRUE(ring) << error;
  EXPECT_TRUE(warnings.empty());

  write("1 AES128 HEX:00112233445566778899aabbccddeeff\n", 0644);
  ring = net::NtpKeyring::load(path_, &error, &warnings);
  ASSERT_TRUE(ring) << error;
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("accessible by group or others (mode 0644)"), std::string::npos)
      << warnings[0];

  write("# c\n7 tulip\n", 0600);
  ring = net::NtpKeyring::load(path_, &error, &warnings);
  ASSERT_TRUE(ring) << error;
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find(path_ + ":2: key 7 uses MD5, which is weak"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("shorter than 80 bits"), std::string::npos) << warnings[1];
  EXPECT_EQ(warnings[0].find("tulip"), std::string::npos);
}

TEST_F(NtpKeyFile, LoadErrorsNameThePath) {
  std::string error;
  EXPECT_FALSE(net::NtpKeyring::load(path_ + ".missing", &error));
  EXPECT_NE(error.find(path_ + ".missing: cannot open"), std::string::npos) << error;
  write("1 SHA1 HEX:zz\n", 0600);
  EXPECT_FALSE(net::NtpKeyring::load(path_, &error));
  EXPECT_NE(error.find(path_ + ":1: key 1: HEX:"), std::string::npos) << error;
  EXPECT_FALSE(net::NtpKeyring::load("/", &error));
  EXPECT_NE(error.find("/: not a regular file"), std::string::npos) << error;
  write(std::string(net::NtpKeyring::kMaxFileBytes + 1, '#'), 0600);
  EXPECT_FALSE(net::NtpKeyring::load(path_, &error));
  EXPECT_NE(error.find("larger than"), std::string::npos) << error;
}

// ---- The server's NTP path ----------------------------------------------------------

class NtpAuthServer : public ::testing::Test {
 protected:
  void start(bool require_auth, bool with_keys = true) {
    net::TimeServerOptions o;
    o.listen.push_back(*net::parse_endpoint("127.0.0.1:0", nullptr));
    if (with_keys) {
      o.ntp_keys = ring_of(
          "1 SHA256 HEX:7EA62AE64D190114D46D5A082F948EC17EA62AE64D190114D46D5A082F948EC1\n"
          "2 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n"
          "3 SHA512 ASCII:a-passphrase-for-sha512\n");
      ring_ = *o.ntp_keys;
    }
    o.ntp_require_auth = require_auth;
    server_ = std::make_unique<net::TimeServer>(o);
    to_ = server_->endpoints().at(0);
    client_ = net::UdpSocket::bind(*net::parse_endpoint("127.0.0.1:0", nullptr));
    client_.set_nonblocking(true);
  }

  /// Sends `req`, lets the server answer, returns the reply (empty: none).
  std::vector<std::uint8_t> exchange(const std::vector<std::uint8_t>& req) {
    EXPECT_TRUE(client_.send_to(req.data(), req.size(), to_));
    server_->poll_once(200'000'000);
    std::vector<std::uint8_t> reply(512);
    for (int i = 0; i < 50; ++i) {
      const auto d = client_.receive(reply.data(), reply.size());
      if (d) {
        reply.resize(d->size);
        return reply;
      }
      server_->poll_once(10'000'000);
    }
    return {};
  }

  /// A client request of `version` signed with key `id` (0: no MAC).
  std::vector<std::uint8_t> signed_request(int version, std::uint32_t id) {
    auto b = request(version);
    std::size_t n = 48;
    if (id != 0) n = net::append_ntp_mac(*ring_.find(id), version, b.data(), 48, b.size());
    b.resize(n);
    return b;
  }

  net::NtpKeyring ring_;
  std::unique_ptr<net::TimeServer> server_;
  net::Endpoint to_;
  net::UdpSocket client_;
};

TEST_F(NtpAuthServer, AnswersWithTheRequestsKeyAndVersion) {
  start(false);
  struct Case {
    int version;
    std::uint32_t key;
    std::size_t reply_size;
  };
  const Case cases[] = {{3, 1, 48 + 36}, {4, 1, 48 + 24}, {4, 2, 48 + 20},
                        {3, 3, 48 + 68}, {4, 3, 48 + 24}, {4, 0, 48}};
  std::uint64_t authenticated = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE("v" + std::to_string(c.version) + " key " + std::to_string(c.key));
    const auto req = signed_request(c.version, c.key);
    const auto reply = exchange(req);
    ASSERT_EQ(reply.size(), c.reply_size);
    EXPECT_LE(reply.size(), req.size());  // never larger than the request
    const auto parsed = net::parse_ntp(reply.data(), reply.size());
    ASSERT_TRUE(parsed.ok()) << net::to_string(parsed.error);
    EXPECT_EQ(parsed.packet.mode, 4);
    EXPECT_EQ(parsed.packet.version, c.version);
    EXPECT_EQ(parsed.packet.origin, (net::NtpTimestamp{0x12345678, 0x9abcdef0}));
    std::uint32_t id = 0;
    const auto r = ring_.verify(reply.data(), reply.size(), parsed.mac_offset, c.version, &id);
    if (c.key == 0) {
      EXPECT_EQ(r, NtpAuthResult::kNoMac);
    } else {
      EXPECT_EQ(r, NtpAuthResult::kOk);
      EXPECT_EQ(id, c.key);
      ++authenticated;
    }
  }
  const auto st = server_->stats();
  EXPECT_EQ(st.answered_ntp, std::size(cases));
  EXPECT_EQ(st.answered_ntp_authenticated, authenticated);
  EXPECT_EQ(st.dropped_ntp_bad_mac, 0u);
  const std::string json = server_->status_json();
  EXPECT_NE(json.find("\"answered_ntp_authenticated\":5"), std::string::npos) << json;
}

TEST_F(NtpAuthServer, BadOrUnknownMacIsADroppedRequest) {
  start(false);
  auto tampered = signed_request(4, 2);
  tampered[40] ^= 1;  // the transmit timestamp, under the MAC
  EXPECT_TRUE(exchange(tampered).empty());
  auto unknown = signed_request(3, 1);
  unknown[51] = 7;  // key id 7: not in the keyring
  EXPECT_TRUE(exchange(unknown).empty());
  auto short_digest = signed_request(3, 1);
  short_digest.resize(48 + 24);  // SHA256 in NTPv3 must be whole
  EXPECT_TRUE(exchange(short_digest).empty());
  const auto st = server_->stats();
  EXPECT_EQ(st.dropped_ntp_bad_mac, 3u);
  EXPECT_EQ(st.answered_ntp, 0u);
  EXPECT_NE(server_->status_json().find("\"dropped_ntp_bad_mac\":3"), std::string::npos);
}

TEST_F(NtpAuthServer, RequireAuthDropsRequestsWithoutMac) {
  start(true);
  EXPECT_TRUE(exchange(signed_request(4, 0)).empty());
  EXPECT_FALSE(exchange(signed_request(4, 2)).empty());
  const auto st = server_->stats();
  EXPECT_EQ(st.dropped_ntp_unauthenticated, 1u);
  EXPECT_EQ(st.answered_ntp_authenticated, 1u);
  EXPECT_EQ(st.answered_ntp, 1u);
}

TEST(NtpAuthServerOptions, RequireAuthNeedsKeys) {
  net::TimeServerOptions o;
  o.listen.push_back(*net::parse_endpoint("127.0.0.1:0", nullptr));
  o.ntp_require_auth = true;
  EXPECT_NE(o.validate().find("ntp_require_auth needs ntp_keys"), std::string::npos);
  EXPECT_THROW(net::TimeServer{o}, std::invalid_argument);
}

}  // namespace
