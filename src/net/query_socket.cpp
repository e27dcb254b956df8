#include "chronoscan/net/query_socket.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "chronoscan/common/os_error.hpp"
#include "chronoscan/common/text.hpp"

namespace chronoscan::net {

namespace {

constexpr std::int64_t kClientBudgetNs = 10'000'000;  // a connection gets 10 ms in all
constexpr std::size_t kMaxConnections = 64;
constexpr std::size_t kMaxRequestBytes = 256;
constexpr std::size_t kMaxReplyBytes = 1 << 16;
constexpr std::size_t kEchoBytes = 48;  // of a bad request, quoted back in the error

// ---- small helpers ------------------------------------------------------------------

using common::os_error;

std::int64_t mono_ns() {
  timespec ts{};
  (void)::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Fills `addr` for `path`; false if it does not fit (sun_path holds 107 bytes + NUL).
bool make_address(const std::string& path, sockaddr_un* addr) {
  std::memset(addr, 0, sizeof *addr);
  addr->sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr->sun_path) return false;
  if (path.find('\0') != std::string::npos) return false;
  std::memcpy(addr->sun_path, path.data(), path.size());
  return true;
}

void close_fd(int fd) {
  if (fd >= 0) (void)::close(fd);
}

// ---- JSON ---------------------------------------------------------------------------

/// Length of the well-formed UTF-8 sequence at the start of s, or 0 if it is not one.
std::size_t utf8_sequence(std::string_view s) {
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char c = b(0);
  std::size_t n = 0;
  unsigned char lo = 0x80;
  unsigned char hi = 0xBF;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;  // no overlong forms
    if (c == 0xED) hi = 0x9F;  // no surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;  // no overlong forms
    if (c == 0xF4) hi = 0x8F;  // nothing above U+10FFFF
  } else {
    return 0;
  }
  if (s.size() < n) return 0;
  if (b(1) < lo || b(1) > hi) return 0;
  for (std::size_t i = 2; i < n; ++i) {
    if (b(i) < 0x80 || b(i) > 0xBF) return 0;
  }
  return n;
}

void append_number(std::string& out, double x) {
  if (!std::isfinite(x)) {
    out += "null";
    return;
  }
  char buffer[64];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, x);  // shortest round trip
  out.append(buffer, r.ptr);
}

template <class Int>
void append_integer(std::string& out, Int x) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, x);
  out.append(buffer, r.ptr);
}

/// {"key": value, ...} built in order.
class JsonObject {
 public:
  JsonObject& string(const char* key, std::string_view value) {
    this->key(key);
    out_ += json_quote(value);
    return *this;
  }
  JsonObject& boolean(const char* key, bool value) {
    this->key(key);
    out_ += value ? "true" : "false";
    return *this;
  }
  JsonObject& number(const char* key, double value) {
    this->key(key);
    append_number(out_, value);
    return *this;
  }
  JsonObject& integer(const char* key, std::int64_t value) {
    this->key(key);
    append_integer(out_, value);
    return *this;
  }
  JsonObject& unsigned_integer(const char* key, std::uint64_t value) {
    this->key(key);
    append_integer(out_, value);
    return *this;
  }
  JsonObject& null(const char* key) {
    this->key(key);
    out_ += "null";
    return *this;
  }
  std::string str() const { return out_ + "}"; }

 private:
  void key(const char* k) {
    out_ += out_.size() == 1 ? "\"" : ", \"";
    out_ += k;
    out_ += "\": ";
  }
  std::string out_ = "{";
};

std::string error_json(const std::string& message) {
  return JsonObject().string("error", message).str();
}

std::int64_t raw_ns() {
  timespec ts{};
  (void)::clock_gettime(CLOCK_MONOTONIC_RAW, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The status TimeClient reports for the same snapshot at the same instant (holdover
/// included); `local_now` is the daemon's local clock now.
std::string_view sync_status_name(const MappingSnapshot& s, sync::ClientTime local_now) {
  return to_string(effective_status(s, local_now.ns(), raw_ns()));
}

/// Seconds from ns, null when unbounded.
double bound_seconds(double ns) { return ns * 1e-9; }

// ---- requests -----------------------------------------------------------------------

std::string quoted_excerpt(std::string_view text) {
  if (text.size() <= kEchoBytes) return "'" + std::string(text) + "'";
  return "'" + std::string(text.substr(0, kEchoBytes)) + "...'";
}

}  // namespace

std::string json_quote(std::string_view text) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(text.size() + 2);
  out += '"';
  std::size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x80) {
      const std::size_t n = utf8_sequence(text.substr(i));
      if (n == 0) {
        out += "\\ufffd";
        ++i;
      } else {
        out.append(text.data() + i, n);
        i += n;
      }
      continue;
    }
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      default:
        if (c < 0x20 || c == 0x7F) {
          out += "\\u00";
          out += kHex[c >> 4];
          out += kHex[c & 0xF];
        } else {
          out += static_cast<char>(c);
        }
    }
    ++i;
  }
  out += '"';
  return out;
}

std::string query_status_json(const MappingSnapshot& s, sync::ClientTime local_now) {
  JsonObject j;
  j.string("status", sync_status_name(s, local_now)).boolean("valid", s.valid);
  if (s.valid) {
    const sync::ServerTime at_update =
        s.model.to_server(sync::ClientTime::from_ns(s.updated_local_ns));
    j.number("skew", s.model.skew)
        .number("offset_s", s.model.offset_seconds_at(at_update))
        .integer("offset_ns", s.model.offset_at(at_update).count())
        .number("error_bound_s", bound_seconds(s.bound.at(at_update)));
  } else {
    j.null("skew").null("offset_s").null("offset_ns").null("error_bound_s");
  }
  j.unsigned_integer("exchanges", s.exchanges)
      .unsigned_integer("upsets", s.upsets)
      .integer("local_now_ns", local_now.ns());
  if (s.valid) {
    const sync::ServerTime server_now = s.model.to_server(local_now);
    j.integer("server_now_ns", server_now.ns())
        .number("error_bound_now_s", bound_seconds(s.bound.at(server_now)));
  } else {
    j.null("server_now_ns").null("error_bound_now_s");
  }
  j.integer("updated_local_ns", s.updated_local_ns).unsigned_integer("generation", s.generation);
  return j.str();
}

std::string query_to_server_json(const MappingSnapshot& s, sync::ClientTime local,
                                 sync::ClientTime local_now) {
  JsonObject j;
  j.integer("local_ns", local.ns());
  if (s.valid) {
    const sync::ServerTime server = s.model.to_server(local);
    j.integer("server_ns", server.ns()).number("error_bound_s", bound_seconds(s.bound.at(server)));
  } else {
    j.null("server_ns").null("error_bound_s");
  }
  j.string("status", sync_status_name(s, local_now)).boolean("valid", s.valid);
  return j.str();
}

std::string query_to_local_json(const MappingSnapshot& s, sync::ServerTime server,
                                sync::ClientTime local_now) {
  JsonObject j;
  if (s.valid) {
    j.integer("local_ns", s.model.to_client(server).ns());
  } else {
    j.null("local_ns");
  }
  j.integer("server_ns", server.ns());
  if (s.valid) {
    j.number("error_bound_s", bound_seconds(s.bound.at(server)));
  } else {
    j.null("error_bound_s");
  }
  j.string("status", sync_status_name(s, local_now)).boolean("valid", s.valid);
  return j.str();
}

std::string query_reply(std::string_view request, const MappingSnapshot& snapshot,
                        sync::ClientTime local_now) {
  if (!request.empty() && request.back() == '\r') request.remove_suffix(1);
  if (request.empty()) return error_json("empty request");
  const auto space = request.find(' ');
  const std::string_view command = request.substr(0, space);
  const std::string_view argument =
      space == std::string_view::npos ? std::string_view() : request.substr(space + 1);
  if (command == "status") {
    if (space != std::string_view::npos) return error_json("status takes no argument");
    return query_status_json(snapshot, local_now);
  }
  if (command == "to_server" || command == "to_local") {
    const std::string usage = std::string(command) + " needs one integer argument, " +
                              (command == "to_server" ? "a local" : "a server") + " time in ns";
    if (space == std::string_view::npos || argument.empty()) return error_json(usage);
    const auto value = common::parse_int(argument);
    if (!value) return error_json(quoted_excerpt(argument) + " is not an int64: " + usage);
    if (command == "to_server") {
      return query_to_server_json(snapshot, sync::ClientTime::from_ns(*value), local_now);
    }
    return query_to_local_json(snapshot, sync::ServerTime::from_ns(*value), local_now);
  }
  return error_json("unknown request " + quoted_excerpt(request) +
                    "; expected status, to_server <local_ns> or to_local <server_ns>");
}

// ---- QueryServer --------------------------------------------------------------------

struct QueryServer::Impl {
  struct Connection {
    std::int64_t deadline_ns = 0;
    std::string in;
    std::string out;
    std::size_t sent = 0;
    bool replying = false;
  };

  std::string path;
  std::function<MappingSnapshot()> snapshot;
  std::function<sync::ClientTime()> local_now;
  int listen_fd = -1;
  int epoll_fd = -1;
  int timer_fd = -1;
  bool bound = false;  // path is our socket file (dev, ino)
  dev_t dev = 0;
  ino_t ino = 0;
  bool listening = true;
  std::int64_t resume_listening_ns = 0;  // after running out of descriptors
  std::unordered_map<int, Connection> connections;

  ~Impl() {
    for (auto& [fd, c] : connections) close_fd(fd);
    close_fd(listen_fd);
    if (bound) {
      struct stat st {};
      if (::lstat(path.c_str(), &st) == 0 && st.st_dev == dev && st.st_ino == ino) {
        (void)::unlink(path.c_str());
      }
    }
    close_fd(timer_fd);
    close_fd(epoll_fd);
  }

  [[noreturn]] void fail(const std::string& what, int err) const {
    throw std::runtime_error("QueryServer: '" + path + "': " + what +
                             (err != 0 ? ": " + os_error(err) : std::string()));
  }

  void watch(int fd, std::uint32_t events, int op) {
    epoll_event ev{};
    ev.events = events;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll_fd, op, fd, &ev) != 0) fail("epoll_ctl", errno);
  }

  void bind_socket() {
    sockaddr_un addr{};
    if (!make_address(path, &addr)) {
      throw std::invalid_argument("QueryServer: socket path must be non-empty and shorter than " +
                                  std::to_string(sizeof addr.sun_path) + " bytes: '" + path + "'");
    }
    listen_fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd < 0) fail("socket", errno);
    const auto* sa = reinterpret_cast<const sockaddr*>(&addr);
    if (::bind(listen_fd, sa, sizeof addr) != 0) {
      if (errno != EADDRINUSE) fail("bind", errno);
      // Something is there. Reuse it only if it is a socket nobody listens on.
      struct stat st {};
      if (::lstat(path.c_str(), &st) != 0) fail("bind", EADDRINUSE);
      if (!S_ISSOCK(st.st_mode)) fail("exists and is not a socket (left untouched)", 0);
      const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
      if (probe < 0) fail("socket", errno);
      const int rc = ::connect(probe, sa, sizeof addr);
      const int err = rc == 0 ? 0 : errno;
      close_fd(probe);
      if (rc == 0 || err == EAGAIN || err == EINPROGRESS) {
        fail("another server is listening on it", 0);
      }
      if (err != ECONNREFUSED) fail("cannot tell whether the existing socket is live", err);
      if (::unlink(path.c_str()) != 0 && errno != ENOENT) fail("cannot remove stale socket", errno);
      if (::bind(listen_fd, sa, sizeof addr) != 0) fail("bind", errno);
    }
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0) fail("stat after bind", errno);
    bound = true;
    dev = st.st_dev;
    ino = st.st_ino;
    if (::listen(listen_fd, 64) != 0) fail("listen", errno);
  }

  void close_connection(int fd) {
    (void)::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, fd, nullptr);
    close_fd(fd);
    connections.erase(fd);
  }

  /// Sends what is left of the reply; closes the connection when done or on error.
  void send_reply(int fd, Connection& c) {
    while (c.sent < c.out.size()) {
      const ssize_t n =
          ::send(fd, c.out.data() + c.sent, c.out.size() - c.sent, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        c.sent += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        epoll_event ev{};
        ev.events = EPOLLOUT;
        ev.data.fd = fd;
        if (::epoll_ctl(epoll_fd, EPOLL_CTL_MOD, fd, &ev) != 0) close_connection(fd);
        return;
      }
      break;  // the client went away
    }
    close_connection(fd);
  }

  void reply(int fd, Connection& c, std::string_view line) {
    c.replying = true;
    c.out = query_reply(line, snapshot(), local_now());
    c.out += '\n';
    send_reply(fd, c);
  }

  void reply_error(int fd, Connection& c, const std::string& message) {
    c.replying = true;
    c.out = error_json(message) + "\n";
    send_reply(fd, c);
  }

  /// Reads what the client has sent; replies once a line is complete.
  void service(int fd) {
    auto it = connections.find(fd);
    if (it == connections.end()) return;
    Connection& c = it->second;
    if (c.replying) {
      send_reply(fd, c);
      return;
    }
    char buffer[512];
    for (;;) {
      const ssize_t n = ::recv(fd, buffer, sizeof buffer, MSG_DONTWAIT);
      if (n > 0) {
        c.in.append(buffer, static_cast<std::size_t>(n));
        const auto newline = c.in.find('\n');
        if (newline != std::string::npos && newline <= kMaxRequestBytes) {
          reply(fd, c, std::string_view(c.in).substr(0, newline));
          return;
        }
        if (c.in.size() > kMaxRequestBytes) {
          reply_error(fd, c, "request longer than " + std::to_string(kMaxRequestBytes) + " bytes");
          return;
        }
        continue;
      }
      if (n == 0) {  // the client shut down its side: a last line without "\n" is fine
        if (c.in.empty()) {
          close_connection(fd);
        } else {
          reply(fd, c, c.in);
        }
        return;
      }
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) close_connection(fd);
      return;
    }
  }

  void set_listening(bool on) {
    if (on == listening) return;
    listening = on;
    watch(listen_fd, on ? static_cast<std::uint32_t>(EPOLLIN) : 0u, EPOLL_CTL_MOD);
  }

  void accept_pending(std::int64_t now) {
    while (connections.size() < kMaxConnections) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        const int err = errno;
        if (err == EINTR || err == ECONNABORTED || err == EPROTO) continue;
        if (err == EMFILE || err == ENFILE || err == ENOBUFS || err == ENOMEM) {
          // Out of resources: stop polling the listener for a moment instead of spinning.
          set_listening(false);
          resume_listening_ns = now + kClientBudgetNs;
        }
        return;
      }
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.fd = fd;
      if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev) != 0) {
        close_fd(fd);
        continue;
      }
      Connection& c = connections[fd];
      c.deadline_ns = now + kClientBudgetNs;
      c.in.reserve(64);
      service(fd);  // the request is often there already
    }
    set_listening(false);  // full: the rest wait in the backlog
  }

  void arm_timer() {
    std::int64_t next = std::numeric_limits<std::int64_t>::max();
    for (const auto& [fd, c] : connections) next = std::min(next, c.deadline_ns);
    if (!listening && resume_listening_ns != 0) next = std::min(next, resume_listening_ns);
    itimerspec spec{};
    if (next != std::numeric_limits<std::int64_t>::max()) {
      next = std::max<std::int64_t>(next, 1);
      spec.it_value.tv_sec = static_cast<time_t>(next / 1'000'000'000);
      spec.it_value.tv_nsec = static_cast<long>(next % 1'000'000'000);
    }
    (void)::timerfd_settime(timer_fd, TFD_TIMER_ABSTIME, &spec, nullptr);
  }

  void handle() {
    epoll_event events[kMaxConnections + 2];
    const int n = ::epoll_wait(epoll_fd, events, static_cast<int>(std::size(events)), 0);
    std::int64_t now = mono_ns();
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == timer_fd) {
        std::uint64_t expirations = 0;
        (void)!::read(timer_fd, &expirations, sizeof expirations);
      } else if (fd == listen_fd) {
        accept_pending(now);
      } else {
        service(fd);
      }
    }
    now = mono_ns();
    int expired[kMaxConnections];
    std::size_t n_expired = 0;
    for (const auto& [fd, c] : connections) {
      if (c.deadline_ns <= now && n_expired < kMaxConnections) expired[n_expired++] = fd;
    }
    for (std::size_t i = 0; i < n_expired; ++i) close_connection(expired[i]);
    if (!listening && connections.size() < kMaxConnections &&
        (resume_listening_ns == 0 || resume_listening_ns <= now)) {
      resume_listening_ns = 0;
      set_listening(true);
    }
    arm_timer();
  }
};

QueryServer::QueryServer(std::string path, std::function<MappingSnapshot()> snapshot,
                         std::function<sync::ClientTime()> local_now)
    : impl_(std::make_unique<Impl>()) {
  if (!snapshot || !local_now) {
    throw std::invalid_argument("QueryServer: snapshot and local_now must be callable");
  }
  impl_->snapshot = std::move(snapshot);
  impl_->local_now = std::move(local_now);
  impl_->path = std::move(path);
  impl_->bind_socket();
  impl_->epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (impl_->epoll_fd < 0) impl_->fail("epoll_create1", errno);
  impl_->timer_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (impl_->timer_fd < 0) impl_->fail("timerfd_create", errno);
  impl_->watch(impl_->listen_fd, EPOLLIN, EPOLL_CTL_ADD);
  impl_->watch(impl_->timer_fd, EPOLLIN, EPOLL_CTL_ADD);
}

QueryServer::~QueryServer() = default;

int QueryServer::fd() const { return impl_->epoll_fd; }
void QueryServer::handle() { impl_->handle(); }
const std::string& QueryServer::path() const { return impl_->path; }
std::size_t QueryServer::open_connections() const { return impl_->connections.size(); }

// ---- client -------------------------------------------------------------------------

std::optional<std::string> query_socket(const std::string& path, std::string_view request,
                                        int timeout_ms, std::string* error) {
  if (timeout_ms < 0) throw std::invalid_argument("query_socket: timeout_ms must be >= 0");
  auto fail = [&](const std::string& why, int err) -> std::optional<std::string> {
    if (error != nullptr) {
      *error = "query socket '" + path + "': " + why + (err != 0 ? ": " + os_error(err) : "");
    }
    return std::nullopt;
  };
  std::string line(request);
  if (line.empty() || line.back() != '\n') line += '\n';
  if (line.find('\n') != line.size() - 1) return fail("the request must be a single line", 0);

  sockaddr_un addr{};
  if (!make_address(path, &addr)) {
    return fail("the path must be non-empty and shorter than " +
                    std::to_string(sizeof addr.sun_path) + " bytes",
                0);
  }
  const std::int64_t deadline = mono_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail("socket", errno);
  struct Closer {
    int fd;
    ~Closer() { close_fd(fd); }
  } closer{fd};

  /// Waits for `events` until the deadline; 1 ready, 0 timed out, -1 error (errno set).
  auto wait_for = [&](short events) {
    for (;;) {
      const std::int64_t left = deadline - mono_ns();
      if (left <= 0) return 0;
      pollfd p{fd, events, 0};
      const int rc = ::poll(&p, 1, static_cast<int>((left + 999'999) / 1'000'000));
      if (rc < 0 && errno == EINTR) continue;
      return rc < 0 ? -1 : (rc == 0 ? 0 : 1);
    }
  };

  const auto* sa = reinterpret_cast<const sockaddr*>(&addr);
  for (;;) {
    if (::connect(fd, sa, sizeof addr) == 0) break;
    const int err = errno;
    if (err == EINTR) continue;
    if (err == EAGAIN) {  // the listen backlog is full: try again shortly
      if (mono_ns() >= deadline) return fail("timed out connecting (backlog full)", 0);
      timespec pause{0, 1'000'000};
      (void)::nanosleep(&pause, nullptr);
      continue;
    }
    if (err == EINPROGRESS) {
      const int rc = wait_for(POLLOUT);
      if (rc <= 0) return fail(rc == 0 ? "timed out connecting" : "poll", rc == 0 ? 0 : errno);
      int so_error = 0;
      socklen_t len = sizeof so_error;
      (void)::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so_error, &len);
      if (so_error != 0) return fail("connect", so_error);
      break;
    }
    return fail("connect", err);
  }

  std::size_t sent = 0;
  while (sent < line.size()) {
    const ssize_t n = ::send(fd, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const int rc = wait_for(POLLOUT);
      if (rc <= 0) return fail(rc == 0 ? "timed out sending" : "poll", rc == 0 ? 0 : errno);
      continue;
    }
    return fail("send", errno);
  }

  std::string reply;
  char buffer[1024];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n > 0) {
      reply.append(buffer, static_cast<std::size_t>(n));
      const auto newline = reply.find('\n');
      if (newline != std::string::npos) {
        reply.resize(newline);
        return reply;
      }
      if (reply.size() > kMaxReplyBytes) return fail("reply too long", 0);
      continue;
    }
    if (n == 0) return fail("connection closed before a complete reply", 0);
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      const int rc = wait_for(POLLIN);
      if (rc <= 0)
        return fail(rc == 0 ? "timed out waiting for the reply" : "poll", rc == 0 ? 0 : errno);
      continue;
    }
    return fail("recv", errno);
  }
}

}  // namespace chronoscan::net
