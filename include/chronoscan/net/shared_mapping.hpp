// The client daemon's current clock mapping, published in shared memory so that any
// number of local processes can convert timestamps without talking to the daemon.
//
// The object is a POSIX shared-memory object (a name like "/chronoscan-sync", which
// Linux keeps in /dev/shm) or, for any other string, a plain file path (tests use a temp
// directory; a file on tmpfs behaves exactly like a shared-memory object). Layout, every
// field a native-endian 64-bit word accessed atomically:
//
//   byte 0   magic "CHRONOMP" (kMappingMagic)
//        8   layout version (kMappingLayoutVersion)
//       16   header size in bytes (64)
//       24   payload size in bytes (8 * the number of payload words)
//       32   closed: 1 once the writer has shut down (readers then report nothing)
//       40   writer pid (informational)
//       48   sequence: the seqlock; odd while a write is in progress
//       56   reserved (0)
//       64   payload words (the order is defined in shared_mapping.cpp)
//
// One writer at a time: the publisher holds an exclusive flock(2) on the object for its
// lifetime. Readers take no lock and never delay the writer; a reader that overlaps a
// write retries (seqlock).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/sync/clock_model.hpp"
#include "chronoscan/sync/estimator.hpp"

namespace chronoscan::net {

inline constexpr std::uint64_t kMappingMagic = 0x504d4f4e4f524843ull;  // "CHRONOMP" in LE
inline constexpr std::uint64_t kMappingLayoutVersion = 1;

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
};

/// Writer side (the daemon). Not copyable or movable; publish() must not be called from
/// two threads at once.
class MappingPublisher {
 public:
  /// Creates the object (mode 0644 regardless of the umask) or takes over an existing one
  /// that holds a chronoscan mapping and that no live publisher holds: a compatible one is
  /// reused in place, so readers still attached to it (after a daemon crash) see the new
  /// publisher's data; one of another layout version, or one left empty by a crash during
  /// creation, is unlinked and created afresh. The constructor publishes an invalid
  /// snapshot (valid = false) so that nothing stale is visible.
  ///
  /// Throws std::invalid_argument for an empty name or "/"; std::runtime_error naming the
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
  /// the object's counter. Wait-free, never allocates, never throws.
  void publish(const MappingSnapshot& snapshot) noexcept;

  const std::string& name() const { return name_; }
  /// The generation of the last snapshot written.
  std::uint64_t generation() const { return generation_; }
  /// Whether this publisher created the object (rather than taking over a stale one).
  bool created() const { return created_; }

 private:
  std::string name_;
  bool shm_ = false;
  bool created_ = false;
  int fd_ = -1;
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::uint64_t generation_ = 0;
};

/// Reader side (applications). Maps the object read-only. Movable; read() may be called
/// from any number of threads at once.
class MappingReader {
 public:
  /// Attaches to the object. On failure (missing, not readable, too small, wrong magic,
  /// layout version or size) returns nullopt and, if `error` is not null, a message
  /// naming the object. Never throws.
  static std::optional<MappingReader> open(const std::string& name_or_path, std::string* error);

  ~MappingReader();
  MappingReader(MappingReader&& other) noexcept;
  MappingReader& operator=(MappingReader&& other) noexcept;
  MappingReader(const MappingReader&) = delete;
  MappingReader& operator=(const MappingReader&) = delete;

  /// A consistent copy of the latest snapshot. Returns nullopt if the writer has closed
  /// the object, if no consistent copy was obtained within a bounded number of retries
  /// (a write stalled midway, e.g. a writer descheduled or crashed), or if the copy does
  /// not decode to a sane snapshot. Never blocks for long, never throws.
  std::optional<MappingSnapshot> read() const;

  /// Whether the writer has marked the object closed.
  bool closed() const;
  const std::string& name() const { return name_; }

 private:
  MappingReader(std::string name, const void* map, std::size_t size)
      : name_(std::move(name)), map_(map), size_(size) {}

  std::string name_;
  const void* map_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace chronoscan::net
