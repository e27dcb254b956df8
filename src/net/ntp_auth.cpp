// NTP symmetric-key MACs as chrony computes them; see the header for the rules and sources.
#include "chronoscan/net/ntp_auth.hpp"

#include <fcntl.h>
#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/params.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "chronoscan/net/auth.hpp"

namespace chronoscan::net {

namespace {

struct TypeInfo {
  NtpKeyType type;
  const char* name;
  std::size_t digest;
};
constexpr TypeInfo kTypes[] = {
    {NtpKeyType::kMd5, "MD5", 16},           {NtpKeyType::kSha1, "SHA1", 20},
    {NtpKeyType::kSha256, "SHA256", 32},     {NtpKeyType::kSha384, "SHA384", 48},
    {NtpKeyType::kSha512, "SHA512", 64},     {NtpKeyType::kSha3_224, "SHA3-224", 28},
    {NtpKeyType::kSha3_256, "SHA3-256", 32}, {NtpKeyType::kSha3_384, "SHA3-384", 48},
    {NtpKeyType::kSha3_512, "SHA3-512", 64}, {NtpKeyType::kAes128, "AES128", 16},
    {NtpKeyType::kAes256, "AES256", 16},
};

const TypeInfo& info(NtpKeyType type) {
  for (const auto& t : kTypes) {
    if (t.type == type) return t;
  }
  throw std::invalid_argument("NtpKeyType: unknown value");
}

bool is_cmac(NtpKeyType type) { return type == NtpKeyType::kAes128 || type == NtpKeyType::kAes256; }

const EVP_MD* digest_of(NtpKeyType type) {
  switch (type) {
    case NtpKeyType::kMd5:
      return EVP_md5();
    case NtpKeyType::kSha1:
      return EVP_sha1();
    case NtpKeyType::kSha256:
      return EVP_sha256();
    case NtpKeyType::kSha384:
      return EVP_sha384();
    case NtpKeyType::kSha512:
      return EVP_sha512();
    case NtpKeyType::kSha3_224:
      return EVP_sha3_224();
    case NtpKeyType::kSha3_256:
      return EVP_sha3_256();
    case NtpKeyType::kSha3_384:
      return EVP_sha3_384();
    case NtpKeyType::kSha3_512:
      return EVP_sha3_512();
    default:
      return nullptr;
  }
}

/// H(key || data) (RFC 5905 sec. 7.3) into out (room for the full digest).
bool hash_key_data(NtpKeyType type, const std::vector<std::uint8_t>& key, const std::uint8_t* data,
                   std::size_t size, std::uint8_t* out) {
  const EVP_MD* md = digest_of(type);
  if (md == nullptr) return false;
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  unsigned int n = 0;
  return ctx && EVP_DigestInit_ex(ctx.get(), md, nullptr) == 1 &&
         EVP_DigestUpdate(ctx.get(), key.data(), key.size()) == 1 &&
         (size == 0 || EVP_DigestUpdate(ctx.get(), data, size) == 1) &&
         EVP_DigestFinal_ex(ctx.get(), out, &n) == 1 && n == info(type).digest;
}

/// AES-CMAC (RFC 4493) through OpenSSL 3's EVP_MAC; false if libcrypto fails.
bool cmac(const std::uint8_t* key, std::size_t key_size, const std::uint8_t* data, std::size_t size,
          std::uint8_t* out16) {
  // Fetched once (thread-safe static initialisation) and kept for the process lifetime.
  static EVP_MAC* const mac = EVP_MAC_fetch(nullptr, "CMAC", nullptr);
  if (mac == nullptr) return false;
  std::unique_ptr<EVP_MAC_CTX, decltype(&EVP_MAC_CTX_free)> ctx(EVP_MAC_CTX_new(mac),
                                                                EVP_MAC_CTX_free);
  if (!ctx) return false;
  char cipher[16];
  std::snprintf(cipher, sizeof cipher, "%s", key_size == 16 ? "AES-128-CBC" : "AES-256-CBC");
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0),
                               OSSL_PARAM_construct_end()};
  static const std::uint8_t kEmpty = 0;
  std::size_t n = 0;
  return EVP_MAC_init(ctx.get(), key, key_size, params) == 1 &&
         EVP_MAC_update(ctx.get(), size == 0 ? &kEmpty : data, size) == 1 &&
         EVP_MAC_final(ctx.get(), out16, &n, 16) == 1 && n == 16;
}

void set_error(std::string* error, std::string message) {
  if (error) *error = std::move(message);
}

std::uint32_t get_u32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void wipe(std::vector<std::uint8_t>& v) {
  if (!v.empty()) OPENSSL_cleanse(v.data(), v.size());
  v.clear();
}

void wipe(std::string& s) {
  if (!s.empty()) OPENSSL_cleanse(s.data(), s.size());
  s.clear();
}

/// The key of "HEX:...", "ASCII:..." or bare text; an error message (never quoting the
/// key) when it does not decode.
std::vector<std::uint8_t> decode_key(std::string_view text, std::string* why) {
  std::vector<std::uint8_t> out;
  if (text.substr(0, 4) == "HEX:") {
    const std::string_view hex = text.substr(4);
    if (hex.empty() || hex.size() % 2 != 0) {
      *why = "HEX: key needs an even, nonzero number of hex digits (has " +
             std::to_string(hex.size()) + ")";
      return {};
    }
    out.reserve(hex.size() / 2);
    for (std::size_t i = 0; i < hex.size(); i += 2) {
      const int hi = hex_value(hex[i]), lo = hex_value(hex[i + 1]);
      if (hi < 0 || lo < 0) {
        *why = "HEX: key has a character that is not a hex digit at position " +
               std::to_string(i + (hi < 0 ? 1 : 2));
        wipe(out);
        return {};
      }
      out.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
    }
    return out;
  }
  if (text.substr(0, 6) == "ASCII:") text.remove_prefix(6);
  if (text.empty()) {
    *why = "empty key";
    return {};
  }
  out.assign(text.begin(), text.end());
  return out;
}

std::string type_list() {
  std::string s;
  for (const auto& t : kTypes) {
    if (!s.empty()) s += ", ";
    s += t.name;
  }
  return s;
}

/// Parses; on success also collects the weak-key warnings.
std::optional<NtpKeyring> parse_text(std::string_view text, const std::string& origin,
                                     std::string* error, std::vector<std::string>* warnings,
                                     std::vector<NtpKey>* keys) {
  std::vector<std::size_t> lines;  // line of each key, parallel to *keys
  std::size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::string where = origin + ":" + std::to_string(line_no) + ": ";
    if (line.size() > NtpKeyring::kMaxLineChars) {
      set_error(error, where + "line longer than " + std::to_string(NtpKeyring::kMaxLineChars) +
                           " characters (chrony's limit)");
      return std::nullopt;
    }
    if (line.find('\0') != std::string_view::npos) {
      set_error(error, where + "NUL character");
      return std::nullopt;
    }
    std::string_view fields[4];
    std::size_t n = 0;
    for (std::size_t i = 0; i < line.size() && n < 4;) {
      while (i < line.size() && is_space(line[i])) ++i;
      if (i == line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && !is_space(line[i])) ++i;
      fields[n++] = line.substr(start, i - start);
    }
    if (n == 0 || std::strchr("!;#%", fields[0][0]) != nullptr) continue;  // blank, comment
    if (n < 2 || n > 3) {
      set_error(error, where + "expected \"ID [TYPE] KEY\" (2 or 3 words, got " +
                           (n > 3 ? std::string("more than 3") : std::to_string(n)) + ")");
      return std::nullopt;
    }
    const auto id = parse_key_id(fields[0]);  // auth.hpp
    if (!id) {
      set_error(error, where + "key id must be a decimal number from 1 to 4294967295");
      return std::nullopt;
    }
    // The type word is not quoted either: in a malformed line it could be key material.
    std::optional<NtpKeyType> type = NtpKeyType::kMd5;  // chrony's default type
    if (n == 3) {
      type = ntp_key_type_from_string(fields[1]);
      if (!type) {
        std::string upper(fields[1]);
        for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        const bool lower_case = ntp_key_type_from_string(upper).has_value();
        const bool unsupported = upper == "TIGER" || upper == "WHIRLPOOL";
        wipe(upper);
        std::string what = where + "key " + std::to_string(*id) + ": ";
        if (lower_case) {
          what += "key type must be upper case (chrony ignores the key otherwise)";
        } else if (unsupported) {
          what += "key type not supported here (use one of " + type_list() + ")";
        } else {
          what += "unknown key type (expected one of " + type_list() + ")";
        }
        set_error(error, std::move(what));
        return std::nullopt;
      }
    }
    std::string why;
    std::vector<std::uint8_t> bytes = decode_key(fields[n - 1], &why);
    if (bytes.empty()) {
      set_error(error, where + "key " + std::to_string(*id) + ": " + why);
      return std::nullopt;
    }
    if (is_cmac(*type)) {
      const std::size_t want = *type == NtpKeyType::kAes128 ? 16 : 32;
      if (bytes.size() != want) {
        set_error(error, where + "key " + std::to_string(*id) + ": " +
                             std::string(to_string(*type)) + " needs a key of exactly " +
                             std::to_string(8 * want) + " bits (has " +
                             std::to_string(8 * bytes.size()) + ")");
        wipe(bytes);
        return std::nullopt;
      }
    }
    for (std::size_t k = 0; k < keys->size(); ++k) {
      if ((*keys)[k].id() == *id) {
        set_error(error, where + "duplicate key id " + std::to_string(*id) + " (also on line " +
                             std::to_string(lines[k]) + ")");
        wipe(bytes);
        return std::nullopt;
      }
    }
    keys->emplace_back(*id, *type, std::move(bytes));
    lines.push_back(line_no);
    if (warnings) {
      const NtpKey& key = keys->back();
      if (key.type() == NtpKeyType::kMd5) {
        warnings->push_back(where + "key " + std::to_string(*id) +
                            " uses MD5, which is weak (RFC 8573); prefer AES128");
      }
      if (key.size() < 10) {
        warnings->push_back(where + "key " + std::to_string(*id) +
                            " is shorter than 80 bits; use at least 128 random bits");
      }
    }
  }
  if (keys->empty()) {
    set_error(error, origin + ": no keys (expected lines \"ID [TYPE] KEY\")");
    return std::nullopt;
  }
  return NtpKeyring();
}

}  // namespace

std::string_view to_string(NtpKeyType type) { return info(type).name; }

std::optional<NtpKeyType> ntp_key_type_from_string(std::string_view name) {
  for (const auto& t : kTypes) {
    if (name == t.name) return t.type;
  }
  return std::nullopt;
}

std::size_t ntp_digest_size(NtpKeyType type) { return info(type).digest; }

std::string_view to_string(NtpAuthResult result) {
  switch (result) {
    case NtpAuthResult::kOk:
      return "ok";
    case NtpAuthResult::kNoMac:
      return "no MAC";
    case NtpAuthResult::kUnknownKey:
      return "unknown key id";
    case NtpAuthResult::kBadMac:
      return "bad MAC";
  }
  return "unknown result";
}

// ---- NtpKey ------------------------------------------------------------------------

NtpKey::NtpKey(std::uint32_t id, NtpKeyType type, std::vector<std::uint8_t> bytes)
    : id_(id), type_(type), bytes_(std::move(bytes)) {
  (void)info(type);  // throws for a value outside the enum
  if (id == 0) throw std::invalid_argument("NtpKey: id must be nonzero");
  if (bytes_.empty()) throw std::invalid_argument("NtpKey: empty key");
  if (is_cmac(type) && bytes_.size() != (type == NtpKeyType::kAes128 ? 16u : 32u)) {
    wipe(bytes_);
    throw std::invalid_argument("NtpKey: AES128/AES256 keys must be 16/32 bytes");
  }
}

NtpKey& NtpKey::operator=(const NtpKey& other) {
  if (this != &other) {
    wipe(bytes_);
    id_ = other.id_;
    type_ = other.type_;
    bytes_ = other.bytes_;
  }
  return *this;
}

NtpKey& NtpKey::operator=(NtpKey&& other) noexcept {
  if (this != &other) {
    wipe(bytes_);
    id_ = other.id_;
    type_ = other.type_;
    bytes_ = std::move(other.bytes_);
  }
  return *this;
}

NtpKey::~NtpKey() { wipe(bytes_); }

std::size_t NtpKey::digest_size_for(int version) const {
  const std::size_t full = ntp_digest_size(type_);
  return version == 4 ? std::min(full, kNtpV4MaxDigest) : full;
}

std::size_t NtpKey::digest(const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                           std::size_t max_size) const {
  if ((data == nullptr && size != 0) || (out == nullptr && max_size != 0)) {
    throw std::invalid_argument("NtpKey::digest: null data or output");
  }
  std::uint8_t full[kNtpMaxDigest];
  const bool ok = is_cmac(type_) ? cmac(bytes_.data(), bytes_.size(), data, size, full)
                                 : hash_key_data(type_, bytes_, data, size, full);
  if (!ok) throw std::runtime_error("NtpKey::digest: libcrypto failed");
  const std::size_t n = std::min(ntp_digest_size(type_), max_size);
  if (n != 0) std::memcpy(out, full, n);
  OPENSSL_cleanse(full, sizeof full);
  return n;
}

// ---- NtpKeyring --------------------------------------------------------------------

std::optional<NtpKeyring> NtpKeyring::parse(std::string_view text, const std::string& origin,
                                            std::string* error) {
  std::vector<NtpKey> keys;
  auto ring = parse_text(text, origin, error, nullptr, &keys);
  if (!ring) return std::nullopt;
  std::sort(keys.begin(), keys.end(),
            [](const NtpKey& a, const NtpKey& b) { return a.id() < b.id(); });
  ring->keys_ = std::move(keys);
  return ring;
}

std::optional<NtpKeyring> NtpKeyring::load(const std::string& path, std::string* error,
                                           std::vector<std::string>* warnings) {
  if (warnings) warnings->clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    set_error(error, path + ": cannot open: " + std::strerror(errno));
    return std::nullopt;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    set_error(error, path + ": not a regular file");
    ::close(fd);
    return std::nullopt;
  }
  std::string content(kMaxFileBytes + 1, '\0');
  std::size_t used = 0;
  while (used < content.size()) {
    const ssize_t n = ::read(fd, content.data() + used, content.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      set_error(error, path + ": cannot read: " + std::strerror(errno));
      ::close(fd);
      wipe(content);
      return std::nullopt;
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (used > kMaxFileBytes) {
    set_error(error, path + ": larger than " + std::to_string(kMaxFileBytes) + " bytes");
    wipe(content);
    return std::nullopt;
  }
  std::vector<NtpKey> keys;
  std::vector<std::string> weak;
  auto ring = parse_text(std::string_view(content.data(), used), path, error, &weak, &keys);
  wipe(content);
  if (!ring) return std::nullopt;
  std::sort(keys.begin(), keys.end(),
            [](const NtpKey& a, const NtpKey& b) { return a.id() < b.id(); });
  ring->keys_ = std::move(keys);
  if (warnings) {
    if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
      char octal[8];
      std::snprintf(octal, sizeof octal, "%04o", static_cast<unsigned>(st.st_mode & 07777));
      warnings->push_back(path + ": accessible by group or others (mode " + octal +
                          "); chmod 600 recommended");
    }
    for (auto& w : weak) warnings->push_back(std::move(w));
  }
  return ring;
}

const NtpKey* NtpKeyring::find(std::uint32_t id) const {
  const auto it = std::lower_bound(keys_.begin(), keys_.end(), id,
                                   [](const NtpKey& k, std::uint32_t v) { return k.id() < v; });
  return it != keys_.end() && it->id() == id ? &*it : nullptr;
}

NtpAuthResult NtpKeyring::verify(const std::uint8_t* packet, std::size_t size,
                                 std::size_t mac_offset, int version, std::uint32_t* key_id) const {
  if (packet == nullptr && size != 0) throw std::invalid_argument("NtpKeyring::verify: null data");
  if (mac_offset == size) return NtpAuthResult::kNoMac;
  if (mac_offset > size || size - mac_offset < 4) return NtpAuthResult::kBadMac;
  const std::uint32_t id = get_u32(packet + mac_offset);
  if (key_id) *key_id = id;
  const NtpKey* key = find(id);
  if (key == nullptr) return NtpAuthResult::kUnknownKey;
  // chrony check_symmetric_auth + check_auth: the digest must be exactly min(full, trunc).
  const std::size_t got = size - mac_offset - 4;
  const std::size_t trunc =
      version == 4 && got <= kNtpV4MaxDigest ? kNtpV4MaxDigest : kNtpMaxDigest;
  if (got != std::min(ntp_digest_size(key->type()), trunc)) return NtpAuthResult::kBadMac;
  std::uint8_t expected[kNtpMaxDigest];
  key->digest(packet, mac_offset, expected, got);
  const bool equal = CRYPTO_memcmp(expected, packet + mac_offset + 4, got) == 0;
  OPENSSL_cleanse(expected, sizeof expected);
  return equal ? NtpAuthResult::kOk : NtpAuthResult::kBadMac;
}

std::size_t append_ntp_mac(const NtpKey& key, int version, std::uint8_t* packet, std::size_t length,
                           std::size_t capacity) {
  const std::size_t digest = key.digest_size_for(version);
  if (packet == nullptr) throw std::invalid_argument("append_ntp_mac: null packet");
  if (length % 4 != 0) throw std::invalid_argument("append_ntp_mac: length not a multiple of 4");
  if (length > capacity || capacity - length < 4 + digest) {
    throw std::invalid_argument("append_ntp_mac: no room for the MAC");
  }
  const std::uint32_t id = key.id();
  packet[length] = static_cast<std::uint8_t>(id >> 24);
  packet[length + 1] = static_cast<std::uint8_t>(id >> 16);
  packet[length + 2] = static_cast<std::uint8_t>(id >> 8);
  packet[length + 3] = static_cast<std::uint8_t>(id);
  key.digest(packet, length, packet + length + 4, digest);
  return length + 4 + digest;
}

std::vector<std::uint8_t> aes_cmac(const std::uint8_t* key, std::size_t key_size,
                                   const std::uint8_t* data, std::size_t size) {
  if (key == nullptr || (key_size != 16 && key_size != 32)) {
    throw std::invalid_argument("aes_cmac: key must be 16 or 32 bytes");
  }
  if (data == nullptr && size != 0) throw std::invalid_argument("aes_cmac: null data");
  std::vector<std::uint8_t> tag(16);
  if (!cmac(key, key_size, data, size, tag.data())) {
    throw std::runtime_error("aes_cmac: libcrypto failed");
  }
  return tag;
}

}  // namespace chronoscan::net
