// Text helpers shared by every module's parsers and messages: whitespace, quoting of
// untrusted tokens, strict number parsing, comma lists, file extensions.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace chronoscan::common {

bool is_space(char c);  ///< ' ', \t, \r, \v, \f (not \n)
/// `s` without leading and trailing is_space() characters.
std::string_view trim(std::string_view s);
/// The tokens of `s` separated by is_space() characters.
std::vector<std::string_view> split_ws(std::string_view s);

/// `token` in single quotes for an error message: at most `max_chars` characters (then
/// "..."), non-printable bytes and quotes as \xNN. Safe for hostile input.
std::string quote(std::string_view token, std::size_t max_chars = 40);

/// Whether `s` ends with `suffix` (lower case), ignoring the case of `s`: file extensions.
bool ends_with_ci(std::string_view s, std::string_view suffix);

/// How a number token parsed (parse_real, parse_integer).
enum class NumberStatus {
  kOk,
  kNotANumber,  ///< not the syntax, or trailing characters
  kOutOfRange,  ///< the syntax, but beyond the type's range (a real: overflow or underflow)
  kNotFinite,   ///< "inf", "nan" and the like (reals only; the value is stored)
};

/// Strict decimal real: the whole token must be the number, with no surrounding space: an
/// optional '+' or '-', digits with an optional fraction and exponent, as std::from_chars
/// (chars_format::general) reads them; "inf"/"nan" give kNotFinite; no hex. `*out` is set on
/// kOk and kNotFinite.
NumberStatus parse_real(std::string_view token, double* out);
/// Strict decimal integer: optional '+' or '-', then digits only; `*out` set on kOk.
NumberStatus parse_integer(std::string_view token, std::int64_t* out);

/// parse_real / parse_integer, finite and in range only; nullopt otherwise. parse_uint: an
/// optional '+', then digits (no '-').
std::optional<double> parse_double(std::string_view token);
std::optional<std::int64_t> parse_int(std::string_view token);
std::optional<std::uint64_t> parse_uint(std::string_view token);

/// The same, throwing std::invalid_argument "<what>: '<token>' is not a number" (the token
/// as quote() writes it).
double to_double(std::string_view token, std::string_view what);
std::int64_t to_int(std::string_view token, std::string_view what);

/// "a,b,c" -> {"a", "b", "c"} (items not trimmed); an empty item throws
/// std::invalid_argument "<what>: empty item in '<text>'".
std::vector<std::string> split_list(std::string_view text, std::string_view what);
/// "4,8,16" -> {4, 8, 16}: split_list, then to_double on each item.
std::vector<double> parse_number_list(std::string_view text, std::string_view what);

/// %.17g: enough digits to read back the same double.
std::string round_trip(double v);

}  // namespace chronoscan::common
