// HMAC-SHA256 keys (RFC 4231 vectors, hex and key-file parsing), the replay window
// against a reference model, and the random source.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/net/auth.hpp"
#include "support/bytes.hpp"

namespace net = chronoscan::net;

namespace {

using chronoscan::testing::bytes_of;
using chronoscan::testing::to_hex;

// ---- RFC 4231 test vectors (HMAC-SHA-256) ------------------------------------------

struct Rfc4231Case {
  int number;
  std::vector<std::uint8_t> key;
  std::vector<std::uint8_t> data;
  std::string hmac_sha256;  // hex; test case 5 gives only the first 128 bits
};

std::vector<Rfc4231Case> rfc4231_cases() {
  std::vector<std::uint8_t> tc4_key;
  for (int i = 1; i <= 25; ++i) tc4_key.push_back(static_cast<std::uint8_t>(i));
  return {
      {1, std::vector<std::uint8_t>(20, 0x0b), bytes_of("Hi There"),
       "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"},
      {2, bytes_of("Jefe"), bytes_of("what do ya want for nothing?"),
       "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"},
      {3, std::vector<std::uint8_t>(20, 0xaa), std::vector<std::uint8_t>(50, 0xdd),
       "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe"},
      {4, tc4_key, std::vector<std::uint8_t>(50, 0xcd),
       "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b"},
      {5, std::vector<std::uint8_t>(20, 0x0c), bytes_of("Test With Truncation"),
       "a3b6167473100ee06e0c796c2955552b"},
      {6, std::vector<std::uint8_t>(131, 0xaa),
       bytes_of("Test Using Larger Than Block-Size Key - Hash Key First"),
       "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"},
      {7, std::vector<std::uint8_t>(131, 0xaa),
       bytes_of("This is a test using a larger than block-size key and a larger than "
                "block-size data. The key needs to be hashed before being used by the HMAC "
                "algorithm."),
       "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2"},
  };
}

TEST(Hmac, Rfc4231TestVectors) {
  for (const auto& tc : rfc4231_cases()) {
    SCOPED_TRACE("RFC 4231 test case " + std::to_string(tc.number));
    const auto tag = net::hmac_sha256(tc.key.data(), tc.key.size(), tc.data.data(), tc.data.size());
    EXPECT_EQ(to_hex(tag).substr(0, tc.hmac_sha256.size()), tc.hmac_sha256);
  }
}

TEST(Hmac, Rfc4231VectorsThroughKeyWhereTheKeyLengthIsAllowed) {
  int checked = 0;
  for (const auto& tc : rfc4231_cases()) {
    if (tc.key.size() < net::Key::kMinBytes || tc.key.size() > net::Key::kMaxBytes) continue;
    SCOPED_TRACE("RFC 4231 test case " + std::to_string(tc.number));
    std::string error;
    const auto key = net::Key::from_hex(to_hex(tc.key), 42, &error);
    ASSERT_TRUE(key) << error;
    EXPECT_EQ(key->id(), 42u);
    EXPECT_EQ(key->size(), tc.key.size());
    const auto tag = key->hmac(tc.data.data(), tc.data.size());
    EXPECT_EQ(to_hex(tag).substr(0, tc.hmac_sha256.size()), tc.hmac_sha256);
    if (tc.hmac_sha256.size() == 64) {
      EXPECT_TRUE(key->verify(tc.data.data(), tc.data.size(), tag.data()));
    }
    ++checked;
  }
  EXPECT_EQ(checked, 4);  // test cases 1, 3, 4, 5 (2 is too short, 6 and 7 too long)
}

TEST(Hmac, VerifyRejectsAnyChangedBitOfDataOrTag) {
  const auto key = net::Key::from_hex(std::string(64, '7'), 1, nullptr);
  ASSERT_TRUE(key);
  std::vector<std::uint8_t> data(40);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 37);
  auto tag = key->hmac(data.data(), data.size());
  ASSERT_TRUE(key->verify(data.data(), data.size(), tag.data()));
  for (std::size_t bit = 0; bit < data.size() * 8; ++bit) {
    data[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    EXPECT_FALSE(key->verify(data.data(), data.size(), tag.data())) << "data bit " << bit;
    data[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
  }
  for (std::size_t bit = 0; bit < tag.size() * 8; ++bit) {
    tag[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    EXPECT_FALSE(key->verify(data.data(), data.size(), tag.data())) << "tag bit " << bit;
    tag[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
  }
  EXPECT_FALSE(key->verify(data.data(), data.size() - 1, tag.data()));
}

TEST(Hmac, EmptyMessageAndNullPointers) {
  const auto key = net::Key::from_hex(std::string(32, 'a'), 1, nullptr);
  ASSERT_TRUE(key);
  const auto a = key->hmac(nullptr, 0);
  const std::uint8_t byte = 0;
  EXPECT_EQ(a, key->hmac(&byte, 0));
  EXPECT_TRUE(key->verify(nullptr, 0, a.data()));
  EXPECT_THROW(key->hmac(nullptr, 1), std::invalid_argument);
  EXPECT_THROW(key->verify(&byte, 1, nullptr), std::invalid_argument);
}

// ---- Key::from_hex ------------------------------------------------------------------

/// True if any 8 consecutive hex digits of `hex` appear in `text` (case-insensitively).
bool leaks(const std::string& text, const std::string& hex) {
  std::string lower = text;
  std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
  std::string h = hex;
  std::transform(h.begin(), h.end(), h.begin(), ::tolower);
  for (std::size_t i = 0; i + 8 <= h.size(); ++i) {
    if (lower.find(h.substr(i, 8)) != std::string::npos) return true;
  }
  return false;
}

TEST(KeyFromHex, AcceptsBothCasesAndTheLengthRange) {
  const std::string lower = "00112233445566778899aabbccddeeff";
  const std::string upper = "00112233445566778899AABBCCDDEEFF";
  const auto a = net::Key::from_hex(lower, 9, nullptr);
  const auto b = net::Key::from_hex(upper, 9, nullptr);
  ASSERT_TRUE(a && b);
  const std::uint8_t msg[] = {1, 2, 3};
  EXPECT_EQ(a->hmac(msg, 3), b->hmac(msg, 3));
  EXPECT_EQ(a->size(), 16u);
  EXPECT_TRUE(net::Key::from_hex(std::string(128, 'f'), 0xFFFFFFFFu, nullptr));
  const auto copy = *a;  // keys copy (the copy is wiped separately)
  EXPECT_EQ(copy.hmac(msg, 3), a->hmac(msg, 3));
}

TEST(KeyFromHex, RejectsBadInputWithoutEchoingIt) {
  const std::string good = "0123456789abcdef0123456789abcdef0123456789abcdef";
  struct Case {
    const char* name;
    std::string hex;
    std::uint32_t id;
    const char* error_mentions;
  };
  const Case cases[] = {
      {"bad digit", good.substr(0, 10) + "g" + good.substr(11), 1, "position 11"},
      {"bad digit first", "x" + good.substr(1), 1, "position 1"},
      {"blank inside", good.substr(0, 20) + " " + good.substr(21), 1, "position 21"},
      {"odd length", good.substr(0, 33), 1, "33 hex digits"},
      {"too short", good.substr(0, 30), 1, "30 hex digits"},
      {"too long", good + good + good, 1, "144 hex digits"},
      {"empty", "", 1, "0 hex digits"},
      {"id zero", good, 0, "key id"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::string error;
    EXPECT_FALSE(net::Key::from_hex(c.hex, c.id, &error));
    EXPECT_NE(error.find(c.error_mentions), std::string::npos) << error;
    EXPECT_FALSE(leaks(error, c.hex)) << error;
    EXPECT_FALSE(net::Key::from_hex(c.hex, c.id, nullptr));  // a null error is allowed
  }
}

// ---- Key::load ----------------------------------------------------------------------

class KeyFile : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& content, mode_t mode = 0600) {
    const std::string path =
        ::testing::TempDir() + "chronoscan-test-key-" + std::to_string(::getpid()) + "-" + name;
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out << content;
    }
    ::chmod(path.c_str(), mode);
    paths_.push_back(path);
    return path;
  }
  void TearDown() override {
    for (const auto& p : paths_) ::unlink(p.c_str());
  }

 private:
  std::vector<std::string> paths_;
};

const std::string kHex = "5a0b7c1d9e2f3a4b5c6d7e8f90a1b2c3d4e5f60718293a4b5c6d7e8f9a0b1c2d";

TEST_F(KeyFile, LoadsTheKeyLineAmongCommentsAndBlankLines) {
  const auto path =
      write("good", "# chronoscan key\n\n   # indented comment\r\n  17\t" + kHex + "  \r\n\n");
  std::string error = "stale";
  std::string warning = "stale";
  const auto key = net::Key::load(path, &error, &warning);
  ASSERT_TRUE(key) << error;
  EXPECT_EQ(key->id(), 17u);
  EXPECT_EQ(key->size(), 32u);
  EXPECT_TRUE(warning.empty()) << warning;
  const auto same = net::Key::from_hex(kHex, 17, nullptr);
  const std::uint8_t msg[] = {9, 8, 7};
  EXPECT_EQ(key->hmac(msg, 3), same->hmac(msg, 3));
}

TEST_F(KeyFile, NoFinalNewlineAndLargestId) {
  const auto key = net::Key::load(write("nonl", "4294967295 " + kHex), nullptr);
  ASSERT_TRUE(key);
  EXPECT_EQ(key->id(), 4294967295u);
}

TEST_F(KeyFile, WarnsWhenGroupOrOthersCanAccessIt) {
  const auto path = write("open", "1 " + kHex + "\n", 0644);
  std::string error, warning;
  ASSERT_TRUE(net::Key::load(path, &error, &warning)) << error;
  EXPECT_NE(warning.find(path), std::string::npos) << warning;
  EXPECT_NE(warning.find("0644"), std::string::npos) << warning;
  EXPECT_FALSE(leaks(warning, kHex));
  ASSERT_TRUE(net::Key::load(write("grp", "1 " + kHex + "\n", 0640), &error, &warning));
  EXPECT_FALSE(warning.empty());
}

TEST_F(KeyFile, ErrorsNameThePathAndLineButNeverTheKey) {
  struct Case {
    const char* name;
    std::string content;
    std::string where;  // expected after the path
    const char* mentions;
  };
  const Case cases[] = {
      {"badhex", "# c\n\n1 " + kHex.substr(0, 40) + "zz" + kHex.substr(42) + "\n",
       ":3: ", "not a hex digit"},
      {"odd", "1 " + kHex.substr(1) + "\n", ":1: ", "63 hex digits"},
      {"short", "# c\n2 " + kHex.substr(0, 30) + "\n", ":2: ", "30 hex digits"},
      {"long", "2 " + kHex + kHex + kHex + "\n", ":1: ", "192 hex digits"},
      {"id0", "0 " + kHex + "\n", ":1: ", "key id"},
      {"idbig", "4294967296 " + kHex + "\n", ":1: ", "key id"},
      {"idword", "one " + kHex + "\n", ":1: ", "key id"},
      {"idsign", "+1 " + kHex + "\n", ":1: ", "key id"},
      {"nohex", "# c\n5\n", ":2: ", "ID HEX"},
      {"extra", "5 " + kHex + " " + kHex + "\n", ":1: ", "ID HEX"},
      {"two", "5 " + kHex + "\n# c\n6 " + kHex + "\n", ":3: ", "second key"},
      {"empty", "", ": ", "no key line"},
      {"comments", "# only\n\n#\n", ": ", "no key line"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto path = write(c.name, c.content);
    std::string error;
    EXPECT_FALSE(net::Key::load(path, &error));
    EXPECT_EQ(error.rfind(path + c.where, 0), 0u) << error;
    EXPECT_NE(error.find(c.mentions), std::string::npos) << error;
    EXPECT_FALSE(leaks(error, kHex)) << error;
  }
}

TEST_F(KeyFile, MissingFileAndDirectory) {
  const std::string missing = ::testing::TempDir() + "chronoscan-test-no-such-key-file";
  std::string error;
  EXPECT_FALSE(net::Key::load(missing, &error));
  EXPECT_EQ(error.rfind(missing + ": cannot open", 0), 0u) << error;
  EXPECT_FALSE(net::Key::load(::testing::TempDir(), &error));
  EXPECT_NE(error.find(::testing::TempDir()), std::string::npos) << error;
}

TEST_F(KeyFile, RefusesAHugeFile) {
  std::string error;
  EXPECT_FALSE(net::Key::load(write("huge", std::string(70000, '#')), &error));
  EXPECT_NE(error.find("larger than"), std::string::npos) << error;
}

// ---- ReplayWindow -------------------------------------------------------------------

TEST(ReplayWindow, InOrderSequencesAreAcceptedOnce) {
  net::ReplayWindow w(64);
  EXPECT_FALSE(w.highest());
  for (std::uint64_t s = 0; s < 1000; ++s) {
    EXPECT_TRUE(w.accept(s)) << s;
    EXPECT_FALSE(w.accept(s)) << s;
  }
  EXPECT_EQ(*w.highest(), 999u);
}

TEST(ReplayWindow, OutOfOrderWithinTheWindowAndDuplicates) {
  net::ReplayWindow w(8);
  EXPECT_TRUE(w.accept(100));
  EXPECT_TRUE(w.accept(97));
  EXPECT_TRUE(w.accept(99));
  EXPECT_FALSE(w.accept(97));
  EXPECT_FALSE(w.accept(100));
  EXPECT_TRUE(w.accept(93));   // 100 - 93 = 7: the oldest still in a window of 8
  EXPECT_FALSE(w.accept(92));  // 8 behind: too old
  EXPECT_TRUE(w.accept(105));
  EXPECT_FALSE(w.accept(97));  // now 8 behind
  EXPECT_TRUE(w.accept(98));   // 7 behind, never seen
  EXPECT_FALSE(w.accept(99));
  EXPECT_EQ(*w.highest(), 105u);
}

TEST(ReplayWindow, TooOldIsRejectedEvenIfNeverSeen) {
  net::ReplayWindow w(1024);
  EXPECT_TRUE(w.accept(5000));
  EXPECT_FALSE(w.accept(5000 - 1024));
  EXPECT_FALSE(w.accept(0));
  EXPECT_TRUE(w.accept(5000 - 1023));
}

TEST(ReplayWindow, BitmapWrapsAroundWithoutStaleBits) {
  // A window of 100 uses a 128-bit circular bitmap: jumps shorter than, equal to and
  // longer than the bitmap must all forget what fell out of the window.
  net::ReplayWindow w(100);
  for (std::uint64_t s = 0; s < 100; ++s) ASSERT_TRUE(w.accept(s));
  ASSERT_TRUE(w.accept(128));        // advance 29: bits 100..127 cleared, bit 0 reused
  EXPECT_TRUE(w.accept(127));        // its bit was cleared by the advance
  EXPECT_FALSE(w.accept(99));        // seen, in the window
  EXPECT_FALSE(w.accept(28));        // 100 behind: too old
  EXPECT_TRUE(w.accept(110));        // unseen, in the window
  ASSERT_TRUE(w.accept(128 + 128));  // advance exactly the bitmap size
  for (std::uint64_t s = 256 - 99; s < 256; ++s) EXPECT_TRUE(w.accept(s)) << s;
  ASSERT_TRUE(w.accept(10'000));  // advance far beyond
  for (std::uint64_t s = 10'000 - 99; s < 10'000; ++s) EXPECT_TRUE(w.accept(s)) << s;
  for (std::uint64_t s = 10'000 - 99; s <= 10'000; ++s) EXPECT_FALSE(w.accept(s)) << s;
}

TEST(ReplayWindow, TopOfTheSequenceRange) {
  const std::uint64_t max = std::numeric_limits<std::uint64_t>::max();
  net::ReplayWindow w(16);
  EXPECT_TRUE(w.accept(max - 20));
  EXPECT_TRUE(w.accept(max));
  EXPECT_FALSE(w.accept(max));
  EXPECT_TRUE(w.accept(max - 15));
  EXPECT_FALSE(w.accept(max - 16));
  EXPECT_FALSE(w.accept(max - 20));
  EXPECT_FALSE(w.accept(0));
}

TEST(ReplayWindow, WindowOfOneAcceptsOnlyIncreasingSequences) {
  net::ReplayWindow w(1);
  EXPECT_TRUE(w.accept(3));
  EXPECT_FALSE(w.accept(3));
  EXPECT_FALSE(w.accept(2));
  EXPECT_TRUE(w.accept(70));
  EXPECT_TRUE(w.accept(71));
}

TEST(ReplayWindow, InvalidWindowSize) {
  EXPECT_THROW(net::ReplayWindow(0), std::invalid_argument);
  EXPECT_THROW(net::ReplayWindow((std::size_t{1} << 20) + 1), std::invalid_argument);
  EXPECT_NO_THROW(net::ReplayWindow(std::size_t{1} << 20));
}

/// The specification: a set of everything accepted, and its maximum.
struct ReplayModel {
  std::size_t window;
  std::set<std::uint64_t> seen;
  bool accept(std::uint64_t s) {
    if (!seen.empty()) {
      const std::uint64_t top = *seen.rbegin();
      if (s <= top && (top - s >= window || seen.count(s))) return false;
    }
    seen.insert(s);
    return true;
  }
};

TEST(ReplayWindow, MatchesTheReferenceModelOnRandomStreams) {
  const std::size_t windows[] = {1, 2, 5, 63, 64, 65, 100, 1024};
  for (std::uint64_t seed = 0; seed < 400; ++seed) {
    std::mt19937_64 rng(seed);
    const std::size_t window = windows[seed % std::size(windows)];
    net::ReplayWindow w(window);
    ReplayModel model{window, {}};
    // Mostly increasing, with reordering, duplicates, stale replays and jumps.
    std::uint64_t next = rng() % 2 ? 0 : std::numeric_limits<std::uint64_t>::max() - 100'000;
    std::vector<std::uint64_t> sent;
    for (int i = 0; i < 600; ++i) {
      std::uint64_t s = 0;
      const auto pick = rng() % 10;
      if (pick < 5 || sent.empty()) {
        next += 1 + rng() % 3;
        s = next;
      } else if (pick < 8) {
        s = sent[sent.size() - 1 - rng() % std::min<std::size_t>(sent.size(), 2 * window + 2)];
      } else if (pick < 9) {
        s = next - std::min<std::uint64_t>(next, rng() % (3 * window + 3));
      } else {
        next += rng() % (3 * 64 * ((window + 63) / 64));
        s = next;
      }
      sent.push_back(s);
      ASSERT_EQ(w.accept(s), model.accept(s))
          << "seed " << seed << " window " << window << " step " << i << " sequence " << s;
    }
  }
}

// ---- random_u64 ---------------------------------------------------------------------

TEST(Random, SixtyFourBitsThatVary) {
  std::uint64_t any = 0, all = ~std::uint64_t{0};
  std::set<std::uint64_t> values;
  for (int i = 0; i < 64; ++i) {
    const auto v = net::random_u64();
    any |= v;
    all &= v;
    values.insert(v);
  }
  EXPECT_EQ(values.size(), 64u);
  EXPECT_EQ(any, ~std::uint64_t{0});  // every bit was 1 at least once (fails w.p. 2^-58)
  EXPECT_EQ(all, 0u);
}

}  // namespace
