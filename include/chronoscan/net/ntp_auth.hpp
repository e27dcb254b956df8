// NTP symmetric-key authentication (RFC 5905 sec. 7.3 and 9.2, RFC 8573), compatible with
// chrony: the same key file serves chronyd and `chronoscan sync serve`.
//
// What chrony (4.3, the version Debian 12 ships) does, and this file therefore does:
//  - Key file (chrony.conf(5), "keyfile"): one key per line, "ID [TYPE] KEY". ID is 1 to
//    2^32-1; TYPE is MD5 (the default when omitted), SHA1, SHA256, SHA384, SHA512,
//    SHA3-224, SHA3-256, SHA3-384, SHA3-512 (hash functions) or AES128, AES256 (ciphers,
//    the key exactly 16 or 32 bytes); KEY is "HEX:<digits>", "ASCII:<text>" or bare text
//    (ASCII). Lines are at most 2047 characters; lines whose first non-blank character is
//    one of "!;#%" are comments (chrony cmdparse.c CPS_NormalizeLine, CPS_ParseKey). Type
//    names are upper case: chronyd 4.3 logs "Invalid type in key 1" for "1 sha256 ..." and
//    skips the key (checked); Debian's build lacks TIGER and WHIRLPOOL ("Unsupported hash
//    function"), so they are rejected here too.
//  - MAC (the field after the 48-byte header and any extension fields): a 32-bit key id
//    and a digest. For a hash type the digest is H(key || packet) (RFC 5905 sec. 7.3; not
//    an HMAC); for AES128/AES256 it is AES-CMAC(key, packet) (RFC 4493, 16 bytes; RFC 8573).
//    "packet" is every byte before the MAC. chrony's keys.c generate_auth/check_auth.
//  - Truncation (chrony ntp_auth.c generate_symmetric_auth/check_symmetric_auth): in NTPv4
//    packets the digest is cut to at most 20 bytes, so a MAC is at most 24 bytes and RFC 7822
//    parsing of extension fields stays deterministic; in NTPv1..3 packets the digest is sent
//    whole (SHA256: 32, SHA512: 64 bytes). A digest is accepted when its length is exactly
//    min(full, 20) in an NTPv4 MAC of at most 24 bytes, and min(full, 64) otherwise.
//  - A chrony client with a key whose digest is longer than 20 bytes (SHA256, SHA512, ...)
//    sends NTPv3 requests by default (chrony.conf(5), "version"), so the full digest is used
//    both ways; with "version 4" it sends and expects the truncated one. A server answers
//    with the request's version and the same key (RFC 5905 sec. 9.2).
//
// Checked against chronyd 4.3 -x by tests/live/test_live_chrony_auth.cpp (SHA256 in NTPv3,
// SHA512 with "version 4", SHA1, AES128, AES256; a wrong key and an unknown key id).
//
// Every parse error names "path:line" and never echoes key material; key bytes are wiped
// when a keyring is destroyed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::net {

enum class NtpKeyType {
  kMd5,  ///< weak (RFC 8573 deprecates it); supported because it is chrony's default type
  kSha1,
  kSha256,
  kSha384,
  kSha512,
  kSha3_224,
  kSha3_256,
  kSha3_384,
  kSha3_512,
  kAes128,  ///< AES-CMAC, 16-byte key (RFC 8573)
  kAes256,  ///< AES-CMAC, 32-byte key
};

/// chrony's name of the type ("SHA256", "AES128", ...).
std::string_view to_string(NtpKeyType type);
/// The type of a chrony type name (exact, upper case), or nullopt.
std::optional<NtpKeyType> ntp_key_type_from_string(std::string_view name);
/// The full digest size of a type: 16 (MD5, AES), 20 (SHA1), 28..64 (SHA-2/3).
std::size_t ntp_digest_size(NtpKeyType type);

inline constexpr std::size_t kNtpMaxDigest = 64;    ///< chrony's MAX_HASH_LENGTH
inline constexpr std::size_t kNtpV4MaxDigest = 20;  ///< NTPv4: digests truncated to this
inline constexpr std::size_t kNtpMinDigest = 16;    ///< chrony: NTP_MIN_MAC_LENGTH - 4

/// One symmetric key. Its bytes are wiped when it is destroyed.
class NtpKey {
 public:
  NtpKey(std::uint32_t id, NtpKeyType type, std::vector<std::uint8_t> bytes);
  NtpKey(const NtpKey& other) = default;
  NtpKey(NtpKey&& other) noexcept = default;
  NtpKey& operator=(const NtpKey& other);
  NtpKey& operator=(NtpKey&& other) noexcept;
  ~NtpKey();

  std::uint32_t id() const { return id_; }
  NtpKeyType type() const { return type_; }
  std::size_t size() const { return bytes_.size(); }  ///< key bytes
  bool weak() const { return type_ == NtpKeyType::kMd5 || bytes_.size() < 10; }

  /// The digest length this key puts in a MAC of an NTP packet of `version`: the full
  /// digest in NTPv1..3, at most 20 bytes in NTPv4.
  std::size_t digest_size_for(int version) const;

  /// The digest of data[0, size) (H(key || data), or AES-CMAC), its first
  /// min(full, max_size) bytes written to out. Returns the bytes written. Throws
  /// std::runtime_error only if libcrypto fails.
  std::size_t digest(const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                     std::size_t max_size) const;

 private:
  std::uint32_t id_;
  NtpKeyType type_;
  std::vector<std::uint8_t> bytes_;
};

enum class NtpAuthResult {
  kOk,
  kNoMac,       ///< the packet has no MAC
  kUnknownKey,  ///< the key id is not in the keyring
  kBadMac,      ///< wrong digest, or a digest length this key cannot produce
};
std::string_view to_string(NtpAuthResult result);

/// Keys by id, as read from a chrony key file.
class NtpKeyring {
 public:
  static constexpr std::size_t kMaxLineChars = 2047;  ///< chrony: fgets into char[2048]
  static constexpr std::size_t kMaxFileBytes = 1 << 20;

  NtpKeyring() = default;

  /// Parses key-file text. `origin` names it in errors ("origin:LINE: ..."). Stricter than
  /// chrony, which skips bad lines with a warning: any bad line, a duplicate id or id 0 is
  /// an error here, so that a key chrony would ignore is not silently missing.
  static std::optional<NtpKeyring> parse(std::string_view text, const std::string& origin,
                                         std::string* error);

  /// Reads and parses a key file (at most kMaxFileBytes). Errors name the path. The file is
  /// still loaded when group or others can access it, or when a key is weak (MD5, or
  /// shorter than 80 bits, which chrony warns of too), but each such finding is appended
  /// to `warnings` (when non-null; cleared first).
  static std::optional<NtpKeyring> load(const std::string& path, std::string* error,
                                        std::vector<std::string>* warnings = nullptr);

  /// The key with this id, or null.
  const NtpKey* find(std::uint32_t id) const;
  std::size_t size() const { return keys_.size(); }
  bool empty() const { return keys_.empty(); }
  const std::vector<NtpKey>& keys() const { return keys_; }  ///< sorted by id

  /// Checks the MAC at packet[mac_offset, size) (key id + digest) over packet[0,
  /// mac_offset), with chrony's truncation rule for `version`. The comparison takes the
  /// same time wherever the digests differ. On kOk, kBadMac and kUnknownKey `key_id`
  /// (when non-null) is the MAC's key id.
  NtpAuthResult verify(const std::uint8_t* packet, std::size_t size, std::size_t mac_offset,
                       int version, std::uint32_t* key_id = nullptr) const;

 private:
  std::vector<NtpKey> keys_;
};

/// Appends a MAC with `key` to packet[0, length): the key id and the digest of
/// packet[0, length) truncated for `version`. Returns the new length. Throws
/// std::invalid_argument when the MAC does not fit in `capacity` or length is not a
/// multiple of 4 (a MAC starts on a 32-bit boundary).
std::size_t append_ntp_mac(const NtpKey& key, int version, std::uint8_t* packet, std::size_t length,
                           std::size_t capacity);

/// AES-CMAC (RFC 4493) of data with a 16- or 32-byte key; the 16-byte tag. Throws
/// std::invalid_argument for other key sizes, std::runtime_error if libcrypto fails.
std::vector<std::uint8_t> aes_cmac(const std::uint8_t* key, std::size_t key_size,
                                   const std::uint8_t* data, std::size_t size);

}  // namespace chronoscan::net
