// The laser module's parsers and messages use the project's text helpers
// (chronoscan/common/text.hpp) under their old names (internal header).
#pragma once

#include <string>
#include <string_view>

#include "chronoscan/common/text.hpp"

namespace chronoscan::laser::detail {

using common::is_space;
using common::split_ws;
using common::trim;

/// `token` in single quotes for an error message: at most 40 characters, non-printable
/// bytes as \xNN.
inline std::string quote(std::string_view token) { return common::quote(token); }

/// %.17g: enough digits to read back the same double.
inline std::string num(double v) { return common::round_trip(v); }

}  // namespace chronoscan::laser::detail
