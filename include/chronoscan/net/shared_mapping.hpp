// The client daemon's current clock mapping, published in a small file (one page, on tmpfs
// under /run) that any number of local processes map read-only to convert timestamps
// without talking to the daemon.
//
// Where it lives, and whom a reader trusts. The daemon's default is
// /run/chronoscan/sync.mapping (kDefaultMappingName in time_client.hpp); under systemd use
// RuntimeDirectory=chronoscan so that /run/chronoscan exists, is owned by the daemon's user
// and is mode 0755. POSIX shared-memory names ("/name", which Linux keeps in the
// world-writable /dev/shm) are refused: any local user could create the name first and so
// either stop the daemon from starting or feed false time to every reader.
//
//  - The publisher creates the parent directory (mode 0755) if it is missing, and refuses
//    (std::runtime_error) a parent that is not owned by its euid or root, or that is
//    writable by group or others (sticky or not: in /tmp anyone can pre-create the name).
//  - A reader (MappingReader::open, hence every TimeClient (re)attach) opens the file with
//    O_NOFOLLOW and trusts it only if it is a regular file with one link (st_nlink == 1),
//    owned by a trusted uid and not writable by group or others, and every directory from
//    its parent up to "/" (after realpath, so /var/run -> /run is fine) is owned by a
//    trusted uid and not writable by group or others, unless it is sticky and owned by root
//    (like /tmp: others cannot replace what a trusted uid put there). Trusted uids are root,
//    the reader's euid and MappingReaderOptions::trusted_uids (the daemon's user, when it
//    runs as one: `chronoscan sync query --trust-uid UID`).
//
// Layout (version 2), every field a native-endian 64-bit word accessed atomically:
//
//   byte 0   magic "CHRONOMP" (kMappingMagic)
//        8   layout version (kMappingLayoutVersion)
//       16   header size in bytes (64)
//       24   payload size in bytes (8 * the number of payload words)
//       32   closed: 1 once the writer has shut down (readers then report nothing)
//       40   writer pid (informational)
//       48   sequence: the seqlock; odd while a write is in progress
//       56   heartbeat: CLOCK_MONOTONIC_RAW (ns) when the writer last showed it is alive
//            (publish() and heartbeat(); outside the seqlock, one release store)
//       64   payload words (the order is defined in shared_mapping.cpp)
//
// One writer at a time: the publisher holds an exclusive flock(2) on the object for its
// lifetime. Readers take no lock and never delay the writer; a reader that overlaps a
// write retries (seqlock). A writer that died mid-write leaves the sequence odd; a reader
// then gives up after a bounded number of retries once, and answers nullopt at once (no
// retry) while the sequence stays at that odd value.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"

namespace chronoscan::net {

inline constexpr std::uint64_t kMappingMagic = 0x504d4f4e4f524843ull;  // "CHRONOMP" in LE
inline constexpr std::uint64_t kMappingLayoutVersion = 2;

/// A snapshot of the daemon's estimate, as applications read it.
struct MappingSnapshot {
  bool valid = false;      ///< a model exists
  sync::ClockModel model;  ///< local (client) <-> server mapping
  sync::ErrorBound bound;  ///< confidence bound on it
  sync::SyncStatus status = sync::SyncStatus::kUnsynchronised;
  std::uint64_t exchanges = 0;        ///< exchanges used since start
  std::uint64_t upsets = 0;           ///< resets + skew changes + small resets detected
  std::int64_t updated_local_ns = 0;  ///< local time of the last update
  ClockEmulation local_clock;    ///< how the daemon's local clock relates to CLOCK_MONOTONIC_RAW
  std::uint64_t generation = 0;  ///< increments on every publish
  /// Readers report kHoldover once the local clock is this far past updated_local_ns (no
  /// exchange used for that long); set by the daemon from its polling rate and timeout.
  std::int64_t holdover_after_ns = 0;
  /// CLOCK_MONOTONIC_RAW when the writer last showed it is alive (publish() or
  /// heartbeat()); filled in by the reader, ignored by publish(). 0 = not known (a
  /// snapshot taken inside the daemon, e.g. for its query socket: the writer is alive).
  std::int64_t heartbeat_raw_ns = 0;
};

/// A writer that has not shown it is alive for this long is dead (killed, hung).
inline constexpr std::int64_t kWriterTimeoutNs = 2'000'000'000;

/// The status an application should see at local time `local_now_ns` (the daemon's local
/// clock) and CLOCK_MONOTONIC_RAW `raw_now_ns`: kHoldover when the snapshot is valid but
/// no exchange has been used for holdover_after_ns, or the writer's heartbeat is older
/// than kWriterTimeoutNs (not tested when heartbeat_raw_ns is 0); otherwise the published
/// status (kUnsynchronised when not valid). A pure function of its arguments. (The bound
/// needs no such adjustment: ErrorBound::wander grows it beyond the last exchange.)
sync::SyncStatus effective_status(const MappingSnapshot& s, std::int64_t local_now_ns,
                                  std::int64_t raw_now_ns);

/// Writer side (the daemon). Not copyable or movable; publish() must not be called from
/// two threads at once.
class MappingPublisher {
 public:
  /// `path` is a file path (see the file comment for the trust rule); its parent directory
  /// is created (mode 0755) if missing, and must be owned by this process's euid or root
  /// and not be writable by group or others.
  ///
  /// Creates the object (mode 0644 regardless of the umask) or takes over an existing one
  /// that holds a chronoscan mapping and that no live publisher holds: a compatible one is
  /// reused in place, so readers still attached to it (after a daemon crash) see the new
  /// publisher's data; one of another layout version, or one left empty by a crash during
  /// creation, is unlinked and created afresh. The constructor publishes an invalid
  /// snapshot (valid = false) so that nothing stale is visible.
  ///
  /// Throws std::invalid_argument for an empty path, "/" or a POSIX shared-memory name
  /// ("/name"); std::runtime_error naming the directory and why for an unsafe parent
  /// directory; std::runtime_error naming the
  /// object and the OS error if it cannot be created or mapped, or if the object exists
  /// and is held by a live publisher, is owned by another user, or is not a chronoscan
  /// mapping (it is then left untouched).
  explicit MappingPublisher(const std::string& name_or_path);
  /// Marks the object closed (readers report nothing from then on), and unlinks it if
  /// this publisher created it and the name still refers to it.
  ~MappingPublisher();

  MappingPublisher(const MappingPublisher&) = delete;
  MappingPublisher& operator=(const MappingPublisher&) = delete;

  /// Publishes `snapshot`; its `generation` is ignored and replaced by the next value of
  /// the object's counter. Wait-free, never allocates, never throws. Also a heartbeat.
  void publish(const MappingSnapshot& snapshot) noexcept;
  /// Shows readers that the writer is alive without changing the snapshot (one atomic
  /// store of CLOCK_MONOTONIC_RAW). The daemon calls it at least every 250 ms. Wait-free;
  /// may be called from another thread than publish().
  void heartbeat() noexcept;

  const std::string& name() const { return name_; }
  /// The generation of the last snapshot written.
  std::uint64_t generation() const { return generation_; }
  /// Whether this publisher created the object (rather than taking over a stale one).
  bool created() const { return created_; }

 private:
  std::string name_;
  bool created_ = false;
  int fd_ = -1;
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::uint64_t generation_ = 0;
};

/// Whom a reader trusts, beyond root and its own euid (see the file comment).
struct MappingReaderOptions {
  std::vector<uid_t> trusted_uids;  ///< e.g. the daemon's user when it is not root
};

/// Reader side (applications). Maps the object read-only. Movable; read() may be called
/// from any number of threads at once.
class MappingReader {
 public:
  /// Attaches to the object after checking that it can be trusted (the file comment's
  /// rule). On failure (missing, not trusted, not readable, too small, wrong magic, layout
  /// version or size) returns nullopt and, if `error` is not null, a message naming the
  /// object and the reason. Never throws.
  static std::optional<MappingReader> open(const std::string& path, std::string* error,
                                           const MappingReaderOptions& options = {});

  ~MappingReader();
  MappingReader(MappingReader&& other) noexcept;
  MappingReader& operator=(MappingReader&& other) noexcept;
  MappingReader(const MappingReader&) = delete;
  MappingReader& operator=(const MappingReader&) = delete;

  /// A consistent copy of the latest snapshot. Returns nullopt if the writer has closed
  /// the object, if no consistent copy was obtained within a bounded number of retries
  /// (a write stalled midway, e.g. a writer descheduled or crashed), or if the copy does
  /// not decode to a sane snapshot. Never blocks for long, never throws. After a failed
  /// attempt that ended on an odd sequence (a writer that died mid-write), reads return
  /// nullopt at once, without retrying, until the sequence changes.
  std::optional<MappingSnapshot> read() const;
  /// Seqlock retries (spins and yields) since open, over all threads: for tests and
  /// statistics.
  std::uint64_t retries() const { return retries_.load(std::memory_order_relaxed); }

  /// Whether the writer has marked the object closed.
  bool closed() const;
  const std::string& name() const { return name_; }

 private:
  MappingReader(std::string name, const void* map, std::size_t size)
      : name_(std::move(name)), map_(map), size_(size) {}

  std::string name_;
  const void* map_ = nullptr;
  std::size_t size_ = 0;
  /// The odd sequence value a previous read gave up on (0 = none: 0 is even).
  mutable std::atomic<std::uint64_t> stuck_sequence_{0};
  mutable std::atomic<std::uint64_t> retries_{0};
};

}  // namespace chronoscan::net
