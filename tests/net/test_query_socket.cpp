#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/net/query_socket.hpp"
#include "support/temp_dir.hpp"

namespace cn = chronoscan::net;
namespace cs = chronoscan::sync;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

class TempDir : public chronoscan::testing::TempDir {
 public:
  TempDir() : chronoscan::testing::TempDir("csq") {}
};

// ---- a strict parser for the flat JSON objects the server writes --------------------

struct JsonValue {
  enum Kind { kString, kNumber, kBool, kNull } kind = kNull;
  std::string text;  // the string's value, or the number's literal
  bool boolean = false;
  double number() const { return std::strtod(text.c_str(), nullptr); }
  std::int64_t integer() const {
    std::int64_t v = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    EXPECT_TRUE(r.ec == std::errc() && r.ptr == text.data() + text.size()) << text;
    return v;
  }
};
using JsonObject = std::map<std::string, JsonValue>;

class FlatJsonParser {
 public:
  explicit FlatJsonParser(std::string_view s) : s_(s) {}

  std::optional<JsonObject> parse() {
    JsonObject out;
    ws();
    if (!eat('{')) return std::nullopt;
    ws();
    if (eat('}')) return finish(out);
    for (;;) {
      ws();
      auto key = string();
      if (!key) return std::nullopt;
      ws();
      if (!eat(':')) return std::nullopt;
      ws();
      auto value = this->value();
      if (!value || out.count(*key) != 0) return std::nullopt;
      out[*key] = *value;
      ws();
      if (eat(',')) continue;
      if (eat('}')) return finish(out);
      return std::nullopt;
    }
  }

 private:
  std::optional<JsonObject> finish(const JsonObject& o) {
    ws();
    return i_ == s_.size() ? std::optional<JsonObject>(o) : std::nullopt;
  }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t')) ++i_;
  }
  bool eat(char c) {
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  bool literal(std::string_view w) {
    if (s_.substr(i_, w.size()) != w) return false;
    i_ += w.size();
    return true;
  }
  static void put_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  std::optional<std::string> string() {
    if (!eat('"')) return std::nullopt;
    std::string out;
    while (i_ < s_.size()) {
      const auto c = static_cast<unsigned char>(s_[i_++]);
      if (c == '"') return out;
      if (c < 0x20) return std::nullopt;  // raw control characters are not JSON
      if (c != '\\') {
        out += static_cast<char>(c);
        continue;
      }
      if (i_ >= s_.size()) return std::nullopt;
      const char e = s_[i_++];
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out += e;
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'u': {
          if (i_ + 4 > s_.size()) return std::nullopt;
          unsigned cp = 0;
          const auto r = std::from_chars(s_.data() + i_, s_.data() + i_ + 4, cp, 16);
          if (r.ptr != s_.data() + i_ + 4) return std::nullopt;
          i_ += 4;
          if (cp >= 0xD800 && cp <= 0xDFFF) return std::nullopt;  // never written
          put_utf8(out, cp);
          break;
        }
        default:
          return std::nullopt;
      }
    }
    return std::nullopt;
  }
  std::optional<JsonValue> value() {
    JsonValue v;
    if (i_ < s_.size() && s_[i_] == '"') {
      auto str = string();
      if (!str) return std::nullopt;
      v.kind = JsonValue::kString;
      v.text = *str;
      return v;
    }
    if (literal("true")) {
      v.kind = JsonValue::kBool;
      v.boolean = true;
      return v;
    }
    if (literal("false")) {
      v.kind = JsonValue::kBool;
      return v;
    }
    if (literal("null")) return v;
    // -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
    const std::size_t start = i_;
    eat('-');
    if (eat('0')) {
    } else if (i_ < s_.size() && s_[i_] >= '1' && s_[i_] <= '9') {
      digits();
    } else {
      return std::nullopt;
    }
    if (eat('.') && !digits()) return std::nullopt;
    if (eat('e') || eat('E')) {
      if (!eat('+')) eat('-');
      if (!digits()) return std::nullopt;
    }
    v.kind = JsonValue::kNumber;
    v.text = std::string(s_.substr(start, i_ - start));
    return v;
  }
  bool digits() {
    const std::size_t start = i_;
    while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') ++i_;
    return i_ > start;
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

JsonObject parse_json(const std::string& text) {
  auto parsed = FlatJsonParser(text).parse();
  EXPECT_TRUE(parsed.has_value()) << "not a flat JSON object: " << text;
  return parsed.value_or(JsonObject{});
}

// ---- a served mapping ----------------------------------------------------------------

cn::MappingSnapshot valid_snapshot() {
  cn::MappingSnapshot s;
  s.valid = true;
  s.status = cs::SyncStatus::kSynchronised;
  s.exchanges = 4321;
  s.upsets = 3;
  s.generation = 99;
  s.model.anchor = cs::ServerTime::from_ns(1'700'000'000'123'456'789);
  s.model.anchor_offset = cs::Duration(1'000'000'000'000 - 1'700'000'000'123'456'789);
  s.model.anchor_offset_frac = 0.7;
  s.model.skew = 31.25e-6;
  s.bound.available = true;
  s.bound.confidence = 0.95;
  s.bound.offset_ns = 2100.5;
  s.bound.slope = 3e-6;
  s.bound.from = cs::ServerTime::from_ns(1'700'000'000'000'000'000);
  s.bound.to = s.model.anchor;
  s.updated_local_ns = 1'000'000'000'000 + 5'000'000'000;
  return s;
}

/// A QueryServer driven by a thread that polls fd() and calls handle(), as the daemon does.
class ServedMapping {
 public:
  explicit ServedMapping(const std::string& path, cn::MappingSnapshot s = {},
                         std::int64_t local_now = 1'000'000'000'000 + 7'000'000'000)
      : snapshot_(s), local_now_(local_now) {
    server_.emplace(
        path,
        [this] {
          std::lock_guard<std::mutex> lock(mutex_);
          return snapshot_;
        },
        [this] { return cs::ClientTime::from_ns(local_now_.load()); });
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        pollfd p{server_->fd(), POLLIN, 0};
        if (::poll(&p, 1, 5) > 0) server_->handle();
      }
    });
  }
  ~ServedMapping() {
    stop_ = true;
    thread_.join();
  }
  void set(const cn::MappingSnapshot& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_ = s;
  }
  std::int64_t local_now() const { return local_now_.load(); }

 private:
  std::mutex mutex_;
  cn::MappingSnapshot snapshot_;
  std::atomic<std::int64_t> local_now_;
  std::optional<cn::QueryServer> server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::string query(const std::string& path, const std::string& request) {
  std::string error;
  auto reply = cn::query_socket(path, request, 2000, &error);
  EXPECT_TRUE(reply.has_value()) << error;
  return reply.value_or("");
}

/// A raw client connection (for misbehaving clients).
int connect_raw(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  EXPECT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0)
      << std::strerror(errno);
  return fd;
}

/// Reads until EOF (or error) or the timeout; returns what arrived, nullopt on timeout.
std::optional<std::string> read_until_eof(int fd, int timeout_ms) {
  std::string out;
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return std::nullopt;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    char buffer[512];
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) return out;
    out.append(buffer, static_cast<std::size_t>(n));
  }
}

/// A socket file left behind by a process that is gone: bound, then closed, not unlinked.
void make_stale_socket(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  ::close(fd);
  ASSERT_TRUE(fs::is_socket(path));
}

}  // namespace

TEST(QueryJson, QuoteEscapesEverythingJsonRequires) {
  EXPECT_EQ(cn::json_quote(""), "\"\"");
  EXPECT_EQ(cn::json_quote("plain text"), "\"plain text\"");
  EXPECT_EQ(cn::json_quote("a\"b\\c/d"), "\"a\\\"b\\\\c/d\"");
  EXPECT_EQ(cn::json_quote("\n\r\t\b\f"), "\"\\n\\r\\t\\b\\f\"");
  EXPECT_EQ(cn::json_quote(std::string("\x01\x1f\x7f", 3)), "\"\\u0001\\u001f\\u007f\"");
  EXPECT_EQ(cn::json_quote(std::string("nul\0byte", 8)), "\"nul\\u0000byte\"");
  // Well-formed UTF-8 passes through; anything else becomes U+FFFD, byte by byte.
  EXPECT_EQ(cn::json_quote("\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x95\x90"),
            "\"\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x95\x90\"");
  EXPECT_EQ(cn::json_quote("\xff"), "\"\\ufffd\"");
  EXPECT_EQ(cn::json_quote("a\xc3"), "\"a\\ufffd\"");                                 // truncated
  EXPECT_EQ(cn::json_quote("\xc0\xaf"), "\"\\ufffd\\ufffd\"");                        // overlong
  EXPECT_EQ(cn::json_quote("\xed\xa0\x80"), "\"\\ufffd\\ufffd\\ufffd\"");             // surrogate
  EXPECT_EQ(cn::json_quote("\xf4\x90\x80\x80"), "\"\\ufffd\\ufffd\\ufffd\\ufffd\"");  // > U+10FFFF
}

TEST(QueryJson, StatusOfAValidMapping) {
  const cn::MappingSnapshot s = valid_snapshot();
  const cs::ClientTime now = cs::ClientTime::from_ns(1'000'000'000'000 + 9'000'000'000);
  const auto j = parse_json(cn::query_status_json(s, now));
  const cs::ServerTime at_update = s.model.to_server(cs::ClientTime::from_ns(s.updated_local_ns));
  EXPECT_EQ(j.at("status").text, "synchronised");
  EXPECT_TRUE(j.at("valid").boolean);
  // Doubles round-trip exactly; integers are written in full.
  EXPECT_EQ(j.at("skew").number(), s.model.skew);
  EXPECT_EQ(j.at("offset_s").number(), s.model.offset_seconds_at(at_update));
  EXPECT_EQ(j.at("offset_ns").integer(), s.model.offset_at(at_update).count());
  EXPECT_EQ(j.at("error_bound_s").number(), s.bound.at(at_update) * 1e-9);
  EXPECT_EQ(j.at("exchanges").integer(), 4321);
  EXPECT_EQ(j.at("upsets").integer(), 3);
  EXPECT_EQ(j.at("local_now_ns").integer(), now.ns());
  EXPECT_EQ(j.at("server_now_ns").integer(), s.model.to_server(now).ns());
  EXPECT_EQ(j.at("updated_local_ns").integer(), s.updated_local_ns);
  EXPECT_EQ(j.at("generation").integer(), 99);
}

TEST(QueryJson, StatusWithoutAMappingHasNulls) {
  cn::MappingSnapshot s;
  s.status = cs::SyncStatus::kConverging;  // not valid: reported as unsynchronised
  s.exchanges = 2;
  const auto j = parse_json(cn::query_status_json(s, cs::ClientTime::from_ns(-5)));
  EXPECT_EQ(j.at("status").text, "unsynchronised");
  EXPECT_FALSE(j.at("valid").boolean);
  for (const char* k : {"skew", "offset_s", "offset_ns", "error_bound_s", "server_now_ns"}) {
    EXPECT_EQ(j.at(k).kind, JsonValue::kNull) << k;
  }
  EXPECT_EQ(j.at("exchanges").integer(), 2);
  EXPECT_EQ(j.at("local_now_ns").integer(), -5);
  // An unavailable bound is null too (JSON has no infinity).
  cn::MappingSnapshot v = valid_snapshot();
  v.bound.available = false;
  const auto k = parse_json(cn::query_status_json(v, cs::ClientTime::from_ns(0)));
  EXPECT_EQ(k.at("error_bound_s").kind, JsonValue::kNull);
  EXPECT_EQ(k.at("skew").kind, JsonValue::kNumber);
}

TEST(QueryJson, RequestsAndMalformedLines) {
  const cn::MappingSnapshot s = valid_snapshot();
  const cs::ClientTime now = cs::ClientTime::from_ns(1'000'000'000'000);
  EXPECT_EQ(parse_json(cn::query_reply("status", s, now)).count("skew"), 1u);
  EXPECT_EQ(parse_json(cn::query_reply("status\r", s, now)).count("skew"), 1u);
  const auto to_server = parse_json(cn::query_reply("to_server -12", s, now));
  EXPECT_EQ(to_server.at("local_ns").integer(), -12);
  EXPECT_EQ(to_server.at("server_ns").integer(),
            s.model.to_server(cs::ClientTime::from_ns(-12)).ns());
  const auto plus = parse_json(cn::query_reply("to_local +5", s, now));
  EXPECT_EQ(plus.at("server_ns").integer(), 5);

  const std::string long_garbage(300, 'x');
  const char* bad[] = {"",
                       "\r",
                       "stat",
                       "STATUS",
                       "status now",
                       "status ",
                       "to_server",
                       "to_server ",
                       "to_server abc",
                       "to_server 12abc",
                       "to_server 1 2",
                       "to_server  1",
                       "to_server 1.5",
                       "to_server 9223372036854775808",
                       "to_local -9223372036854775809",
                       "to_local ++1",
                       "\"quoted\" \\ and \x01 control \xff"
                       " bytes",
                       long_garbage.c_str()};
  for (const char* b : bad) {
    const std::string reply = cn::query_reply(b, s, now);
    const auto j = parse_json(reply);
    ASSERT_EQ(j.count("error"), 1u) << b << " -> " << reply;
    EXPECT_EQ(j.size(), 1u) << reply;
    EXPECT_LT(reply.size(), 400u) << "a bad request is echoed only in part";
  }
  const auto j = parse_json(cn::query_reply("\"quoted\" \x01\xff", s, now));
  EXPECT_NE(j.at("error").text.find("\"quoted\" \x01\xef\xbf\xbd"), std::string::npos)
      << j.at("error").text;
}

TEST(QueryServer, StatusAndConversionsOverTheSocket) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  ServedMapping served(path);
  auto j = parse_json(query(path, "status"));
  EXPECT_EQ(j.at("status").text, "unsynchronised");
  EXPECT_FALSE(j.at("valid").boolean);
  EXPECT_EQ(j.at("local_now_ns").integer(), served.local_now());
  j = parse_json(query(path, "to_server 5\n"));
  EXPECT_FALSE(j.at("valid").boolean);
  EXPECT_EQ(j.at("server_ns").kind, JsonValue::kNull);

  const cn::MappingSnapshot s = valid_snapshot();
  served.set(s);
  j = parse_json(query(path, "status\n"));
  EXPECT_EQ(j.at("status").text, "synchronised");
  EXPECT_EQ(j.at("server_now_ns").integer(),
            s.model.to_server(cs::ClientTime::from_ns(served.local_now())).ns());
  EXPECT_EQ(j.at("exchanges").integer(), 4321);

  for (const std::int64_t local :
       {std::int64_t{1'000'000'000'000}, std::int64_t{0}, std::numeric_limits<std::int64_t>::max(),
        std::numeric_limits<std::int64_t>::min()}) {
    j = parse_json(query(path, "to_server " + std::to_string(local)));
    const cs::ServerTime server = s.model.to_server(cs::ClientTime::from_ns(local));
    EXPECT_EQ(j.at("local_ns").integer(), local);
    EXPECT_EQ(j.at("server_ns").integer(), server.ns());
    EXPECT_EQ(j.at("error_bound_s").number(), s.bound.at(server) * 1e-9);
    EXPECT_EQ(j.at("status").text, "synchronised");
    EXPECT_TRUE(j.at("valid").boolean);
  }
  const std::int64_t server = 1'700'000'000'500'000'000;
  j = parse_json(query(path, "to_local " + std::to_string(server) + "\r\n"));
  EXPECT_EQ(j.at("server_ns").integer(), server);
  EXPECT_EQ(j.at("local_ns").integer(), s.model.to_client(cs::ServerTime::from_ns(server)).ns());
  EXPECT_EQ(j.at("error_bound_s").number(), s.bound.at(cs::ServerTime::from_ns(server)) * 1e-9);

  j = parse_json(query(path, "what is the time"));
  EXPECT_NE(j.at("error").text.find("unknown request"), std::string::npos);

  // A line longer than the limit is answered with an error, not read forever.
  const int fd = connect_raw(path);
  const std::string flood(4096, 'a');
  ASSERT_EQ(::send(fd, flood.data(), flood.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(flood.size()));
  const auto reply = read_until_eof(fd, 1000);
  ::close(fd);
  ASSERT_TRUE(reply.has_value());
  EXPECT_NE(reply->find("longer than"), std::string::npos) << *reply;

  // A request without "\n" followed by a shutdown of the sending side is served too.
  const int half = connect_raw(path);
  ASSERT_EQ(::send(half, "status", 6, MSG_NOSIGNAL), 6);
  ::shutdown(half, SHUT_WR);
  const auto half_reply = read_until_eof(half, 1000);
  ::close(half);
  ASSERT_TRUE(half_reply.has_value());
  EXPECT_EQ(parse_json(half_reply->substr(0, half_reply->find('\n'))).count("status"), 1u);
}

TEST(QueryServer, SilentClientsAreDroppedAndDoNotStallOthers) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  ServedMapping served(path, valid_snapshot());
  // 30 clients that connect and send nothing (or half a line). A server that gave each
  // its 10 ms in turn would keep the next client waiting 300 ms; this one never waits.
  std::vector<int> silent;
  for (int i = 0; i < 30; ++i) {
    silent.push_back(connect_raw(path));
    if (i % 2 == 1) {
      EXPECT_EQ(::send(silent.back(), "stat", 4, MSG_NOSIGNAL), 4);
    }
  }
  // Below the 300 ms that serial waiting would take, with room for a loaded machine.
  const auto start = Clock::now();
  const auto j = parse_json(query(path, "status"));
  EXPECT_EQ(j.at("status").text, "synchronised");
  EXPECT_LT(Clock::now() - start, std::chrono::milliseconds(250));
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(parse_json(query(path, "to_local 1")).at("server_ns").integer(), 1);
  }
  // The silent ones are cut off after ~10 ms, with nothing sent.
  for (const int fd : silent) {
    const auto got = read_until_eof(fd, 2000);
    ASSERT_TRUE(got.has_value()) << "the server did not drop a silent client";
    EXPECT_EQ(*got, "");
    ::close(fd);
  }
  EXPECT_LT(Clock::now() - start, std::chrono::milliseconds(1000));
}

TEST(QueryServer, MoreClientsThanConnectionSlots) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  ServedMapping served(path, valid_snapshot());
  // 64 connection slots: 100 silent clients fill them and the backlog; a real query is
  // answered once the silent ones have been dropped.
  std::vector<int> silent;
  for (int i = 0; i < 100; ++i) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
      silent.push_back(fd);
    } else {
      ::close(fd);  // backlog full
    }
  }
  EXPECT_GE(silent.size(), 64u);
  const auto t0 = Clock::now();
  const auto j = parse_json(query(path, "to_server 1"));
  EXPECT_EQ(j.at("local_ns").integer(), 1);
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(1000));
  for (const int fd : silent) ::close(fd);
}

TEST(QueryServer, StaleSocketFileIsReused) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  make_stale_socket(path);
  std::string error;
  EXPECT_FALSE(cn::query_socket(path, "status", 200, &error).has_value());
  EXPECT_NE(error.find(path), std::string::npos) << error;
  {
    ServedMapping served(path, valid_snapshot());
    EXPECT_EQ(parse_json(query(path, "status")).at("valid").boolean, true);
  }
  EXPECT_FALSE(fs::exists(path)) << "the server unlinks its socket on destruction";
}

TEST(QueryServer, LiveSocketIsRefused) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  ServedMapping served(path, valid_snapshot());
  try {
    cn::QueryServer second(
        path, [] { return cn::MappingSnapshot{}; }, [] { return cs::ClientTime{}; });
    FAIL() << "a second server was allowed on a live socket";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("listening"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  // The first server is unaffected, its socket file included.
  EXPECT_TRUE(fs::is_socket(path));
  EXPECT_EQ(parse_json(query(path, "status")).at("status").text, "synchronised");
}

TEST(QueryServer, RefusesPathsThatAreNotSockets) {
  TempDir dir;
  const std::string path = dir.file("notes");
  { std::ofstream(path) << "keep me\n"; }
  auto snapshot = [] { return cn::MappingSnapshot{}; };
  auto now = [] { return cs::ClientTime{}; };
  EXPECT_THROW((cn::QueryServer{path, snapshot, now}), std::runtime_error);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "keep me");
  EXPECT_THROW((cn::QueryServer{dir.file(std::string(120, 's')), snapshot, now}),
               std::invalid_argument);
  EXPECT_THROW((cn::QueryServer{"", snapshot, now}), std::invalid_argument);
  EXPECT_THROW((cn::QueryServer{dir.file("x"), nullptr, now}), std::invalid_argument);
  EXPECT_THROW((cn::QueryServer{dir.file("no/such/dir/q.sock"), snapshot, now}),
               std::runtime_error);
}

TEST(QuerySocketClient, ErrorsNameThePath) {
  TempDir dir;
  const std::string path = dir.file("missing.sock");
  std::string error;
  EXPECT_FALSE(cn::query_socket(path, "status", 100, &error).has_value());
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find(std::strerror(ENOENT)), std::string::npos) << error;
  EXPECT_FALSE(cn::query_socket(path, "two\nlines", 100, &error).has_value());
  EXPECT_FALSE(
      cn::query_socket(dir.file(std::string(120, 'p')), "status", 100, &error).has_value());
  EXPECT_THROW(cn::query_socket(path, "status", -1, &error), std::invalid_argument);
}

TEST(QuerySocketClient, TimesOutOnAServerThatNeverAnswers) {
  TempDir dir;
  const std::string path = dir.file("q.sock");
  // Listening, but handle() is never called.
  cn::QueryServer server(
      path, [] { return cn::MappingSnapshot{}; }, [] { return cs::ClientTime{}; });
  std::string error;
  const auto t0 = Clock::now();
  EXPECT_FALSE(cn::query_socket(path, "status", 50, &error).has_value());
  const auto elapsed = Clock::now() - t0;
  EXPECT_NE(error.find("timed out"), std::string::npos) << error;
  EXPECT_GE(elapsed, std::chrono::milliseconds(45));
  EXPECT_LT(elapsed, std::chrono::milliseconds(1000));
  // The connection waited in the backlog; handle() serves it, late, without trouble.
  server.handle();
  EXPECT_LE(server.open_connections(), 1u);
}
