#include "chronoscan/net/udp_socket.hpp"

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

#include "chronoscan/common/os_error.hpp"

namespace chronoscan::net {

namespace {

using common::os_error;

[[noreturn]] void throw_os_error(const std::string& what, int err) {
  throw std::runtime_error(what + ": " + os_error(err));
}

const char* family_name(int family) {
  return family == AF_INET ? "AF_INET" : family == AF_INET6 ? "AF_INET6" : "unknown family";
}

int open_socket(int family, const std::string& purpose) {
  if (family != AF_INET && family != AF_INET6) {
    throw std::invalid_argument("UdpSocket: " + purpose + ": not an IPv4 or IPv6 endpoint");
  }
  const int fd = ::socket(family, SOCK_DGRAM | SOCK_CLOEXEC, IPPROTO_UDP);
  if (fd < 0) {
    throw_os_error(
        std::string("socket(") + family_name(family) + ")" + (purpose.empty() ? "" : " " + purpose),
        errno);
  }
  return fd;
}

/// An asynchronous error that a previous send left on the socket (ICMP unreachable and
/// the like): reported once by the next receive call, and not a reason to stop.
bool is_async_network_error(int err) {
  switch (err) {
    case ECONNREFUSED:
    case EHOSTUNREACH:
    case ENETUNREACH:
    case EHOSTDOWN:
    case ENETDOWN:
    case EPROTO:
    case EMSGSIZE:
      return true;
    default:
      return false;
  }
}

bool is_unspecified(const Endpoint& e) {
  if (e.family() != AF_INET6) return false;
  const auto& sin6 = *reinterpret_cast<const sockaddr_in6*>(&e.addr);
  return IN6_IS_ADDR_UNSPECIFIED(&sin6.sin6_addr);
}

}  // namespace

UdpSocket::~UdpSocket() { close_fd(); }

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_), family_(other.family_) {
  other.fd_ = -1;
  other.family_ = 0;
}

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    close_fd();
    fd_ = other.fd_;
    family_ = other.family_;
    other.fd_ = -1;
    other.family_ = 0;
  }
  return *this;
}

void UdpSocket::close_fd() noexcept {
  if (fd_ >= 0) {
    // close(2) must not be retried on EINTR on Linux: the descriptor is gone either way.
    (void)::close(fd_);
    fd_ = -1;
  }
}

UdpSocket UdpSocket::bind(const Endpoint& local) {
  const std::string where = local.to_string();
  UdpSocket s(open_socket(local.family(), "for " + where), local.family());
  if (is_unspecified(local)) {
    const int off = 0;
    if (::setsockopt(s.fd_, IPPROTO_IPV6, IPV6_V6ONLY, &off, sizeof off) != 0) {
      throw_os_error("setsockopt(IPV6_V6ONLY) for " + where, errno);
    }
  }
  if (::bind(s.fd_, local.sockaddr_ptr(), local.len) != 0) throw_os_error("bind " + where, errno);
  return s;
}

UdpSocket UdpSocket::unbound(int family) { return UdpSocket(open_socket(family, ""), family); }

void UdpSocket::bind_any() {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::bind_any: no socket");
  Endpoint any;
  if (family_ == AF_INET) {
    sockaddr_in sin{};
    sin.sin_family = AF_INET;
    sin.sin_addr.s_addr = htonl(INADDR_ANY);
    any = Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&sin), sizeof sin);
  } else {
    sockaddr_in6 sin6{};
    sin6.sin6_family = AF_INET6;
    sin6.sin6_addr = in6addr_any;
    any = Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&sin6), sizeof sin6);
    const int off = 0;
    if (::setsockopt(fd_, IPPROTO_IPV6, IPV6_V6ONLY, &off, sizeof off) != 0) {
      throw_os_error("setsockopt(IPV6_V6ONLY) for " + any.to_string(), errno);
    }
  }
  if (::bind(fd_, any.sockaddr_ptr(), any.len) != 0) {
    throw_os_error("bind " + any.to_string(), errno);
  }
}

Endpoint UdpSocket::local_endpoint() const {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::local_endpoint: no socket");
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&ss), &len) != 0) {
    throw_os_error("getsockname", errno);
  }
  return Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&ss), len);
}

bool UdpSocket::enable_kernel_timestamps() {
  if (fd_ < 0) return false;
  const int on = 1;
  return ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) == 0;
}

void UdpSocket::set_nonblocking(bool on) {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::set_nonblocking: no socket");
  const int flags = ::fcntl(fd_, F_GETFL);
  if (flags < 0) throw_os_error("fcntl(F_GETFL)", errno);
  const int wanted = on ? (flags | O_NONBLOCK) : (flags & ~O_NONBLOCK);
  if (wanted != flags && ::fcntl(fd_, F_SETFL, wanted) != 0) {
    throw_os_error("fcntl(F_SETFL, O_NONBLOCK)", errno);
  }
}

namespace {

// A received message's description: size, truncation, sender, kernel timestamp.
Datagram describe_datagram(msghdr& msg, std::size_t full, std::size_t capacity) {
  Datagram d;
  d.size = full < capacity ? full : capacity;
  d.truncated = (msg.msg_flags & MSG_TRUNC) != 0 || full > capacity;
  d.from = Endpoint::from_sockaddr(static_cast<const sockaddr*>(msg.msg_name), msg.msg_namelen);
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    bool stamp = c->cmsg_type == SCM_TIMESTAMPNS;
#ifdef SO_TIMESTAMPNS_NEW
    // 64-bit time_t layout on every architecture; identical to timespec on 64-bit ones.
    stamp = stamp || c->cmsg_type == SO_TIMESTAMPNS_NEW;
#endif
    if (!stamp) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      d.kernel_realtime_ns = static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
      d.kernel_timestamp = true;
    } else if (c->cmsg_len >= CMSG_LEN(2 * sizeof(std::int64_t))) {
      std::int64_t ts[2] = {};
      std::memcpy(ts, CMSG_DATA(c), sizeof ts);
      d.kernel_realtime_ns = ts[0] * 1000000000LL + ts[1];
      d.kernel_timestamp = true;
    }
  }
  return d;
}

}  // namespace

std::optional<Datagram> UdpSocket::receive(std::uint8_t* buf, std::size_t capacity) {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::receive: no socket");
  sockaddr_storage from{};
  // Room for the timestamp and anything else the kernel might add; excess is flagged
  // with MSG_CTRUNC and ignored.
  alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(timespec)) + 128];
  for (;;) {
    iovec iov{buf, capacity};
    msghdr msg{};
    msg.msg_name = &from;
    msg.msg_namelen = sizeof from;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    // MSG_TRUNC: the return value is the datagram's full length even if it did not fit.
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EWOULDBLOCK) return std::nullopt;
      if (err == EINTR || is_async_network_error(err)) continue;
      Endpoint local;
      sockaddr_storage ss{};
      socklen_t len = sizeof ss;
      if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&ss), &len) == 0) {
        local = Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&ss), len);
      }
      throw_os_error("recvmsg on " + local.to_string(), err);
    }
    return describe_datagram(msg, static_cast<std::size_t>(n), capacity);
  }
}

std::size_t UdpSocket::receive_many(std::uint8_t* bufs, std::size_t capacity, Datagram* out,
                                    std::size_t max) {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::receive_many: no socket");
  max = max < kMaxBatch ? max : kMaxBatch;
  if (max == 0) return 0;
  sockaddr_storage from[kMaxBatch];
  iovec iov[kMaxBatch];
  mmsghdr msgs[kMaxBatch];
  alignas(cmsghdr) unsigned char control[kMaxBatch][CMSG_SPACE(sizeof(timespec)) + 128];
  for (;;) {
    for (std::size_t i = 0; i < max; ++i) {
      iov[i] = {bufs + i * capacity, capacity};
      msgs[i] = {};
      msgs[i].msg_hdr.msg_name = &from[i];
      msgs[i].msg_hdr.msg_namelen = sizeof from[i];
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = control[i];
      msgs[i].msg_hdr.msg_controllen = sizeof control[i];
    }
    // An error after the first datagram ends the batch early; recvmmsg reports it on the
    // next call, handled as in receive().
    const int n =
        ::recvmmsg(fd_, msgs, static_cast<unsigned>(max), MSG_DONTWAIT | MSG_TRUNC, nullptr);
    if (n < 0) {
      const int err = errno;
      if (err == EAGAIN || err == EWOULDBLOCK) return 0;
      if (err == EINTR || is_async_network_error(err)) continue;
      throw_os_error("recvmmsg on " + local_endpoint().to_string(), err);
    }
    for (int i = 0; i < n; ++i)
      out[i] = describe_datagram(msgs[i].msg_hdr, msgs[i].msg_len, capacity);
    return static_cast<std::size_t>(n);
  }
}

bool is_per_datagram_send_error(int err) {
  switch (err) {
    case EAGAIN:
#if EWOULDBLOCK != EAGAIN
    case EWOULDBLOCK:
#endif
    case ENOBUFS:
    case ENOMEM:
    case ECONNREFUSED:  // an earlier ICMP port unreachable, reported on this send
    case EINVAL:        // e.g. destination port 0
    case EACCES:        // broadcast destination without SO_BROADCAST
    case EPERM:         // a netfilter rule
    case ENETUNREACH:
    case EHOSTUNREACH:
    case EHOSTDOWN:
    case ENETDOWN:
    case EADDRNOTAVAIL:  // e.g. a v4-mapped destination the stack cannot route
    case EMSGSIZE:
      return true;
    default:
      return false;
  }
}

bool UdpSocket::send_to(const std::uint8_t* data, std::size_t size, const Endpoint& to,
                        int* error) {
  if (fd_ < 0) throw std::invalid_argument("UdpSocket::send_to: no socket");
  if (to.family() != AF_INET && to.family() != AF_INET6) {
    throw std::invalid_argument("UdpSocket::send_to: empty destination endpoint");
  }
  for (;;) {
    if (::sendto(fd_, data, size, MSG_NOSIGNAL, to.sockaddr_ptr(), to.len) >= 0) {
      if (error) *error = 0;
      return true;
    }
    const int err = errno;
    if (err == EINTR) continue;
    if (is_per_datagram_send_error(err)) {
      if (error) *error = err;
      return false;
    }
    throw_os_error("sendto " + to.to_string() + " (" + std::to_string(size) + " bytes)", err);
  }
}

void UdpSocket::set_receive_buffer(int bytes) {
  if (fd_ < 0) return;
  (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
}

std::vector<std::size_t> wait_readable(const std::vector<int>& fds, std::int64_t timeout_ns) {
  std::vector<pollfd> p(fds.size());
  for (std::size_t i = 0; i < fds.size(); ++i) {
    p[i].fd = fds[i];
    p[i].events = POLLIN;
  }
  timespec ts{};
  timespec* timeout = nullptr;
  if (timeout_ns >= 0) {
    ts.tv_sec = static_cast<time_t>(timeout_ns / 1000000000LL);
    ts.tv_nsec = static_cast<long>(timeout_ns % 1000000000LL);
    timeout = &ts;
  }
  std::vector<std::size_t> ready;
  const int n = ::ppoll(p.data(), p.size(), timeout, nullptr);
  if (n < 0) {
    if (errno == EINTR) return ready;
    throw_os_error("ppoll on " + std::to_string(fds.size()) + " descriptors", errno);
  }
  for (std::size_t i = 0; i < p.size() && n > 0; ++i) {
    if (p[i].revents & POLLNVAL) {
      throw std::runtime_error("wait_readable: descriptor " + std::to_string(fds[i]) +
                               " is not open");
    }
    if (p[i].revents & (POLLIN | POLLERR | POLLHUP)) ready.push_back(i);
  }
  return ready;
}

}  // namespace chronoscan::net
