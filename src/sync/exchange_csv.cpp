#include "chronoscan/sync/exchange_csv.hpp"

#include <array>

namespace chronoscan::sync {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

constexpr std::array<std::string_view, 4> kColumns = {"client_send", "server_recv", "server_send",
                                                      "client_recv"};

}  // namespace

std::vector<std::string_view> split_csv_line(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

ExchangeCsvResult read_exchange_csv(std::istream& in, std::string_view source,
                                    const ExchangeCsvLimits& limits) {
  ExchangeCsvResult r;
  auto fail = [&](std::size_t line, const std::string& what) {
    r.ok = false;
    r.error_line = line;
    r.error = std::string(source) + ":" + std::to_string(line) + ": " + what;
    r.rows.clear();
    return r;
  };
  std::string line;
  std::size_t lineno = 0;
  std::array<std::size_t, 4> col{};
  std::size_t ncols = 0;
  bool have_header = false;
  while (true) {
    line.clear();
    // Read a line without letting a hostile input grow it without bound.
    char c;
    bool got_any = false;
    bool too_long = false;
    while (in.get(c)) {
      got_any = true;
      if (c == '\n') break;
      if (line.size() >= limits.max_line_bytes) {
        too_long = true;
        break;
      }
      line.push_back(c);
    }
    if (!got_any) break;
    ++lineno;
    if (too_long)
      return fail(lineno, "line longer than " + std::to_string(limits.max_line_bytes) + " bytes");
    if (line.find('\0') != std::string::npos) return fail(lineno, "NUL byte in line");
    const std::string_view text = trim(line);
    if (text.empty() || text.front() == '#') continue;
    const auto fields = split_csv_line(text);
    if (!have_header) {
      std::array<bool, 4> found{};
      for (std::size_t i = 0; i < fields.size(); ++i) {
        std::string_view f = fields[i];
        if (i == 0 && f.size() >= 3 && f.substr(0, 3) == "\xEF\xBB\xBF") f.remove_prefix(3);  // BOM
        for (std::size_t k = 0; k < kColumns.size(); ++k) {
          if (f == kColumns[k]) {
            if (found[k])
              return fail(lineno, "column '" + std::string(kColumns[k]) + "' appears twice");
            found[k] = true;
            col[k] = i;
          }
        }
      }
      for (std::size_t k = 0; k < kColumns.size(); ++k) {
        if (!found[k]) {
          return fail(lineno, "header lacks column '" + std::string(kColumns[k]) +
                                  "' (expected client_send,server_recv,server_send,client_recv)");
        }
      }
      ncols = fields.size();
      have_header = true;
      continue;
    }
    if (fields.size() != ncols) {
      return fail(lineno, "expected " + std::to_string(ncols) + " fields, found " +
                              std::to_string(fields.size()));
    }
    std::array<std::int64_t, 4> ns{};
    for (std::size_t k = 0; k < kColumns.size(); ++k) {
      const auto v = parse_seconds_ns(fields[col[k]]);
      if (!v) {
        return fail(lineno, std::string(kColumns[k]) + ": '" +
                                std::string(fields[col[k]].substr(0, 40)) +
                                "' is not a number of seconds");
      }
      ns[k] = *v;
    }
    if (r.rows.size() >= limits.max_rows) return fail(lineno, "too many rows");
    r.rows.push_back({Exchange{ClientTime::from_ns(ns[0]), ServerTime::from_ns(ns[1]),
                               ServerTime::from_ns(ns[2]), ClientTime::from_ns(ns[3])},
                      lineno});
  }
  if (in.bad()) return fail(lineno, "read error");
  if (!have_header)
    return fail(lineno,
                "no header line (expected client_send,server_recv,server_send,client_recv)");
  return r;
}

void write_exchange_csv_header(std::ostream& out) {
  out << "client_send,server_recv,server_send,client_recv\n";
}

void write_exchange_csv_row(std::ostream& out, const Exchange& e) {
  out << format_seconds(e.client_send.ns()) << ',' << format_seconds(e.server_recv.ns()) << ','
      << format_seconds(e.server_send.ns()) << ',' << format_seconds(e.client_recv.ns()) << '\n';
}

void write_exchange_csv(std::ostream& out, const std::vector<Exchange>& exchanges) {
  write_exchange_csv_header(out);
  for (const auto& e : exchanges) write_exchange_csv_row(out, e);
}

}  // namespace chronoscan::sync
