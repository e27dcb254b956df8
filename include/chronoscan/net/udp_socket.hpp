// A thin RAII wrapper around a Linux UDP socket, with kernel receive timestamps.
//
// Errors: failures of the operating system are thrown as std::runtime_error naming the
// operation, the address and strerror ("bind 127.0.0.1:123: Address already in use").
// The conditions a network program has to expect in normal operation are not errors:
// receive() returns nullopt when nothing is waiting, send_to() returns false (with the
// errno) when one datagram could not be sent — no room in the buffer, or a destination
// the kernel or a firewall refuses (port 0, broadcast, unreachable, ...) — so the caller
// can count it. A server must never be stopped by what one datagram's sender chose.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "chronoscan/net/endpoint.hpp"

namespace chronoscan::net {

/// One received datagram (the payload is in the caller's buffer).
struct Datagram {
  /// Bytes stored in the buffer: the datagram's length, or the capacity if it was longer.
  std::size_t size = 0;
  /// The sender.
  Endpoint from;
  /// CLOCK_REALTIME at which the kernel received the datagram, in ns since the epoch;
  /// only meaningful when kernel_timestamp is true.
  std::int64_t kernel_realtime_ns = 0;
  /// Whether the kernel supplied a receive timestamp (see enable_kernel_timestamps()).
  bool kernel_timestamp = false;
  /// The datagram was longer than the buffer and the rest was discarded (MSG_TRUNC).
  bool truncated = false;
};

/// An owned UDP socket (close-on-exec). Non-copyable; movable (a moved-from socket owns
/// nothing: fd() == -1, and only destruction or assignment is allowed).
///
/// Sockets start in the kernel's default blocking mode. receive() never blocks regardless
/// (it passes MSG_DONTWAIT); set_nonblocking() matters for send_to(), which on a blocking
/// socket waits for room in the send buffer instead of returning false.
class UdpSocket {
 public:
  /// An empty object owning no socket.
  UdpSocket() = default;
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;

  /// A socket bound to `local` (port 0: an ephemeral port, see local_endpoint()).
  /// SO_REUSEADDR is left off, so a second bind to the same address fails. For the IPv6
  /// wildcard [::] IPV6_V6ONLY is turned off, so IPv4 peers are accepted too (they appear
  /// as ::ffff:a.b.c.d).
  static UdpSocket bind(const Endpoint& local);
  /// An unbound socket of `family` (AF_INET or AF_INET6), for clients: the kernel binds
  /// it to an ephemeral port on the first send, or call bind_any().
  static UdpSocket unbound(int family);

  /// Binds an unbound socket to its family's wildcard address and an ephemeral port.
  void bind_any();

  /// The file descriptor (-1 for an empty object), e.g. for wait_readable().
  int fd() const { return fd_; }
  /// Whether this object owns a socket.
  explicit operator bool() const { return fd_ >= 0; }
  /// The socket's address family (AF_INET or AF_INET6).
  int family() const { return family_; }

  /// The bound address (getsockname); port 0 if not bound yet.
  Endpoint local_endpoint() const;

  /// Enables kernel receive timestamps (SO_TIMESTAMPNS, CLOCK_REALTIME): from now on
  /// received datagrams carry Datagram::kernel_realtime_ns. Returns false if unsupported.
  bool enable_kernel_timestamps();

  /// Sets or clears O_NONBLOCK.
  void set_nonblocking(bool on);

  /// Receives one datagram into buf (`capacity` bytes) without blocking; nullopt when
  /// nothing is waiting. A datagram longer than `capacity` is cut to `capacity` bytes and
  /// reported with truncated = true. Interruptions (EINTR) are retried, and an asynchronous
  /// ICMP error queued on the socket (ECONNREFUSED and friends) is consumed and skipped.
  std::optional<Datagram> receive(std::uint8_t* buf, std::size_t capacity);
  /// Receives up to `max` (at most kMaxBatch) waiting datagrams with one recvmmsg call,
  /// without blocking: datagram i is stored at bufs + i * capacity and described by
  /// out[i], with the rules of receive(). Returns how many (0: nothing waiting).
  static constexpr std::size_t kMaxBatch = 64;
  std::size_t receive_many(std::uint8_t* bufs, std::size_t capacity, Datagram* out,
                           std::size_t max);

  /// Sends one datagram to `to`. Returns false, storing the errno in `*error` when
  /// `error` is non-null, if this one datagram was not sent for a reason that belongs to
  /// it (see is_per_datagram_send_error(): no buffer room, or a destination refused —
  /// EINVAL for port 0, EACCES for broadcast, EPERM from a firewall, unreachable, too
  /// big); EINTR is retried. Throws std::runtime_error only for errors of the socket
  /// itself (EBADF, ENOTSOCK, EFAULT, ...) and for a caller's mistake such as an IPv6 `to`
  /// on an IPv4 socket (EAFNOSUPPORT); std::invalid_argument for an empty `to`.
  bool send_to(const std::uint8_t* data, std::size_t size, const Endpoint& to,
               int* error = nullptr);

  /// Asks for a receive buffer of `bytes` (SO_RCVBUF). Best effort: the kernel caps it
  /// at net.core.rmem_max and failures are ignored.
  void set_receive_buffer(int bytes);

 private:
  UdpSocket(int fd, int family) : fd_(fd), family_(family) {}
  void close_fd() noexcept;

  int fd_ = -1;
  int family_ = 0;
};

/// Whether a sendto(2) errno concerns only the one datagram (its size or destination, or
/// momentary lack of buffer space) rather than the socket: EAGAIN/EWOULDBLOCK, ENOBUFS,
/// ENOMEM, ECONNREFUSED, EINVAL, EACCES, EPERM, ENETUNREACH, EHOSTUNREACH, EHOSTDOWN,
/// ENETDOWN, EADDRNOTAVAIL, EMSGSIZE.
bool is_per_datagram_send_error(int err);

/// Waits until at least one of `fds` is readable (or has a pending error) or `timeout_ns`
/// nanoseconds pass (< 0: no timeout; 0: just look). Returns the indices (into `fds`) of
/// the ready descriptors, in increasing order; empty on timeout and when interrupted by a
/// signal (EINTR), so callers can check their stop flag. Negative fds are ignored. Uses
/// ppoll, so the timeout has nanosecond resolution (the wake-up is subject to the
/// thread's timer slack, 50 us by default; see prctl(PR_SET_TIMERSLACK)). Throws
/// std::runtime_error on other failures, including a descriptor that is not open.
std::vector<std::size_t> wait_readable(const std::vector<int>& fds, std::int64_t timeout_ns);

}  // namespace chronoscan::net
