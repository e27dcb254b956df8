#include "chronoscan/sync/time.hpp"

#include <cmath>
#include <cstdlib>

namespace chronoscan::sync {

std::string validate(const Exchange& e) {
  if (e.client_recv < e.client_send) return "client_recv is earlier than client_send";
  if (e.server_send < e.server_recv) return "server_send is earlier than server_recv";
  // Every difference the estimators take must fit in int64 nanoseconds (292 years).
  std::int64_t a = 0, b = 0, c = 0;
  if (__builtin_sub_overflow(e.client_send.ns(), e.server_recv.ns(), &a) ||
      __builtin_sub_overflow(e.client_recv.ns(), e.server_send.ns(), &a) ||
      __builtin_sub_overflow(e.client_recv.ns(), e.client_send.ns(), &b) ||
      __builtin_sub_overflow(e.server_send.ns(), e.server_recv.ns(), &c) ||
      __builtin_sub_overflow(b, c, &a)) {
    return "readings too far apart for nanosecond arithmetic";
  }
  return {};
}

namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

std::optional<std::int64_t> parse_seconds_ns(std::string_view s) {
  // Trim surrounding blanks (CSV fields may carry them).
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  if (s.empty()) return std::nullopt;

  std::size_t i = 0;
  bool negative = false;
  if (s[i] == '+' || s[i] == '-') {
    negative = s[i] == '-';
    ++i;
  }
  // Significant digits without the decimal point, and the power of ten they carry.
  std::string digits;
  long long exp10 = 0;
  bool any_digit = false;
  bool seen_point = false;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (is_digit(c)) {
      any_digit = true;
      if (digits.empty() && c == '0') {
        if (seen_point) --exp10;  // leading zero after the point
        continue;
      }
      if (digits.size() < 64) {
        digits.push_back(c);
        if (seen_point) --exp10;
      } else if (!seen_point) {
        ++exp10;  // too many digits to matter: drop them, keep the magnitude
      }
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (!any_digit) return std::nullopt;
  if (i < s.size()) {
    if (s[i] != 'e' && s[i] != 'E') return std::nullopt;
    ++i;
    bool eneg = false;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) {
      eneg = s[i] == '-';
      ++i;
    }
    if (i >= s.size()) return std::nullopt;
    long long e = 0;
    for (; i < s.size(); ++i) {
      if (!is_digit(s[i])) return std::nullopt;
      if (e < 100000) e = e * 10 + (s[i] - '0');
    }
    exp10 += eneg ? -e : e;
  }
  if (digits.empty()) return 0;

  // value_ns = digits * 10^(exp10 + 9); keep `keep` leading digits, round on the next.
  const long long shift = exp10 + 9;
  const long long keep = static_cast<long long>(digits.size()) + shift;
  if (keep > 19) return std::nullopt;  // >= 1e19 ns overflows int64
  unsigned long long value = 0;
  for (long long k = 0; k < keep; ++k) {
    const unsigned d = k < static_cast<long long>(digits.size())
                           ? static_cast<unsigned>(digits[static_cast<std::size_t>(k)] - '0')
                           : 0u;
    value = value * 10 + d;
  }
  if (keep >= 0 && keep < static_cast<long long>(digits.size()) &&
      digits[static_cast<std::size_t>(keep)] >= '5') {
    ++value;
  }
  const unsigned long long limit = negative ? 9223372036854775808ull : 9223372036854775807ull;
  if (value > limit) return std::nullopt;
  if (negative) {
    return value == 9223372036854775808ull ? std::numeric_limits<std::int64_t>::min()
                                           : -static_cast<std::int64_t>(value);
  }
  return static_cast<std::int64_t>(value);
}

std::string format_seconds(std::int64_t ns) {
  const bool negative = ns < 0;
  // Work in unsigned to survive INT64_MIN.
  const unsigned long long mag =
      negative ? 0ull - static_cast<unsigned long long>(ns) : static_cast<unsigned long long>(ns);
  const unsigned long long whole = mag / 1000000000ull;
  const unsigned long long frac = mag % 1000000000ull;
  std::string out = negative ? "-" : "";
  out += std::to_string(whole);
  out += '.';
  std::string f = std::to_string(frac);
  out.append(9 - f.size(), '0');
  out += f;
  return out;
}

}  // namespace chronoscan::sync
