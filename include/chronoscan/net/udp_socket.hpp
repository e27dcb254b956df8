// A thin RAII wrapper around a Linux UDP socket, with kernel receive timestamps.
//
// Errors: failures of the operating system are thrown as std::runtime_error naming the
// operation, the address and strerror ("bind 127.0.0.1:123: Address already in use").
// The conditions a network program has to expect in normal operation are not errors:
// receive() returns nullopt when nothing is waiting, send_to() returns false when the
// datagram could not be queued (full buffer, ICMP port unreachable) so the caller can
// count it.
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

  /// Sends one datagram to `to`. Returns false if it was not sent because of EAGAIN /
  /// EWOULDBLOCK, ENOBUFS or ECONNREFUSED (for the caller to count); throws
  /// std::runtime_error for any other error, std::invalid_argument for an empty `to`.
  bool send_to(const std::uint8_t* data, std::size_t size, const Endpoint& to);

  /// Asks for a receive buffer of `bytes` (SO_RCVBUF). Best effort: the kernel caps it
  /// at net.core.rmem_max and failures are ignored.
  void set_receive_buffer(int bytes);

 private:
  UdpSocket(int fd, int family) : fd_(fd), family_(family) {}
  void close_fd() noexcept;

  int fd_ = -1;
  int family_ = 0;
};

/// Waits until at least one of `fds` is readable (or has a pending error) or `timeout_ns`
/// nanoseconds pass (< 0: no timeout; 0: just look). Returns the indices (into `fds`) of
/// the ready descriptors, in increasing order; empty on timeout and when interrupted by a
/// signal (EINTR), so callers can check their stop flag. Negative fds are ignored. Uses
/// ppoll, so the timeout has nanosecond resolution (the wake-up is subject to the
/// thread's timer slack, 50 us by default; see prctl(PR_SET_TIMERSLACK)). Throws
/// std::runtime_error on other failures, including a descriptor that is not open.
std::vector<std::size_t> wait_readable(const std::vector<int>& fds, std::int64_t timeout_ns);

}  // namespace chronoscan::net
