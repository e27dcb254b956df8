// Shared-key authentication for the native time protocol (docs/protocol.md): HMAC-SHA256
// keys, a replay window over sequence numbers, and random nonces.
//
// Keys come from outside (a key file or the command line); every failure to read one is
// returned as a message that names where the key came from but never any key material.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::net {

/// An HMAC-SHA256 key of 16..64 bytes with a nonzero 32-bit id (id 0 on the wire means
/// "not authenticated"). The key bytes are wiped from memory when a Key is destroyed.
class Key {
 public:
  static constexpr std::size_t kMinBytes = 16;
  static constexpr std::size_t kMaxBytes = 64;
  static constexpr std::size_t kTagSize = 32;

  /// A key from 32..128 hex digits (an even number, either case). `id` must be nonzero.
  /// On failure returns nullopt and, when `error` is non-null, says why (never echoing
  /// the digits).
  static std::optional<Key> from_hex(std::string_view hex, std::uint32_t id, std::string* error);

  /// Reads a key file: lines starting with '#' (after optional blanks) and blank lines are
  /// comments; exactly one other line "ID HEX" (ID decimal 1..4294967295, HEX as for
  /// from_hex). Errors name the path and, for content errors, the line ("path:3: ...").
  /// A file that group or others can access is still loaded, but `warning` (when
  /// non-null) is set to say so; it is cleared otherwise.
  static std::optional<Key> load(const std::string& path, std::string* error,
                                 std::string* warning = nullptr);

  Key(const Key& other) = default;
  Key& operator=(const Key& other) = default;
  ~Key();

  std::uint32_t id() const { return id_; }
  std::size_t size() const { return size_; }

  /// HMAC-SHA256 of data[0, size). `data` may be null only when size is 0.
  std::array<std::uint8_t, kTagSize> hmac(const std::uint8_t* data, std::size_t size) const;

  /// Whether tag32[0, 32) is the HMAC of data[0, size); the comparison takes the same time
  /// wherever the tags differ.
  bool verify(const std::uint8_t* data, std::size_t size, const std::uint8_t* tag32) const;

 private:
  Key() = default;

  std::uint32_t id_ = 0;
  std::size_t size_ = 0;
  std::array<std::uint8_t, kMaxBytes> bytes_{};
};

/// Sliding replay window over 64-bit sequence numbers (in the style of RFC 4303, sec.
/// 3.4.3): accepts each sequence number once, as long as it is one of the `window` most
/// recent ones counted back from the highest accepted so far; rejects repeats and
/// anything older. One window per sender (and key).
class ReplayWindow {
 public:
  /// `window` must be 1..2^20 (std::invalid_argument otherwise).
  explicit ReplayWindow(std::size_t window = 1024);

  /// True when `sequence` is new (and it is now recorded); false for a repeat or a
  /// sequence number older than the window.
  bool accept(std::uint64_t sequence);

  /// The highest sequence accepted so far (nullopt before the first).
  std::optional<std::uint64_t> highest() const;
  std::size_t window() const { return window_; }

 private:
  bool test(std::uint64_t sequence) const;
  void set(std::uint64_t sequence);
  void clear(std::uint64_t sequence);

  std::size_t window_;
  std::vector<std::uint64_t> bits_;  // bit (s mod 64*bits_.size()) records sequence s
  std::uint64_t top_ = 0;
  bool any_ = false;
};

/// HMAC-SHA256 (RFC 2104) with a key of any length; Key::hmac is this with the key's
/// bytes. Pointers may be null only with a zero size. Throws std::runtime_error only if
/// libcrypto fails.
std::array<std::uint8_t, Key::kTagSize> hmac_sha256(const std::uint8_t* key, std::size_t key_size,
                                                    const std::uint8_t* data, std::size_t size);

/// A key id as key files write it (ours and chrony's): a decimal in 1..4294967295 with no
/// sign, blanks or leading '+'; nullopt otherwise.
std::optional<std::uint32_t> parse_key_id(std::string_view text);

/// 64 random bits for nonces and cookies, from OpenSSL's RAND_bytes, falling back to the
/// kernel's getrandom(2). Throws std::runtime_error only if both fail.
std::uint64_t random_u64();

}  // namespace chronoscan::net
