// The exchange log format read by `chronoscan sync replay` and written by the client
// daemon's --log-exchanges: a CSV with the header
//   client_send,server_recv,server_send,client_recv
// and one exchange per row, in order, each field a decimal number of seconds on the
// clock that took it (read exactly to the nanosecond). Columns may come in any order
// and other columns are ignored; blank lines and lines starting with '#' are skipped.
#pragma once

#include <cstddef>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

struct ExchangeRow {
  Exchange exchange;
  std::size_t line = 0;  ///< 1-based line number in the input
};

struct ExchangeCsvResult {
  std::vector<ExchangeRow> rows;
  bool ok = true;
  std::size_t error_line = 0;  ///< 1-based line of the first error (0: none / no line)
  std::string error;           ///< "<source>:<line>: <what>" when !ok
};

struct ExchangeCsvLimits {
  std::size_t max_line_bytes = 1 << 16;  ///< longer lines are an error
  std::size_t max_rows = 100'000'000;    ///< more rows are an error
};

/// Parses the whole stream. Never throws on bad input: the first malformed line
/// (wrong field count, a field that is not a number of seconds, a missing column in
/// the header, a line too long) ends parsing with ok = false and a message naming
/// `source` and the line.
ExchangeCsvResult read_exchange_csv(std::istream& in, std::string_view source,
                                    const ExchangeCsvLimits& limits = {});

/// Splits one CSV line on commas (no quoting: the format has only numbers).
std::vector<std::string_view> split_csv_line(std::string_view line);

/// Writes the header and one row per exchange.
void write_exchange_csv(std::ostream& out, const std::vector<Exchange>& exchanges);
void write_exchange_csv_header(std::ostream& out);
void write_exchange_csv_row(std::ostream& out, const Exchange& e);

}  // namespace chronoscan::sync
