// Text helpers: whitespace, quoting, strict number parsing, comma lists.
#include "chronoscan/common/text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace chronoscan::common {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && is_space(s[i])) ++i;
    const std::size_t start = i;
    while (i < s.size() && !is_space(s[i])) ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

std::string quote(std::string_view token, std::size_t max_chars) {
  std::string out = "'";
  const std::size_t n = std::min(token.size(), max_chars);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'') {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (token.size() > n) out += "...";
  return out + "'";
}

bool ends_with_ci(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  const std::string_view tail = s.substr(s.size() - suffix.size());
  for (std::size_t i = 0; i < tail.size(); ++i) {
    char c = tail[i];
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c != suffix[i]) return false;
  }
  return true;
}

namespace {

/// std::from_chars on the whole token with one optional leading '+' (from_chars takes none).
/// Out of range is reported before trailing characters, as the laser readers always did.
template <class T, class... Format>
NumberStatus from_chars_whole(std::string_view token, T* out, Format... format) {
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (first != last && *first == '+') ++first;
  T v{};
  const auto r = std::from_chars(first, last, v, format...);
  if (r.ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (r.ec != std::errc() || r.ptr != last || first == last ||
      (first != token.data() && *first == '-'))
    return NumberStatus::kNotANumber;
  *out = v;
  return NumberStatus::kOk;
}

}  // namespace

NumberStatus parse_real(std::string_view token, double* out) {
  const NumberStatus s = from_chars_whole(token, out, std::chars_format::general);
  if (s == NumberStatus::kOk && !std::isfinite(*out)) return NumberStatus::kNotFinite;
  return s;
}

NumberStatus parse_integer(std::string_view token, std::int64_t* out) {
  return from_chars_whole(token, out);
}

std::optional<double> parse_double(std::string_view token) {
  double v = 0;
  if (parse_real(token, &v) != NumberStatus::kOk) return std::nullopt;
  return v;
}

std::optional<std::int64_t> parse_int(std::string_view token) {
  std::int64_t v = 0;
  if (parse_integer(token, &v) != NumberStatus::kOk) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> parse_uint(std::string_view token) {
  std::uint64_t v = 0;  // from_chars reads no '-' into an unsigned type
  if (from_chars_whole(token, &v) != NumberStatus::kOk) return std::nullopt;
  return v;
}

namespace {

[[noreturn]] void not_a_number(std::string_view token, std::string_view what) {
  throw std::invalid_argument(std::string(what) + ": " + quote(token) + " is not a number");
}

}  // namespace

double to_double(std::string_view token, std::string_view what) {
  const auto v = parse_double(token);
  if (!v) not_a_number(token, what);
  return *v;
}

std::int64_t to_int(std::string_view token, std::string_view what) {
  const auto v = parse_int(token);
  if (!v) not_a_number(token, what);
  return *v;
}

std::vector<std::string> split_list(std::string_view text, std::string_view what) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    const std::string_view item = text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (item.empty())
      throw std::invalid_argument(std::string(what) + ": empty item in " + quote(text));
    out.emplace_back(item);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::vector<double> parse_number_list(std::string_view text, std::string_view what) {
  std::vector<double> out;
  for (const auto& item : split_list(text, what)) out.push_back(to_double(item, what));
  return out;
}

std::string round_trip(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace chronoscan::common
