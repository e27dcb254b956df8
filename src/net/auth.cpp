#include "chronoscan/net/auth.hpp"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace chronoscan::net {

namespace {

constexpr std::size_t kMaxKeyFileBytes = 64 * 1024;

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void set_error(std::string* error, std::string message) {
  if (error) *error = std::move(message);
}

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

/// Overwrites a buffer that held key material before it is released.
void wipe(std::string& s) {
  if (!s.empty()) OPENSSL_cleanse(s.data(), s.size());
  s.clear();
}

/// HMAC-SHA256 into `out`; false only if OpenSSL fails.
bool compute_hmac(const std::uint8_t* key, std::size_t key_size, const std::uint8_t* data,
                  std::size_t size, std::uint8_t* out) {
  static const std::uint8_t kEmpty = 0;
  if (key_size > static_cast<std::size_t>(std::numeric_limits<int>::max())) return false;
  unsigned int out_size = 0;
  const unsigned char* r =
      HMAC(EVP_sha256(), key_size == 0 ? &kEmpty : key, static_cast<int>(key_size),
           size == 0 ? &kEmpty : data, size, out, &out_size);
  return r != nullptr && out_size == Key::kTagSize;
}

/// Reads at most kMaxKeyFileBytes of the file at `path` (the stat is of the open file,
/// so the permission check and the content are of the same file).
bool read_key_file(const std::string& path, std::string* content, mode_t* mode,
                   std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    set_error(error, path + ": cannot open: " + std::strerror(errno));
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    set_error(error, path + ": cannot stat: " + std::strerror(errno));
    ::close(fd);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    set_error(error, path + ": not a regular file");
    ::close(fd);
    return false;
  }
  *mode = st.st_mode;
  content->assign(kMaxKeyFileBytes + 1, '\0');
  std::size_t used = 0;
  while (used < content->size()) {
    const ssize_t n = ::read(fd, content->data() + used, content->size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      set_error(error, path + ": cannot read: " + std::strerror(errno));
      ::close(fd);
      wipe(*content);
      return false;
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (used > kMaxKeyFileBytes) {
    set_error(error, path + ": larger than " + std::to_string(kMaxKeyFileBytes) + " bytes");
    wipe(*content);
    return false;
  }
  OPENSSL_cleanse(content->data() + used, content->size() - used);
  content->resize(used);
  return true;
}

}  // namespace

std::optional<std::uint32_t> parse_key_id(std::string_view s) {
  if (s.empty() || s.size() > 10) return std::nullopt;
  std::uint64_t v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  if (v == 0 || v > 0xFFFFFFFFu) return std::nullopt;
  return static_cast<std::uint32_t>(v);
}

// ---- Key ---------------------------------------------------------------------------

Key::~Key() { OPENSSL_cleanse(bytes_.data(), bytes_.size()); }

std::optional<Key> Key::from_hex(std::string_view hex, std::uint32_t id, std::string* error) {
  if (id == 0) {
    set_error(error, "key id must be from 1 to 4294967295 (0 means unauthenticated)");
    return std::nullopt;
  }
  if (hex.size() < 2 * kMinBytes || hex.size() > 2 * kMaxBytes || hex.size() % 2 != 0) {
    set_error(error, "key has " + std::to_string(hex.size()) +
                         " hex digits; need an even number from " + std::to_string(2 * kMinBytes) +
                         " to " + std::to_string(2 * kMaxBytes));
    return std::nullopt;
  }
  Key key;
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    const int hi = hex_value(hex[i]);
    const int lo = hex_value(hex[i + 1]);
    if (hi < 0 || lo < 0) {
      // The position only: the character itself could be part of the key.
      set_error(error, "key has a character that is not a hex digit at position " +
                           std::to_string(i + (hi < 0 ? 1 : 2)));
      return std::nullopt;
    }
    key.bytes_[i / 2] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  key.size_ = hex.size() / 2;
  key.id_ = id;
  return key;
}

std::optional<Key> Key::load(const std::string& path, std::string* error, std::string* warning) {
  if (warning) warning->clear();
  std::string content;
  mode_t mode = 0;
  if (!read_key_file(path, &content, &mode, error)) return std::nullopt;

  std::optional<Key> key;
  std::size_t key_line = 0;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  std::string failure;
  while (pos < content.size() && failure.empty()) {
    std::size_t end = content.find('\n', pos);
    if (end == std::string::npos) end = content.size();
    std::string_view line(content.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";

    std::size_t b = 0;
    while (b < line.size() && is_blank(line[b])) ++b;
    std::size_t e = line.size();
    while (e > b && is_blank(line[e - 1])) --e;
    line = line.substr(b, e - b);
    if (line.empty() || line[0] == '#') continue;

    if (key) {
      failure = where + "a second key line (the first is line " + std::to_string(key_line) +
                "); a key file holds one key";
      break;
    }
    std::size_t sep = 0;
    while (sep < line.size() && !is_blank(line[sep])) ++sep;
    std::size_t hex_start = sep;
    while (hex_start < line.size() && is_blank(line[hex_start])) ++hex_start;
    const std::string_view id_text = line.substr(0, sep);
    const std::string_view hex_text = line.substr(hex_start);
    if (hex_text.empty() ||
        std::find_if(hex_text.begin(), hex_text.end(), is_blank) != hex_text.end()) {
      failure = where + "expected \"ID HEX\" (a key id and the key in hex)";
      break;
    }
    const auto id = parse_key_id(id_text);
    if (!id) {
      failure = where + "key id must be a decimal number from 1 to 4294967295";
      break;
    }
    std::string why;
    key = from_hex(hex_text, *id, &why);
    if (!key) {
      failure = where + why;
      break;
    }
    key_line = line_no;
  }
  wipe(content);

  if (!failure.empty()) {
    set_error(error, std::move(failure));
    return std::nullopt;
  }
  if (!key) {
    set_error(error, path + ": no key line (expected \"ID HEX\")");
    return std::nullopt;
  }
  if (warning && (mode & (S_IRWXG | S_IRWXO)) != 0) {
    char octal[8];
    std::snprintf(octal, sizeof octal, "%04o", static_cast<unsigned>(mode & 07777));
    *warning = path + ": accessible by group or others (mode " + octal + "); chmod 600 recommended";
  }
  return key;
}

std::array<std::uint8_t, Key::kTagSize> hmac_sha256(const std::uint8_t* key, std::size_t key_size,
                                                    const std::uint8_t* data, std::size_t size) {
  if ((key == nullptr && key_size != 0) || (data == nullptr && size != 0)) {
    throw std::invalid_argument("hmac_sha256: null key or data");
  }
  std::array<std::uint8_t, Key::kTagSize> tag{};
  if (!compute_hmac(key, key_size, data, size, tag.data())) {
    throw std::runtime_error("hmac_sha256: HMAC-SHA256 failed in libcrypto");
  }
  return tag;
}

std::array<std::uint8_t, Key::kTagSize> Key::hmac(const std::uint8_t* data,
                                                  std::size_t size) const {
  return hmac_sha256(bytes_.data(), size_, data, size);
}

bool Key::verify(const std::uint8_t* data, std::size_t size, const std::uint8_t* tag32) const {
  if ((data == nullptr && size != 0) || tag32 == nullptr) {
    throw std::invalid_argument("Key::verify: null data or tag");
  }
  std::array<std::uint8_t, kTagSize> expected{};
  if (!compute_hmac(bytes_.data(), size_, data, size, expected.data())) return false;
  const bool equal = CRYPTO_memcmp(expected.data(), tag32, kTagSize) == 0;
  OPENSSL_cleanse(expected.data(), expected.size());
  return equal;
}

// ---- ReplayWindow ------------------------------------------------------------------

ReplayWindow::ReplayWindow(std::size_t window) : window_(window) {
  if (window == 0 || window > (std::size_t{1} << 20)) {
    throw std::invalid_argument("ReplayWindow: window must be 1..2^20");
  }
  bits_.assign((window + 63) / 64, 0);
}

bool ReplayWindow::test(std::uint64_t sequence) const {
  const std::uint64_t bit = sequence % (64 * bits_.size());
  return (bits_[bit / 64] >> (bit % 64)) & 1u;
}

void ReplayWindow::set(std::uint64_t sequence) {
  const std::uint64_t bit = sequence % (64 * bits_.size());
  bits_[bit / 64] |= std::uint64_t{1} << (bit % 64);
}

void ReplayWindow::clear(std::uint64_t sequence) {
  const std::uint64_t bit = sequence % (64 * bits_.size());
  bits_[bit / 64] &= ~(std::uint64_t{1} << (bit % 64));
}

bool ReplayWindow::accept(std::uint64_t sequence) {
  // Invariant: for top_ - 64*bits_.size() < s <= top_, bit (s mod 64*bits_.size())
  // records whether s was accepted. The window (<= that span) is checked separately.
  if (!any_) {
    any_ = true;
    top_ = sequence;
    set(sequence);
    return true;
  }
  if (sequence > top_) {
    const std::uint64_t advance = sequence - top_;
    const std::uint64_t span = 64 * bits_.size();
    if (advance >= span) {
      std::fill(bits_.begin(), bits_.end(), 0);
    } else {
      for (std::uint64_t s = top_ + 1; s != sequence; ++s) clear(s);
    }
    top_ = sequence;
    set(sequence);
    return true;
  }
  if (top_ - sequence >= window_) return false;  // too old
  if (test(sequence)) return false;              // repeat
  set(sequence);
  return true;
}

std::optional<std::uint64_t> ReplayWindow::highest() const {
  if (!any_) return std::nullopt;
  return top_;
}

// ---- randomness --------------------------------------------------------------------

std::uint64_t random_u64() {
  unsigned char buf[8] = {};
  bool ok = RAND_bytes(buf, sizeof buf) == 1;
  if (!ok) {
    std::size_t got = 0;
    while (got < sizeof buf) {
      const ssize_t n = ::getrandom(buf + got, sizeof buf - got, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      got += static_cast<std::size_t>(n);
    }
    ok = got == sizeof buf;
  }
  if (!ok) throw std::runtime_error("random_u64: no randomness from OpenSSL or getrandom");
  std::uint64_t v = 0;
  for (const unsigned char b : buf) v = (v << 8) | b;
  OPENSSL_cleanse(buf, sizeof buf);
  return v;
}

}  // namespace chronoscan::net
