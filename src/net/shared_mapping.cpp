#include "chronoscan/net/shared_mapping.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <new>
#include <stdexcept>
#include <vector>

namespace chronoscan::net {

namespace {

// ---- layout -----------------------------------------------------------------------

using Word = std::atomic<std::uint64_t>;
static_assert(Word::is_always_lock_free, "the seqlock needs lock-free 64-bit atomics");
static_assert(sizeof(Word) == 8, "one payload word is 8 bytes");

// Payload word order (layout version 2: version 1 plus the last two words). Doubles are stored as
// their IEEE-754 bits, signed integers as two's complement, bools as 0/1, enums as their value.
enum PayloadIndex : std::size_t {
  kValid,
  kStatus,
  kExchanges,
  kUpsets,
  kUpdatedLocalNs,
  kGeneration,
  kModelAnchor,
  kModelAnchorOffset,
  kModelAnchorOffsetFrac,
  kModelSkew,
  kBoundAvailable,
  kBoundConfidence,
  kBoundOffsetNs,
  kBoundSlope,
  kBoundFrom,
  kBoundTo,
  kEmuEnabled,
  kEmuSkewPpm,
  kEmuOffsetMs,
  kEmuNSteps,
  kEmuNSkewChanges,
  kEmuStartRawNs,
  kEmuSteps,                                                     // (at_s, ms) x 8
  kEmuSkewChanges = kEmuSteps + 2 * ClockEmulation::kMaxEvents,  // (at_s, ppm) x 8
  kHoldoverAfterNs = kEmuSkewChanges + 2 * ClockEmulation::kMaxEvents,
  kBoundWander,
  kPayloadWords,
};

struct Header {
  Word magic;
  Word version;
  Word header_bytes;
  Word payload_bytes;
  Word closed;
  Word writer_pid;
  Word sequence;
  Word heartbeat;  // CLOCK_MONOTONIC_RAW ns; outside the seqlock
};
static_assert(sizeof(Header) == 64, "the header is documented as 64 bytes");

struct Segment {
  Header header;
  Word words[kPayloadWords];
};
static_assert(sizeof(Segment) == sizeof(Header) + 8 * kPayloadWords, "no padding");

constexpr std::size_t kSegmentBytes = sizeof(Segment);

using Payload = std::array<std::uint64_t, kPayloadWords>;

// ---- encoding ---------------------------------------------------------------------

std::uint64_t bits(double x) {
  std::uint64_t w = 0;
  std::memcpy(&w, &x, sizeof w);
  return w;
}
double from_bits(std::uint64_t w) {
  double x = 0;
  std::memcpy(&x, &w, sizeof x);
  return x;
}
std::uint64_t bits(std::int64_t x) { return static_cast<std::uint64_t>(x); }
std::int64_t signed_from(std::uint64_t w) { return static_cast<std::int64_t>(w); }

void encode(const MappingSnapshot& s, std::uint64_t generation, Payload& p) {
  p[kValid] = s.valid ? 1 : 0;
  p[kStatus] = static_cast<std::uint64_t>(s.status);
  p[kExchanges] = s.exchanges;
  p[kUpsets] = s.upsets;
  p[kUpdatedLocalNs] = bits(s.updated_local_ns);
  p[kGeneration] = generation;
  p[kModelAnchor] = bits(s.model.anchor.ns());
  p[kModelAnchorOffset] = bits(s.model.anchor_offset.count());
  p[kModelAnchorOffsetFrac] = bits(s.model.anchor_offset_frac);
  p[kModelSkew] = bits(s.model.skew);
  p[kBoundAvailable] = s.bound.available ? 1 : 0;
  p[kBoundConfidence] = bits(s.bound.confidence);
  p[kBoundOffsetNs] = bits(s.bound.offset_ns);
  p[kBoundSlope] = bits(s.bound.slope);
  p[kBoundFrom] = bits(s.bound.from.ns());
  p[kBoundTo] = bits(s.bound.to.ns());
  p[kBoundWander] = bits(s.bound.wander);
  p[kHoldoverAfterNs] = bits(s.holdover_after_ns);
  const ClockEmulation& e = s.local_clock;
  p[kEmuEnabled] = e.enabled ? 1 : 0;
  p[kEmuSkewPpm] = bits(e.skew_ppm);
  p[kEmuOffsetMs] = bits(e.offset_ms);
  p[kEmuNSteps] = e.n_steps;
  p[kEmuNSkewChanges] = e.n_skew_changes;
  p[kEmuStartRawNs] = bits(e.start_raw_ns);
  for (std::size_t i = 0; i < ClockEmulation::kMaxEvents; ++i) {
    p[kEmuSteps + 2 * i] = bits(e.steps[i].at_s);
    p[kEmuSteps + 2 * i + 1] = bits(e.steps[i].ms);
    p[kEmuSkewChanges + 2 * i] = bits(e.skew_changes[i].at_s);
    p[kEmuSkewChanges + 2 * i + 1] = bits(e.skew_changes[i].ppm);
  }
}

std::optional<MappingSnapshot> decode(const Payload& p) {
  auto flag = [](std::uint64_t w) { return w <= 1; };
  if (!flag(p[kValid]) || !flag(p[kBoundAvailable]) || !flag(p[kEmuEnabled])) return std::nullopt;
  if (p[kStatus] > static_cast<std::uint64_t>(sync::SyncStatus::kHoldover)) {
    return std::nullopt;
  }
  if (p[kEmuNSteps] > ClockEmulation::kMaxEvents ||
      p[kEmuNSkewChanges] > ClockEmulation::kMaxEvents) {
    return std::nullopt;
  }
  MappingSnapshot s;
  s.valid = p[kValid] == 1;
  s.status = static_cast<sync::SyncStatus>(p[kStatus]);
  s.exchanges = p[kExchanges];
  s.upsets = p[kUpsets];
  s.updated_local_ns = signed_from(p[kUpdatedLocalNs]);
  s.generation = p[kGeneration];
  s.model.anchor = sync::ServerTime::from_ns(signed_from(p[kModelAnchor]));
  s.model.anchor_offset = sync::Duration(signed_from(p[kModelAnchorOffset]));
  s.model.anchor_offset_frac = from_bits(p[kModelAnchorOffsetFrac]);
  s.model.skew = from_bits(p[kModelSkew]);
  s.bound.available = p[kBoundAvailable] == 1;
  s.bound.confidence = from_bits(p[kBoundConfidence]);
  s.bound.offset_ns = from_bits(p[kBoundOffsetNs]);
  s.bound.slope = from_bits(p[kBoundSlope]);
  s.bound.from = sync::ServerTime::from_ns(signed_from(p[kBoundFrom]));
  s.bound.to = sync::ServerTime::from_ns(signed_from(p[kBoundTo]));
  s.bound.wander = from_bits(p[kBoundWander]);
  s.holdover_after_ns = signed_from(p[kHoldoverAfterNs]);
  ClockEmulation& e = s.local_clock;
  e.enabled = p[kEmuEnabled] == 1;
  e.skew_ppm = from_bits(p[kEmuSkewPpm]);
  e.offset_ms = from_bits(p[kEmuOffsetMs]);
  e.n_steps = static_cast<std::size_t>(p[kEmuNSteps]);
  e.n_skew_changes = static_cast<std::size_t>(p[kEmuNSkewChanges]);
  e.start_raw_ns = signed_from(p[kEmuStartRawNs]);
  for (std::size_t i = 0; i < ClockEmulation::kMaxEvents; ++i) {
    e.steps[i].at_s = from_bits(p[kEmuSteps + 2 * i]);
    e.steps[i].ms = from_bits(p[kEmuSteps + 2 * i + 1]);
    e.skew_changes[i].at_s = from_bits(p[kEmuSkewChanges + 2 * i]);
    e.skew_changes[i].ppm = from_bits(p[kEmuSkewChanges + 2 * i + 1]);
  }
  if (!e.validate().empty()) return std::nullopt;
  return s;
}

// ---- the seqlock ------------------------------------------------------------------
//
// Writer:  seq = s + 1 (odd);  every word stored with release;  seq = s + 2 (release).
// Reader:  s1 = seq (acquire), must be even;  every word loaded with acquire;
//          s2 = seq (relaxed);  the copy is consistent iff s1 == s2.
//
// Why this is correct under the C++ memory model, with no standalone fences (which
// ThreadSanitizer does not model): if a reader's word load reads a value stored by a
// write that started after s1 was published, that store is a release store sequenced
// after the write's odd sequence store, and the load is an acquire load sequenced before
// the reader's s2 load, so the odd store happens-before the s2 load and s2 != s1. If s1
// is even and equals s2, every word therefore comes from the write that published s1
// (s1's acquire load synchronises with that write's final release store, so nothing
// older is visible either). On x86 acquire loads and release stores are plain moves.

void seqlock_write(Segment& seg, const Payload& p) noexcept {
  const std::uint64_t s = seg.header.sequence.load(std::memory_order_relaxed);
  seg.header.sequence.store(s + 1, std::memory_order_relaxed);
  for (std::size_t i = 0; i < kPayloadWords; ++i) {
    seg.words[i].store(p[i], std::memory_order_release);
  }
  seg.header.sequence.store(s + 2, std::memory_order_release);
}

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

constexpr int kSpinAttempts = 32;
constexpr int kYieldAttempts = 96;

/// Returns true with a consistent copy in p; otherwise false with the last sequence value
/// seen in *last and the number of retries made in *retries.
bool seqlock_read(const Segment& seg, Payload& p, std::uint64_t* last, int* retries) noexcept {
  std::uint64_t s1 = 0;
  for (int attempt = 0; attempt < kSpinAttempts + kYieldAttempts; ++attempt) {
    if (attempt > 0) {
      *retries = attempt;
      if (attempt < kSpinAttempts) {
        cpu_relax();
      } else {
        (void)::sched_yield();
      }
    }
    s1 = seg.header.sequence.load(std::memory_order_acquire);
    if ((s1 & 1) != 0) continue;
    for (std::size_t i = 0; i < kPayloadWords; ++i) {
      p[i] = seg.words[i].load(std::memory_order_acquire);
    }
    const std::uint64_t s2 = seg.header.sequence.load(std::memory_order_relaxed);
    if (s1 == s2) return true;
  }
  *last = s1;
  return false;
}

std::int64_t raw_clock_ns() noexcept {
  timespec ts{};
  (void)::clock_gettime(CLOCK_MONOTONIC_RAW, &ts);  // cannot fail for this clock
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// ---- OS helpers -------------------------------------------------------------------

[[maybe_unused]] const char* strerror_result(const char* gnu, const char*) { return gnu; }
[[maybe_unused]] const char* strerror_result(int rc, const char* buffer) {
  return rc == 0 ? buffer : "unknown error";
}
std::string os_error(int err) {
  char buffer[256] = {};
  return strerror_result(strerror_r(err, buffer, sizeof buffer), buffer);
}

/// "/name" (one leading slash, no other): a POSIX shared-memory name, which we refuse.
bool is_shm_name(const std::string& name) {
  return name.size() > 1 && name[0] == '/' && name.find('/', 1) == std::string::npos;
}

std::string shm_refusal(const std::string& name) {
  return "'" + name +
         "' is a POSIX shared-memory name; these live in the world-writable /dev/shm, where "
         "any local user can create the name first, so they are not supported: use a file "
         "path in a directory only the daemon's user can write, e.g. "
         "/run/chronoscan/sync.mapping";
}

int open_object(const std::string& path, int flags, mode_t mode) {
  return ::open(path.c_str(), flags | O_CLOEXEC | O_NOFOLLOW, mode);
}

std::string describe(const std::string& path) { return "mapping file '" + path + "'"; }

/// The directory part of `path` ("." for a bare name, "/" for "/x").
std::string parent_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string mode_string(mode_t mode) {
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "%04o", static_cast<unsigned>(mode & 07777));
  return buffer;
}

bool trusted(uid_t uid, const std::vector<uid_t>& extra) {
  return uid == 0 || uid == ::geteuid() ||
         std::find(extra.begin(), extra.end(), uid) != extra.end();
}

std::string untrusted_uid(uid_t uid) {
  return "owned by uid " + std::to_string(uid) + ", which is not trusted (trusted: root, uid " +
         std::to_string(::geteuid()) + " and any given as trusted uids)";
}

/// Why the directory `dir` and its ancestors cannot be trusted to hold a mapping ("" when
/// they can): each must be owned by a trusted uid and not writable by group or others,
/// unless it is sticky and owned by root (like /tmp), or, with `strict_parent`, not even
/// then for `dir` itself (the publisher's own directory).
std::string unsafe_directories(const std::string& dir, const std::vector<uid_t>& extra,
                               bool strict_parent) {
  char* resolved = ::realpath(dir.c_str(), nullptr);
  if (resolved == nullptr) return "directory '" + dir + "': cannot resolve: " + os_error(errno);
  std::string d = resolved;
  std::free(resolved);
  for (bool first = true;; first = false) {
    struct stat st {};
    if (::stat(d.c_str(), &st) != 0)
      return "directory '" + d + "': cannot stat: " + os_error(errno);
    if (!S_ISDIR(st.st_mode)) return "'" + d + "' is not a directory";
    if (!trusted(st.st_uid, extra)) return "directory '" + d + "' is " + untrusted_uid(st.st_uid);
    const bool writable = (st.st_mode & (S_IWGRP | S_IWOTH)) != 0;
    const bool sticky_root = (st.st_mode & S_ISVTX) != 0 && st.st_uid == 0;
    if (writable && (!sticky_root || (first && strict_parent))) {
      return "directory '" + d + "' (mode " + mode_string(st.st_mode) +
             ") is writable by group or others" +
             (sticky_root ? ", so anyone can create the name there first" : "");
    }
    if (d == "/") return "";
    d = parent_of(d);
  }
}

/// Whether `path` still refers to the object open on fd.
bool same_object(const std::string& path, int fd) {
  struct stat a {};
  struct stat b {};
  if (::fstat(fd, &a) != 0) return false;
  const int other = open_object(path, O_RDONLY, 0);
  if (other < 0) return false;
  const bool same = ::fstat(other, &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino;
  (void)::close(other);
  return same;
}

/// Reads up to the header's 64 bytes of an existing object without mapping it (the rest
/// of `h` stays zero); returns the number of bytes read.
std::size_t read_header_words(int fd, std::array<std::uint64_t, 8>& h) {
  h.fill(0);
  std::size_t done = 0;
  auto* out = reinterpret_cast<char*>(h.data());
  while (done < sizeof h) {
    const ssize_t n = ::pread(fd, out + done, sizeof h - done, static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  return done;
}

Segment& segment(void* map) { return *static_cast<Segment*>(map); }
const Segment& segment(const void* map) { return *static_cast<const Segment*>(map); }

}  // namespace

// ---- MappingPublisher --------------------------------------------------------------

MappingPublisher::MappingPublisher(const std::string& name_or_path) : name_(name_or_path) {
  if (name_.empty() || name_ == "/" || name_.back() == '/') {
    throw std::invalid_argument("MappingPublisher: the path '" + name_ +
                                "' must name a file, e.g. /run/chronoscan/sync.mapping");
  }
  if (is_shm_name(name_)) throw std::invalid_argument("MappingPublisher: " + shm_refusal(name_));
  const std::string what = describe(name_);
  auto fail = [&](const std::string& why, int err) {
    throw std::runtime_error("MappingPublisher: " + what + ": " + why +
                             (err != 0 ? ": " + os_error(err) : std::string()));
  };

  // Only this user (or root) may be able to create or replace the name: otherwise a local
  // user could pre-create it, stopping the daemon or feeding false time to readers.
  const std::string dir = parent_of(name_);
  if (::mkdir(dir.c_str(), 0755) == 0) {
    if (::chmod(dir.c_str(), 0755) != 0) fail("cannot set mode 0755 on '" + dir + "'", errno);
  } else if (errno != EEXIST) {
    fail("cannot create the directory '" + dir + "'", errno);
  }
  if (const std::string why = unsafe_directories(dir, {}, true); !why.empty()) {
    throw std::runtime_error("MappingPublisher: " + what + ": refusing to publish: " + why +
                             "; use a directory owned by uid " + std::to_string(::geteuid()) +
                             " (or root) with mode 0755, e.g. systemd's RuntimeDirectory=");
  }

  for (int attempt = 0; attempt < 8; ++attempt) {
    bool created = true;
    int fd = open_object(name_, O_RDWR | O_CREAT | O_EXCL, 0644);
    if (fd < 0 && errno == EEXIST) {
      created = false;
      fd = open_object(name_, O_RDWR, 0);
      if (fd < 0 && errno == ENOENT) continue;  // removed in the meantime: create it
    }
    if (fd < 0) fail(created ? "cannot create" : "cannot open", errno);

    auto close_and_fail = [&](const std::string& why, int err) {
      (void)::close(fd);
      fail(why, err);
    };
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err == EWOULDBLOCK) {
        std::array<std::uint64_t, 8> h{};
        const bool have = read_header_words(fd, h) >= 16 && h[0] == kMappingMagic;
        close_and_fail("is held by a live publisher" +
                           (have ? " (pid " + std::to_string(h[5]) + ")" : std::string()),
                       0);
      }
      close_and_fail("cannot lock", err);
    }
    // Between opening and locking, a previous owner may have unlinked the object.
    if (!same_object(name_, fd)) {
      (void)::close(fd);
      continue;
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0) close_and_fail("cannot stat", errno);

    bool reuse = false;
    if (!created) {
      if (st.st_uid != ::geteuid()) {
        close_and_fail("exists and is owned by uid " + std::to_string(st.st_uid) +
                           ", not by this process's uid " + std::to_string(::geteuid()),
                       0);
      }
      if (!S_ISREG(st.st_mode)) close_and_fail("exists and is not a regular file", 0);
      std::array<std::uint64_t, 8> h{};
      const std::size_t got = read_header_words(fd, h);
      const bool right_size = st.st_size == static_cast<off_t>(kSegmentBytes);
      const bool ours = got >= 8 && h[0] == kMappingMagic;
      // Empty, or sized but never initialised: a crash during creation.
      const bool blank = st.st_size == 0 ||
                         (right_size && got == sizeof h &&
                          std::all_of(h.begin(), h.end(), [](std::uint64_t w) { return w == 0; }));
      if (!ours && !blank) {
        close_and_fail("exists and is not a chronoscan mapping (left untouched)", 0);
      }
      reuse = ours && got == sizeof h && h[1] == kMappingLayoutVersion && h[2] == sizeof(Header) &&
              h[3] == 8 * kPayloadWords && right_size;
      if (!reuse) {
        // Stale, of another layout or never initialised: replace it. Readers still
        // attached to the old object validated its header at open and keep their copy.
        if (::unlink(name_.c_str()) != 0 && errno != ENOENT) {
          close_and_fail("cannot remove the stale object", errno);
        }
        (void)::close(fd);
        continue;
      }
    }
    // Readers of other users must be able to map it, whatever the umask.
    if (::fchmod(fd, 0644) != 0) close_and_fail("cannot set mode 0644", errno);
    if (created && ::ftruncate(fd, static_cast<off_t>(kSegmentBytes)) != 0) {
      const int err = errno;
      (void)::unlink(name_.c_str());
      close_and_fail("cannot size", err);
    }
    void* map = ::mmap(nullptr, kSegmentBytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (map == MAP_FAILED) {
      const int err = errno;
      if (created) (void)::unlink(name_.c_str());
      close_and_fail("cannot map", err);
    }
    fd_ = fd;
    map_ = map;
    size_ = kSegmentBytes;
    created_ = created;
    const auto pid = static_cast<std::uint64_t>(::getpid());
    if (created) {
      // Fresh object (all zero bytes). Header fields first, the magic last: a reader
      // that sees the magic sees a complete header and an (invalid) zero payload.
      Segment* fresh = new (map_) Segment;
      Header* h = &fresh->header;
      h->version.store(kMappingLayoutVersion, std::memory_order_relaxed);
      h->header_bytes.store(sizeof(Header), std::memory_order_relaxed);
      h->payload_bytes.store(8 * kPayloadWords, std::memory_order_relaxed);
      h->closed.store(0, std::memory_order_relaxed);
      h->writer_pid.store(pid, std::memory_order_relaxed);
      h->sequence.store(0, std::memory_order_relaxed);
      h->heartbeat.store(static_cast<std::uint64_t>(raw_clock_ns()), std::memory_order_relaxed);
      Payload p{};
      encode(MappingSnapshot{}, 0, p);
      seqlock_write(*fresh, p);
      h->magic.store(kMappingMagic, std::memory_order_release);
      generation_ = 0;
    } else {
      // Take over in place: a crashed writer may have left the sequence odd.
      Segment& seg = segment(map_);
      std::uint64_t s = seg.header.sequence.load(std::memory_order_relaxed);
      if ((s & 1) != 0) seg.header.sequence.store(s + 1, std::memory_order_relaxed);
      generation_ = seg.words[kGeneration].load(std::memory_order_relaxed);
      seg.header.writer_pid.store(pid, std::memory_order_relaxed);
      publish(MappingSnapshot{});                             // nothing stale stays visible ...
      seg.header.closed.store(0, std::memory_order_release);  // ... before reopening
    }
    return;
  }
  fail("cannot create or take over (the name keeps changing under us)", 0);
}

MappingPublisher::~MappingPublisher() {
  if (map_ != nullptr) {
    segment(map_).header.closed.store(1, std::memory_order_release);
    (void)::munmap(map_, size_);
  }
  if (fd_ >= 0) {
    if (created_ && same_object(name_, fd_)) (void)::unlink(name_.c_str());
    (void)::close(fd_);  // releases the lock
  }
}

void MappingPublisher::publish(const MappingSnapshot& snapshot) noexcept {
  Payload p;
  encode(snapshot, ++generation_, p);
  seqlock_write(segment(map_), p);
  heartbeat();
}

void MappingPublisher::heartbeat() noexcept {
  segment(map_).header.heartbeat.store(static_cast<std::uint64_t>(raw_clock_ns()),
                                       std::memory_order_release);
}

sync::SyncStatus effective_status(const MappingSnapshot& s, std::int64_t local_now_ns,
                                  std::int64_t raw_now_ns) {
  if (!s.valid) return sync::SyncStatus::kUnsynchronised;
  // Like an NTP client whose peer has become unreachable, the estimate is then only
  // extrapolated (RFC 5905 sec. 11.2: its dispersion grows; here ErrorBound::wander).
  const bool no_exchange =
      s.holdover_after_ns > 0 && local_now_ns - s.updated_local_ns > s.holdover_after_ns;
  const bool writer_dead =
      s.heartbeat_raw_ns != 0 && raw_now_ns - s.heartbeat_raw_ns > kWriterTimeoutNs;
  return no_exchange || writer_dead ? sync::SyncStatus::kHoldover : s.status;
}

// ---- MappingReader -----------------------------------------------------------------

std::optional<MappingReader> MappingReader::open(const std::string& name_or_path,
                                                 std::string* error,
                                                 const MappingReaderOptions& options) {
  auto fail = [&](const std::string& why) -> std::optional<MappingReader> {
    if (error != nullptr) *error = why;
    return std::nullopt;
  };
  if (name_or_path.empty() || name_or_path == "/" || name_or_path.back() == '/') {
    return fail("mapping: the path '" + name_or_path + "' must name a file");
  }
  if (is_shm_name(name_or_path)) return fail("mapping: " + shm_refusal(name_or_path));
  const std::string what = describe(name_or_path);
  const int fd = open_object(name_or_path, O_RDONLY | O_NONBLOCK, 0);  // no FIFO blocks us
  if (fd < 0) {
    const int err = errno;
    return fail(what + ": cannot open: " + os_error(err) +
                (err == ENOENT  ? " (is the sync daemon running?)"
                 : err == ELOOP ? " (a symbolic link, not trusted)"
                                : ""));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    (void)::close(fd);
    return fail(what + ": cannot stat: " + os_error(err));
  }
  // Trust (see the header): checked on the open descriptor, then the directories.
  std::string distrust;
  if (!S_ISREG(st.st_mode)) {
    distrust = "not a regular file";
  } else if (st.st_nlink != 1) {
    distrust = "has " + std::to_string(st.st_nlink) +
               " hard links (a link made by another user to a trusted file is not trusted)";
  } else if (!trusted(st.st_uid, options.trusted_uids)) {
    distrust = untrusted_uid(st.st_uid);
  } else if ((st.st_mode & (S_IWGRP | S_IWOTH)) != 0) {
    distrust = "mode " + mode_string(st.st_mode) + " is writable by group or others";
  } else {
    distrust = unsafe_directories(parent_of(name_or_path), options.trusted_uids, false);
  }
  if (!distrust.empty()) {
    (void)::close(fd);
    return fail(what + ": not trusted: " + distrust);
  }
  if (st.st_size < static_cast<off_t>(sizeof(Header))) {
    (void)::close(fd);
    return fail(what + ": too small for a mapping header (" + std::to_string(st.st_size) +
                " bytes)");
  }
  const auto size = static_cast<std::size_t>(st.st_size);
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0);
  const int map_err = errno;
  (void)::close(fd);
  if (map == MAP_FAILED) return fail(what + ": cannot map: " + os_error(map_err));
  MappingReader reader(name_or_path, map, size);  // unmaps on every return below

  const Header& h = segment(static_cast<const void*>(map)).header;
  const std::uint64_t magic = h.magic.load(std::memory_order_acquire);
  if (magic != kMappingMagic) {
    return fail(what + (magic == 0 ? ": not initialised yet (no magic)"
                                   : ": not a chronoscan mapping (wrong magic)"));
  }
  const std::uint64_t version = h.version.load(std::memory_order_relaxed);
  if (version != kMappingLayoutVersion) {
    return fail(what + ": layout version " + std::to_string(version) + ", this library reads " +
                std::to_string(kMappingLayoutVersion));
  }
  if (h.header_bytes.load(std::memory_order_relaxed) != sizeof(Header) ||
      h.payload_bytes.load(std::memory_order_relaxed) != 8 * kPayloadWords ||
      size != kSegmentBytes) {
    return fail(what + ": unexpected header or payload size (" + std::to_string(size) +
                " bytes, expected " + std::to_string(kSegmentBytes) + ")");
  }
  return reader;
}

MappingReader::~MappingReader() {
  if (map_ != nullptr) (void)::munmap(const_cast<void*>(map_), size_);
}

MappingReader::MappingReader(MappingReader&& other) noexcept
    : name_(std::move(other.name_)),
      map_(other.map_),
      size_(other.size_),
      stuck_sequence_(other.stuck_sequence_.load(std::memory_order_relaxed)),
      retries_(other.retries_.load(std::memory_order_relaxed)) {
  other.map_ = nullptr;
  other.size_ = 0;
}

MappingReader& MappingReader::operator=(MappingReader&& other) noexcept {
  if (this != &other) {
    if (map_ != nullptr) (void)::munmap(const_cast<void*>(map_), size_);
    name_ = std::move(other.name_);
    map_ = other.map_;
    size_ = other.size_;
    stuck_sequence_.store(other.stuck_sequence_.load(std::memory_order_relaxed),
                          std::memory_order_relaxed);
    retries_.store(other.retries_.load(std::memory_order_relaxed), std::memory_order_relaxed);
    other.map_ = nullptr;
    other.size_ = 0;
  }
  return *this;
}

bool MappingReader::closed() const {
  return map_ == nullptr || segment(map_).header.closed.load(std::memory_order_acquire) != 0;
}

std::optional<MappingSnapshot> MappingReader::read() const {
  if (closed()) return std::nullopt;
  const Segment& seg = segment(map_);
  // A writer that died mid-write: do not spin and yield again on every call (fault 5 of
  // issue 13: ~130 us and ~100 sched_yield per call) while the sequence stays put.
  const std::uint64_t stuck = stuck_sequence_.load(std::memory_order_relaxed);
  if (stuck != 0 && seg.header.sequence.load(std::memory_order_acquire) == stuck) {
    return std::nullopt;
  }
  Payload p;
  std::uint64_t last = 0;
  int retries = 0;
  const bool ok = seqlock_read(seg, p, &last, &retries);
  if (retries > 0)
    retries_.fetch_add(static_cast<std::uint64_t>(retries), std::memory_order_relaxed);
  if (!ok) {
    if ((last & 1) != 0) stuck_sequence_.store(last, std::memory_order_relaxed);
    return std::nullopt;
  }
  if (stuck != 0) stuck_sequence_.store(0, std::memory_order_relaxed);
  std::optional<MappingSnapshot> s = decode(p);
  if (s) {
    s->heartbeat_raw_ns =
        static_cast<std::int64_t>(seg.header.heartbeat.load(std::memory_order_acquire));
  }
  return s;
}

}  // namespace chronoscan::net
