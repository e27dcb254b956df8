#include "chronoscan/net/rate_limiter.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>

namespace chronoscan::net {

namespace {

constexpr std::size_t kWindow = 8;  // entries probed per request

std::uint64_t mix(std::uint64_t x) {  // splitmix64's finaliser
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::uint64_t load_be64(const std::uint8_t* b) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | b[i];
  return v;
}

// The top `bits` bits of a 64-bit word (bits in 0..64).
std::uint64_t top_bits(std::uint64_t v, unsigned bits) {
  if (bits == 0) return 0;
  if (bits >= 64) return v;
  return v & ~(~0ull >> bits);
}

void bump(std::uint32_t& c) {
  if (c != std::numeric_limits<std::uint32_t>::max()) ++c;
}

bool parse_double(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size() && std::isfinite(*out);
}

bool parse_uint(const std::string& s, std::uint64_t* out) {
  if (s.empty() || s[0] < '0' || s[0] > '9') return false;
  errno = 0;
  char* end = nullptr;
  *out = std::strtoull(s.c_str(), &end, 10);
  return errno == 0 && end == s.c_str() + s.size();
}

}  // namespace

std::string RateLimitOptions::validate() const {
  if (!(interval_s >= 1e-6 && interval_s <= 3600)) return "interval_s must lie in [1e-6, 3600]";
  if (burst < 1 || burst > 100000) return "burst must lie in [1, 100000]";
  if (leak > 16) return "leak must lie in [0, 16]";
  if (max_clients < 1 || max_clients > (1u << 24)) return "max_clients must lie in [1, 16777216]";
  if (ipv4_prefix > 32) return "ipv4_prefix must lie in [0, 32]";
  if (ipv6_prefix > 128) return "ipv6_prefix must lie in [0, 128]";
  return {};
}

std::optional<RateLimitOptions> parse_rate_limit(std::string_view text,
                                                 const RateLimitOptions& base, std::string* error) {
  auto fail = [&](const std::string& m) -> std::optional<RateLimitOptions> {
    if (error) *error = m;
    return std::nullopt;
  };
  RateLimitOptions o = base;
  if (text == "off") {
    o.enabled = false;
    return o;
  }
  o.enabled = true;
  if (text == "on") return o;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item(text.substr(pos, comma - pos));
    pos = comma + 1;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      return fail("ratelimit: '" + item +
                  "' is not FIELD=VALUE (fields: interval, burst, leak, clients, ipv4-prefix, "
                  "ipv6-prefix; or 'off')");
    }
    const std::string field = item.substr(0, eq), value = item.substr(eq + 1);
    std::uint64_t u = 0;
    if (field == "interval") {
      if (!parse_double(value, &o.interval_s))
        return fail("ratelimit: interval '" + value + "' is not a number of seconds");
    } else if (field == "burst" || field == "leak" || field == "clients" ||
               field == "ipv4-prefix" || field == "ipv6-prefix") {
      if (!parse_uint(value, &u) || u > (1ull << 32))
        return fail("ratelimit: " + field + " '" + value + "' is not a whole number");
      if (field == "burst") o.burst = static_cast<unsigned>(u);
      if (field == "leak") o.leak = static_cast<unsigned>(u);
      if (field == "clients") o.max_clients = static_cast<std::size_t>(u);
      if (field == "ipv4-prefix") o.ipv4_prefix = static_cast<unsigned>(u);
      if (field == "ipv6-prefix") o.ipv6_prefix = static_cast<unsigned>(u);
    } else {
      return fail("ratelimit: unknown field '" + field +
                  "' (fields: interval, burst, leak, clients, ipv4-prefix, ipv6-prefix)");
    }
  }
  if (auto m = o.validate(); !m.empty()) return fail("ratelimit: " + m);
  return o;
}

std::string to_string(const RateLimitOptions& o) {
  if (!o.enabled) return "off";
  char buf[200];
  std::snprintf(buf, sizeof buf, "interval=%.9g,burst=%u,leak=%u,clients=%zu", o.interval_s,
                o.burst, o.leak, o.max_clients);
  return buf;
}

RateLimiter::RateLimiter(const RateLimitOptions& options) : opt_(options) {
  if (auto m = options.validate(); !m.empty())
    throw std::invalid_argument("RateLimitOptions: " + m);
  interval_ns_ = std::max<std::int64_t>(1, std::llround(options.interval_s * 1e9));
  tolerance_ns_ = static_cast<std::int64_t>(options.burst - 1) * interval_ns_;
  std::uint64_t seed = options.seed;
  if (seed == 0) {
    std::random_device rd;
    seed = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  }
  salt_ = mix(seed);
  rng_ = mix(seed ^ 0x5851f42d4c957f2dull) | 1;
  if (options.enabled) table_.resize(options.max_clients);
  last_now_ = std::numeric_limits<std::int64_t>::min();
}

std::size_t RateLimiter::slot_of(std::uint64_t hi, std::uint64_t lo) const {
  return static_cast<std::size_t>(mix(mix(hi ^ salt_) ^ lo) % table_.size());
}

bool RateLimiter::leak_draw() {
  rng_ ^= rng_ >> 12;  // xorshift64*
  rng_ ^= rng_ << 25;
  rng_ ^= rng_ >> 27;
  const std::uint64_t r = rng_ * 0x2545f4914f6cdd1dull;
  return (r >> (64 - opt_.leak)) == 0;
}

RateDecision RateLimiter::check(const Endpoint& from, std::int64_t now_ns) {
  if (!opt_.enabled) {
    ++stats_.answered;
    return RateDecision::kAnswer;
  }
  const auto a = IpAddress::from_endpoint(from);
  if (!a) {
    ++stats_.limited;
    return RateDecision::kLimited;
  }
  return check(*a, now_ns);
}

RateDecision RateLimiter::check(const IpAddress& a, std::int64_t now_ns) {
  if (!opt_.enabled) {
    ++stats_.answered;
    return RateDecision::kAnswer;
  }
  const std::int64_t now = std::max(now_ns, last_now_);
  last_now_ = now;
  std::uint64_t hi = 0, lo = 0;
  if (a.v6) {
    hi = top_bits(load_be64(a.bytes.data()), std::min(opt_.ipv6_prefix, 64u));
    lo = top_bits(load_be64(a.bytes.data() + 8), opt_.ipv6_prefix > 64 ? opt_.ipv6_prefix - 64 : 0);
  } else {
    const std::uint64_t v4 = (std::uint64_t{a.bytes[0]} << 24) | (std::uint64_t{a.bytes[1]} << 16) |
                             (std::uint64_t{a.bytes[2]} << 8) | a.bytes[3];
    lo = top_bits(v4 << 32, opt_.ipv4_prefix) >> 32;
  }
  // Probe the window: this address's entry, else an empty one, else the stalest.
  const std::size_t n = table_.size();
  const std::size_t start = slot_of(hi ^ (a.v6 ? 1 : 0), lo);
  Entry* found = nullptr;
  Entry* empty = nullptr;
  Entry* stalest = nullptr;
  for (std::size_t k = 0; k < std::min(kWindow, n); ++k) {
    Entry& e = table_[(start + k) % n];
    if (!e.used) {
      if (!empty) empty = &e;
      continue;
    }
    if (e.key_hi == hi && e.key_lo == lo && e.v6 == a.v6) {
      found = &e;
      break;
    }
    if (!stalest || e.last_seen < stalest->last_seen) stalest = &e;
  }
  if (!found) {
    found = empty ? empty : stalest;
    if (empty) {
      ++stats_.clients;
    } else {
      ++stats_.evicted;
    }
    *found = Entry{};
    found->used = true;
    found->v6 = a.v6;
    found->key_hi = hi;
    found->key_lo = lo;
    found->tat = now;
  }
  Entry& e = *found;
  e.last_seen = now;
  bump(e.requests);
  if (e.tat < now) e.tat = now;
  if (e.tat - now <= tolerance_ns_) {
    e.tat += interval_ns_;
    ++stats_.answered;
    return RateDecision::kAnswer;
  }
  if (opt_.leak > 0 && leak_draw()) {
    ++stats_.leaked;
    return RateDecision::kLeaked;
  }
  bump(e.limited);
  ++stats_.limited;
  return RateDecision::kLimited;
}

std::vector<RateLimitedClient> RateLimiter::most_limited(std::size_t n) const {
  std::vector<const Entry*> used;
  for (const Entry& e : table_) {
    if (e.used && e.limited > 0) used.push_back(&e);
  }
  const std::size_t k = std::min(n, used.size());
  std::partial_sort(used.begin(), used.begin() + static_cast<std::ptrdiff_t>(k), used.end(),
                    [](const Entry* a, const Entry* b) { return a->limited > b->limited; });
  std::vector<RateLimitedClient> out;
  for (std::size_t i = 0; i < k; ++i) {
    const Entry& e = *used[i];
    IpAddress a;
    a.v6 = e.v6;
    if (e.v6) {
      for (int b = 0; b < 8; ++b) {
        a.bytes[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(e.key_hi >> (56 - 8 * b));
        a.bytes[static_cast<std::size_t>(b) + 8] =
            static_cast<std::uint8_t>(e.key_lo >> (56 - 8 * b));
      }
    } else {
      for (int b = 0; b < 4; ++b)
        a.bytes[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(e.key_lo >> (24 - 8 * b));
    }
    const unsigned prefix = e.v6 ? opt_.ipv6_prefix : opt_.ipv4_prefix;
    std::string addr = a.to_string();
    if (prefix < a.bits()) addr += "/" + std::to_string(prefix);
    out.push_back(RateLimitedClient{addr, e.requests, e.limited});
  }
  return out;
}

}  // namespace chronoscan::net
