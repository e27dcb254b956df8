#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/shared_mapping.hpp"
#include "support/temp_dir.hpp"

namespace cn = chronoscan::net;
namespace cs = chronoscan::sync;
namespace fs = std::filesystem;

namespace {

class TempDir : public chronoscan::testing::TempDir {
 public:
  TempDir() : chronoscan::testing::TempDir("chronoscan-test-mapping") {}
};

std::string unique_shm_name() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  return "/chronoscan-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
         std::to_string(rd() % 100000);
}

/// A snapshot whose every field is a function of k (and that decodes: a valid emulation).
cn::MappingSnapshot snapshot_for(std::uint64_t k) {
  cn::MappingSnapshot s;
  s.valid = k % 2 == 0;
  s.status = static_cast<cs::SyncStatus>(k % 5);
  s.exchanges = k;
  s.upsets = 3 * k + 1;
  s.updated_local_ns = -static_cast<std::int64_t>(7 * k);
  s.model.anchor = cs::ServerTime::from_ns(static_cast<std::int64_t>(11 * k));
  s.model.anchor_offset = cs::Duration(-static_cast<std::int64_t>(k));
  s.model.anchor_offset_frac = static_cast<double>(k) * 0.25;
  s.model.skew = static_cast<double>(k) * 1e-12;
  s.bound.available = k % 3 == 0;
  s.bound.confidence = 0.95;
  s.bound.offset_ns = static_cast<double>(k) * 0.5;
  s.bound.slope = static_cast<double>(k) * 1e-9;
  s.bound.from = cs::ServerTime::from_ns(static_cast<std::int64_t>(k));
  s.bound.to = cs::ServerTime::from_ns(static_cast<std::int64_t>(2 * k));
  s.bound.wander = static_cast<double>(k) * 1e-10;
  s.holdover_after_ns = static_cast<std::int64_t>(17 * k);
  cn::ClockEmulation& e = s.local_clock;
  e.enabled = k % 5 == 0;
  e.skew_ppm = static_cast<double>(k % 1000) * 0.1;
  e.offset_ms = static_cast<double>(k) * 1e-3;
  e.n_steps = k % 9;
  e.n_skew_changes = (k + 3) % 9;
  for (std::size_t i = 0; i < cn::ClockEmulation::kMaxEvents; ++i) {
    e.steps[i] = {static_cast<double>(i + k % 7), static_cast<double>(k % 100)};
    e.skew_changes[i] = {static_cast<double>(i), 0.001 * static_cast<double>(k % 50)};
  }
  e.start_raw_ns = static_cast<std::int64_t>(13 * k);
  return s;
}

/// Whether every field of s agrees with s.exchanges (no torn read).
::testing::AssertionResult consistent(const cn::MappingSnapshot& s) {
  cn::MappingSnapshot e = snapshot_for(s.exchanges);
  auto differs = [&](const char* what) {
    return ::testing::AssertionFailure() << "torn snapshot: " << what << " disagrees with k "
                                         << s.exchanges << " (generation " << s.generation << ")";
  };
  if (s.valid != e.valid) return differs("valid");
  if (s.status != e.status) return differs("status");
  if (s.upsets != e.upsets) return differs("upsets");
  if (s.updated_local_ns != e.updated_local_ns) return differs("updated_local_ns");
  if (s.model.anchor != e.model.anchor) return differs("model.anchor");
  if (s.model.anchor_offset != e.model.anchor_offset) return differs("model.anchor_offset");
  if (s.model.anchor_offset_frac != e.model.anchor_offset_frac) return differs("frac");
  if (s.model.skew != e.model.skew) return differs("model.skew");
  if (s.bound.available != e.bound.available) return differs("bound.available");
  if (s.bound.confidence != e.bound.confidence) return differs("bound.confidence");
  if (s.bound.offset_ns != e.bound.offset_ns) return differs("bound.offset_ns");
  if (s.bound.slope != e.bound.slope) return differs("bound.slope");
  if (s.bound.from != e.bound.from || s.bound.to != e.bound.to) return differs("bound window");
  if (s.bound.wander != e.bound.wander) return differs("bound.wander");
  if (s.holdover_after_ns != e.holdover_after_ns) return differs("holdover_after_ns");
  const auto& a = s.local_clock;
  const auto& b = e.local_clock;
  if (a.enabled != b.enabled || a.skew_ppm != b.skew_ppm || a.offset_ms != b.offset_ms ||
      a.n_steps != b.n_steps || a.n_skew_changes != b.n_skew_changes ||
      a.start_raw_ns != b.start_raw_ns) {
    return differs("local_clock");
  }
  for (std::size_t i = 0; i < cn::ClockEmulation::kMaxEvents; ++i) {
    if (a.steps[i].at_s != b.steps[i].at_s || a.steps[i].ms != b.steps[i].ms ||
        a.skew_changes[i].at_s != b.skew_changes[i].at_s ||
        a.skew_changes[i].ppm != b.skew_changes[i].ppm) {
      return differs("local_clock events");
    }
  }
  return ::testing::AssertionSuccess();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Overwrites the 64-bit word at byte offset `at` of the file.
void patch_word(const std::string& path, std::size_t at, std::uint64_t value) {
  std::string bytes = read_bytes(path);
  ASSERT_GE(bytes.size(), at + 8);
  std::memcpy(&bytes[at], &value, 8);
  write_bytes(path, bytes);
}

std::uint64_t word_at(const std::string& bytes, std::size_t at) {
  std::uint64_t w = 0;
  std::memcpy(&w, bytes.data() + at, 8);
  return w;
}

/// A file holding a valid mapping image (published by a publisher that is gone).
std::string valid_image(const TempDir& dir) {
  const std::string path = dir.file("image");
  std::string image;
  {
    cn::MappingPublisher pub(path);
    pub.publish(snapshot_for(4));
    image = read_bytes(path);
  }
  // The copy is "open" (closed = 0) and consistent.
  std::memset(&image[32], 0, 8);
  return image;
}

}  // namespace

TEST(SharedMapping, RoundTripEveryField) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  EXPECT_EQ(pub.name(), path);
  EXPECT_TRUE(pub.created());
  std::string error;
  auto reader = cn::MappingReader::open(path, &error);
  ASSERT_TRUE(reader.has_value()) << error;

  // Before any publish: a well-defined "nothing yet".
  auto s = reader->read();
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->valid);
  EXPECT_EQ(s->status, cs::SyncStatus::kUnsynchronised);
  EXPECT_EQ(s->generation, 0u);

  for (std::uint64_t k : {0u, 1u, 5u, 10u, 123456u}) {
    cn::MappingSnapshot in = snapshot_for(k);
    in.generation = 999;  // ignored: the publisher numbers snapshots itself
    pub.publish(in);
    s = reader->read();
    ASSERT_TRUE(s.has_value());
    EXPECT_TRUE(consistent(*s));
    EXPECT_EQ(s->exchanges, k);
    EXPECT_EQ(s->generation, pub.generation());
  }
  EXPECT_EQ(pub.generation(), 5u);

  // Extreme values survive bit for bit.
  cn::MappingSnapshot x;
  x.valid = true;
  x.status = cs::SyncStatus::kHoldover;
  x.exchanges = ~std::uint64_t{0};
  x.updated_local_ns = std::numeric_limits<std::int64_t>::min();
  x.model.anchor = cs::ServerTime::from_ns(std::numeric_limits<std::int64_t>::max());
  x.model.anchor_offset_frac = -0.0;
  x.model.skew = 5e-324;
  x.bound.offset_ns = std::numeric_limits<double>::infinity();
  pub.publish(x);
  s = reader->read();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->exchanges, x.exchanges);
  EXPECT_EQ(s->updated_local_ns, x.updated_local_ns);
  EXPECT_EQ(s->model.anchor, x.model.anchor);
  EXPECT_TRUE(std::signbit(s->model.anchor_offset_frac));
  EXPECT_EQ(s->model.skew, 5e-324);
  EXPECT_EQ(s->bound.offset_ns, std::numeric_limits<double>::infinity());
  EXPECT_EQ(s->status, cs::SyncStatus::kHoldover);
}

TEST(SharedMapping, PublisherSetsModeAndUnlinksOnDestruction) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  const mode_t old_mask = ::umask(077);
  std::optional<cn::MappingReader> reader;
  {
    cn::MappingPublisher pub(path);
    ::umask(old_mask);
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0644u);
    EXPECT_EQ(static_cast<std::size_t>(st.st_size), 64 + 8 * 56u);
    reader = cn::MappingReader::open(path, nullptr);
    ASSERT_TRUE(reader.has_value());
    EXPECT_FALSE(reader->closed());
  }
  ::umask(old_mask);
  EXPECT_FALSE(fs::exists(path));
  // A reader still attached to the old object is told it is closed.
  EXPECT_TRUE(reader->closed());
  EXPECT_FALSE(reader->read().has_value());
}

// Issue 13, fault 2: POSIX shared-memory names live in the world-writable /dev/shm, where
// any user can create the name first (the daemon then refused to start, and readers
// attached to the impostor). They are refused, with a message saying what to use instead.
TEST(SharedMapping, PosixSharedMemoryNamesAreRefused) {
  const std::string name = unique_shm_name();
  try {
    cn::MappingPublisher pub(name);
    FAIL() << "a shared-memory name was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/dev/shm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/run/chronoscan/sync.mapping"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists("/dev/shm" + name));
  std::string error;
  EXPECT_FALSE(cn::MappingReader::open(name, &error).has_value());
  EXPECT_NE(error.find("shared-memory name"), std::string::npos) << error;
}

TEST(SharedMapping, InvalidNames) {
  EXPECT_THROW(cn::MappingPublisher{""}, std::invalid_argument);
  EXPECT_THROW(cn::MappingPublisher{"/"}, std::invalid_argument);
  std::string error;
  EXPECT_FALSE(cn::MappingReader::open("", &error).has_value());
  EXPECT_NE(error, "");
  TempDir dir;
  EXPECT_THROW(cn::MappingPublisher{dir.file("no/such/dir")}, std::runtime_error);
}

TEST(SharedMapping, ReaderRejectsMissingGarbageAndWrongLayout) {
  TempDir dir;
  const std::string image = valid_image(dir);
  ASSERT_EQ(image.size(), 64 + 8 * 56u);
  ASSERT_EQ(word_at(image, 0), cn::kMappingMagic);
  ASSERT_EQ(word_at(image, 8), cn::kMappingLayoutVersion);
  {
    const std::string path = dir.file("copy");
    write_bytes(path, image);
    std::string error;
    auto reader = cn::MappingReader::open(path, &error);
    ASSERT_TRUE(reader.has_value()) << error;
    auto s = reader->read();
    ASSERT_TRUE(s.has_value());
    EXPECT_TRUE(consistent(*s));
    EXPECT_EQ(s->exchanges, 4u);
  }

  struct Case {
    const char* name;
    std::string bytes;
    const char* message;  // expected in the error
  };
  std::string wrong_version = image;
  const std::uint64_t v2 = cn::kMappingLayoutVersion + 1;
  std::memcpy(&wrong_version[8], &v2, 8);
  std::string wrong_payload = image;
  const std::uint64_t p = 8 * 53;
  std::memcpy(&wrong_payload[24], &p, 8);
  std::string garbage(image.size(), '\0');
  std::mt19937_64 rng(7);
  for (auto& c : garbage) c = static_cast<char>(rng());
  const Case cases[] = {
      {"empty", "", "too small"},
      {"truncated header", image.substr(0, 40), "too small"},
      {"truncated payload", image.substr(0, 200), "size"},
      {"too long", image + std::string(8, '\0'), "size"},
      {"garbage", garbage, "wrong magic"},
      {"text", "hello, this is not a clock mapping at all; it has no magic word in it\n",
       "wrong magic"},
      {"zeros", std::string(image.size(), '\0'), "not initialised"},
      {"wrong version", wrong_version, "layout version 3"},
      {"wrong payload size", wrong_payload, "size"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir.file(std::string("bad-") + c.name);
    write_bytes(path, c.bytes);
    std::string error;
    EXPECT_FALSE(cn::MappingReader::open(path, &error).has_value());
    EXPECT_NE(error.find(c.message), std::string::npos) << error;
    EXPECT_NE(error.find(path), std::string::npos) << error;
  }

  std::string error;
  const std::string missing = dir.file("missing");
  EXPECT_FALSE(cn::MappingReader::open(missing, &error).has_value());
  EXPECT_NE(error.find(missing), std::string::npos) << error;
  EXPECT_NE(error.find(std::strerror(ENOENT)), std::string::npos) << error;
  EXPECT_FALSE(cn::MappingReader::open(dir.file(""), &error).has_value());  // a directory
}

TEST(SharedMapping, ReadRejectsInsaneOrStalledPayload) {
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string path = dir.file("copy");
  struct Case {
    const char* name;
    std::size_t at;
    std::uint64_t value;
  };
  const Case cases[] = {
      {"status out of range", 64 + 8 * 1, 5},
      {"valid not a bool", 64 + 8 * 0, 2},
      {"too many steps", 64 + 8 * 19, 9},
      {"emulation out of range", 64 + 8 * 17, 0x7ff0000000000000},  // skew_ppm = inf
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    write_bytes(path, image);
    patch_word(path, c.at, c.value);
    auto reader = cn::MappingReader::open(path, nullptr);
    ASSERT_TRUE(reader.has_value());
    EXPECT_FALSE(reader->read().has_value());
  }
  // A writer that died midway leaves the sequence odd: read() gives up after its bounded
  // retries instead of waiting (see OddSequenceFailsFastUntilItChanges).
  write_bytes(path, image);
  patch_word(path, 48, word_at(image, 48) + 1);
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(reader->read().has_value());
  // A closed object reads as nothing.
  write_bytes(path, image);
  patch_word(path, 32, 1);
  reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  EXPECT_TRUE(reader->closed());
  EXPECT_FALSE(reader->read().has_value());
}

TEST(SharedMapping, SecondLivePublisherIsRefused) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher first(path);
  first.publish(snapshot_for(2));
  try {
    cn::MappingPublisher second(path);
    FAIL() << "a second publisher was allowed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("live publisher"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  EXPECT_EQ(reader->read()->exchanges, 2u);
}

TEST(SharedMapping, ForeignFileIsLeftUntouched) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  const std::string text = "precious data that merely happens to sit at this path\n";
  write_bytes(path, text);
  EXPECT_THROW(cn::MappingPublisher{path}, std::runtime_error);
  EXPECT_EQ(read_bytes(path), text);
}

TEST(SharedMapping, StaleObjectsAreReplacedOrTakenOver) {
  TempDir dir;
  const std::string image = valid_image(dir);
  {
    // Empty (a crash during creation) and other layout versions are replaced.
    const std::string path = dir.file("empty");
    write_bytes(path, "");
    cn::MappingPublisher pub(path);
    EXPECT_TRUE(pub.created());
    EXPECT_TRUE(cn::MappingReader::open(path, nullptr).has_value());
  }
  {
    const std::string path = dir.file("other-version");
    std::string v2 = image;
    const std::uint64_t version = cn::kMappingLayoutVersion + 1;
    std::memcpy(&v2[8], &version, 8);
    write_bytes(path, v2);
    cn::MappingPublisher pub(path);
    EXPECT_TRUE(pub.created());
    pub.publish(snapshot_for(8));
    auto reader = cn::MappingReader::open(path, nullptr);
    ASSERT_TRUE(reader.has_value());
    EXPECT_EQ(reader->read()->exchanges, 8u);
  }
  // A compatible object whose writer crashed is taken over in place: a reader attached
  // to it before the crash sees the new writer's snapshots, and nothing stale meanwhile.
  const std::string path = dir.file("crashed");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto* pub = new cn::MappingPublisher(path);  // never destroyed: a crash
    pub->publish(snapshot_for(10));
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  auto s = reader->read();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->exchanges, 10u);
  EXPECT_TRUE(s->valid);
  const std::uint64_t old_generation = s->generation;
  {
    cn::MappingPublisher pub(path);
    EXPECT_FALSE(pub.created());
    s = reader->read();
    ASSERT_TRUE(s.has_value());
    EXPECT_FALSE(s->valid);
    EXPECT_GT(s->generation, old_generation);
    pub.publish(snapshot_for(20));
    s = reader->read();
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->exchanges, 20u);
    EXPECT_GT(s->generation, old_generation + 1);
  }
  // It did not create the object, so it leaves it (marked closed) in place.
  EXPECT_TRUE(fs::exists(path));
  EXPECT_TRUE(reader->closed());
}

TEST(SharedMapping, ReaderIsMovable) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  pub.publish(snapshot_for(3));
  auto a = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(a.has_value());
  cn::MappingReader b = std::move(*a);
  EXPECT_EQ(b.read()->exchanges, 3u);
  auto c = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(c.has_value());
  b = std::move(*c);
  EXPECT_EQ(b.read()->exchanges, 3u);
  EXPECT_EQ(b.name(), path);
}

// The seqlock across processes: a child publishes snapshots whose fields all derive from
// one counter, as fast as it can; the parent reads continuously for at least a second
// (longer, up to 10 s, on a loaded machine where the two share a core) and checks every
// copy it obtains.
TEST(SharedMappingStress, MultiProcessNoTornReads) {
  TempDir dir;
  const std::string path = dir.file("stress");
  cn::MappingPublisher pub(path);
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  // The parent's "stop" to the child, in anonymous shared memory.
  void* flag_memory = ::mmap(nullptr, sizeof(std::atomic<int>), PROT_READ | PROT_WRITE,
                             MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(flag_memory, MAP_FAILED);
  auto* stop = new (flag_memory) std::atomic<int>(0);

  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Publishes through the inherited (shared) mapping; _exit() skips all destructors.
    const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    std::uint64_t k = 1;
    while (true) {
      pub.publish(snapshot_for(k++));
      if ((k & 255) == 0 && (stop->load(std::memory_order_relaxed) != 0 ||
                             std::chrono::steady_clock::now() >= limit)) {
        break;
      }
    }
    ::_exit(0);
  }

  std::uint64_t copies = 0;
  std::uint64_t misses = 0;
  std::uint64_t torn = 0;
  std::uint64_t distinct = 0;
  std::uint64_t last_generation = 0;
  std::uint64_t regressions = 0;
  std::string first_failure;
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    const auto elapsed = std::chrono::steady_clock::now() - start;
    if (elapsed >= std::chrono::seconds(10) ||
        (elapsed >= std::chrono::seconds(1) && distinct >= 100'000)) {
      break;
    }
    for (int i = 0; i < 64; ++i) {
      const auto s = reader->read();
      if (!s) {
        ++misses;
        continue;
      }
      ++copies;
      if (s->generation == 0) continue;  // the constructor's empty snapshot
      const auto ok = consistent(*s);
      if (!ok) {
        if (torn++ == 0) first_failure = ok.message();
        continue;
      }
      if (s->generation != s->exchanges) {
        if (torn++ == 0) first_failure = "generation does not match the counter";
      }
      if (s->generation < last_generation) ++regressions;
      if (s->generation != last_generation) ++distinct;
      last_generation = s->generation;
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stop->store(1);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ::munmap(flag_memory, sizeof(std::atomic<int>));
  const auto final_snapshot = reader->read();
  ASSERT_TRUE(final_snapshot.has_value());
  EXPECT_TRUE(consistent(*final_snapshot));
  EXPECT_EQ(torn, 0u) << first_failure;
  EXPECT_EQ(regressions, 0u);
  // Typically 1e5 within the first second when the two run on separate cores; when they
  // share one (a loaded machine, sanitizers) each switch between them yields one, so the
  // floor is modest.
  EXPECT_GE(distinct, 100u);
  std::printf(
      "[          ] %.1f s: %llu consistent copies, %llu distinct generations, "
      "%llu misses; the writer reached generation %llu\n",
      seconds, static_cast<unsigned long long>(copies), static_cast<unsigned long long>(distinct),
      static_cast<unsigned long long>(misses),
      static_cast<unsigned long long>(final_snapshot->generation));
}

// The same within one process: one writer thread and several reader threads sharing one
// MappingReader (read() must be safe to call concurrently). ThreadSanitizer checks the
// reader's own state here; the writer's and the readers' mappings are distinct addresses,
// so it cannot observe the seqlock protocol itself, which the torn-read checks do.
TEST(SharedMappingStress, ThreadsShareOneReader) {
  TempDir dir;
  const std::string path = dir.file("threads");
  cn::MappingPublisher pub(path);
  auto opened = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(opened.has_value());
  const cn::MappingReader& reader = *opened;
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> torn{0};
  std::atomic<std::uint64_t> copies{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 3; ++t) {
    readers.emplace_back([&] {
      while (!stop.load(std::memory_order_relaxed)) {
        const auto s = reader.read();
        if (!s || s->generation == 0) continue;
        copies.fetch_add(1, std::memory_order_relaxed);
        if (!consistent(*s) || s->generation != s->exchanges) {
          torn.fetch_add(1, std::memory_order_relaxed);
        }
      }
    });
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  std::uint64_t k = 1;
  while (std::chrono::steady_clock::now() < end) pub.publish(snapshot_for(k++));
  stop = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(torn.load(), 0u);
  EXPECT_GT(copies.load(), 100u);
}

// ---- issue 13, fault 2: whom a reader trusts ------------------------------------------

namespace {

constexpr uid_t kNobody = 65534;

/// A valid, open mapping image written by hand at `path` (mode 0644, owned by us).
void write_image(const std::string& path, const std::string& image) {
  write_bytes(path, image);
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
}

::testing::AssertionResult refused(const std::string& path, const std::string& why,
                                   const cn::MappingReaderOptions& options = {}) {
  std::string error;
  if (cn::MappingReader::open(path, &error, options).has_value()) {
    return ::testing::AssertionFailure() << path << " was trusted";
  }
  if (error.find(path) == std::string::npos || error.find(why) == std::string::npos) {
    return ::testing::AssertionFailure()
           << "the message does not name '" << path << "' and '" << why << "': " << error;
  }
  return ::testing::AssertionSuccess() << error;
}

}  // namespace

// An impostor (another local user) creates the mapping first: a root reader read +3600 s,
// "synchronised" from it. Its file is not trusted, unless its uid is trusted explicitly.
TEST(SharedMappingTrust, FileOwnedByAnotherUserIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create a file owned by another uid";
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string path = dir.file("impostor");
  write_image(path, image);
  ASSERT_EQ(::chown(path.c_str(), kNobody, kNobody), 0);
  EXPECT_TRUE(refused(path, "owned by uid 65534, which is not trusted"));
  // The daemon's user, when it is trusted explicitly.
  cn::MappingReaderOptions daemon_user;
  daemon_user.trusted_uids = {kNobody};
  std::string error;
  auto reader = cn::MappingReader::open(path, &error, daemon_user);
  ASSERT_TRUE(reader.has_value()) << error;
  EXPECT_EQ(reader->read()->exchanges, 4u);
}

TEST(SharedMappingTrust, FileWritableByOthersIsRefused) {
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string path = dir.file("world-writable");
  write_image(path, image);
  ASSERT_EQ(::chmod(path.c_str(), 0666), 0);
  EXPECT_TRUE(refused(path, "mode 0666 is writable by group or others"));
  ASSERT_EQ(::chmod(path.c_str(), 0664), 0);
  EXPECT_TRUE(refused(path, "mode 0664"));
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  EXPECT_TRUE(cn::MappingReader::open(path, nullptr).has_value());
}

// A trusted file in a directory others can write is not trusted: they could replace it.
TEST(SharedMappingTrust, UnsafeDirectoriesAreRefused) {
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string sub = dir.file("open");
  ASSERT_EQ(::mkdir(sub.c_str(), 0755), 0);
  const std::string path = sub + "/mapping";
  write_image(path, image);
  ASSERT_TRUE(cn::MappingReader::open(path, nullptr).has_value());

  ASSERT_EQ(::chmod(sub.c_str(), 0777), 0);  // not sticky
  EXPECT_TRUE(refused(path, "directory '" + sub + "' (mode 0777) is writable by group or others"));
  ASSERT_EQ(::chmod(sub.c_str(), 0775), 0);
  EXPECT_TRUE(refused(path, "(mode 0775)"));
  // Sticky and owned by root, like /tmp: others cannot replace a trusted file there.
  ASSERT_EQ(::chmod(sub.c_str(), 01777), 0);
  if (::geteuid() == 0) {
    EXPECT_TRUE(cn::MappingReader::open(path, nullptr).has_value());
  } else {
    EXPECT_TRUE(refused(path, "writable by group or others"));
  }
  ASSERT_EQ(::chmod(sub.c_str(), 0755), 0);

  // An ancestor further up counts as well, and the path is resolved first.
  const std::string deep = sub + "/deeper";
  ASSERT_EQ(::mkdir(deep.c_str(), 0755), 0);
  write_image(deep + "/mapping", image);
  ASSERT_EQ(::chmod(sub.c_str(), 0757), 0);
  EXPECT_TRUE(refused(deep + "/mapping", "directory '" + sub + "' (mode 0757)"));
  const std::string via_link = dir.file("link-to-deeper");
  ASSERT_EQ(::symlink(deep.c_str(), via_link.c_str()), 0);
  EXPECT_TRUE(refused(via_link + "/mapping", "directory '" + sub + "'"));
  ASSERT_EQ(::chmod(sub.c_str(), 0755), 0);
  EXPECT_TRUE(cn::MappingReader::open(via_link + "/mapping", nullptr).has_value());

  if (::geteuid() == 0) {
    ASSERT_EQ(::chown(sub.c_str(), kNobody, kNobody), 0);
    EXPECT_TRUE(refused(path, "directory '" + sub + "' is owned by uid 65534"));
  }
}

// A hard link (another user may link a trusted file into a directory of theirs, and it
// keeps the file's owner and mode) and a symbolic link as the final component.
TEST(SharedMappingTrust, LinksAreRefused) {
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string path = dir.file("mapping");
  write_image(path, image);
  const std::string hard = dir.file("hard-link");
  ASSERT_EQ(::link(path.c_str(), hard.c_str()), 0);
  EXPECT_TRUE(refused(hard, "has 2 hard links"));
  EXPECT_TRUE(refused(path, "has 2 hard links"));
  ASSERT_EQ(::unlink(hard.c_str()), 0);
  ASSERT_TRUE(cn::MappingReader::open(path, nullptr).has_value());
  const std::string soft = dir.file("symlink");
  ASSERT_EQ(::symlink(path.c_str(), soft.c_str()), 0);
  EXPECT_TRUE(refused(soft, "symbolic link"));
}

// ---- issue 13, fault 2: where the daemon may publish ----------------------------------

TEST(SharedMappingTrust, PublisherCreatesItsDirectory) {
  TempDir dir;
  const std::string sub = dir.file("run-chronoscan");
  const mode_t old_mask = ::umask(077);
  {
    cn::MappingPublisher pub(sub + "/sync.mapping");
    ::umask(old_mask);
    struct stat st {};
    ASSERT_EQ(::stat(sub.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, 0755u);  // readers of other users can reach the file
    EXPECT_EQ(st.st_uid, ::geteuid());
    pub.publish(snapshot_for(6));
    auto reader = cn::MappingReader::open(sub + "/sync.mapping", nullptr);
    ASSERT_TRUE(reader.has_value());
    EXPECT_EQ(reader->read()->exchanges, 6u);
  }
  ::umask(old_mask);
}

TEST(SharedMappingTrust, PublisherRefusesAnUnsafeDirectory) {
  TempDir dir;
  const std::string sub = dir.file("shared");
  ASSERT_EQ(::mkdir(sub.c_str(), 0755), 0);
  auto refuses = [&](const std::string& why) {
    try {
      cn::MappingPublisher pub(sub + "/sync.mapping");
      ADD_FAILURE() << "published in " << sub;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("directory '" + sub + "'"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(sub + "/sync.mapping"));
  };
  ASSERT_EQ(::chmod(sub.c_str(), 0777), 0);
  refuses("writable by group or others");
  // Sticky (like /tmp and /dev/shm): others still can create the name first.
  ASSERT_EQ(::chmod(sub.c_str(), 01777), 0);
  refuses("anyone can create the name there first");
  ASSERT_EQ(::chmod(sub.c_str(), 0775), 0);
  refuses("(mode 0775)");
  if (::geteuid() == 0) {
    ASSERT_EQ(::chmod(sub.c_str(), 0755), 0);
    ASSERT_EQ(::chown(sub.c_str(), kNobody, kNobody), 0);
    refuses("owned by uid 65534");
  }
}

// The daemon-side denial of service: another user's junk at the old fixed name, or in a
// shared directory, does not stop a publisher in its own directory.
TEST(SharedMappingTrust, OtherUsersJunkElsewhereDoesNotMatter) {
  TempDir dir;
  const std::string junk_dir = dir.file("tmp");
  ASSERT_EQ(::mkdir(junk_dir.c_str(), 0755), 0);
  ASSERT_EQ(::chmod(junk_dir.c_str(), 01777), 0);
  write_bytes(junk_dir + "/sync.mapping", "squatted\n");
  if (::geteuid() == 0) {
    ASSERT_EQ(::chown((junk_dir + "/sync.mapping").c_str(), kNobody, kNobody), 0);
  }
  const std::string own = dir.file("own");
  cn::MappingPublisher pub(own + "/sync.mapping");
  pub.publish(snapshot_for(12));
  auto reader = cn::MappingReader::open(own + "/sync.mapping", nullptr);
  ASSERT_TRUE(reader.has_value());
  EXPECT_EQ(reader->read()->exchanges, 12u);
}

// ---- issue 13, fault 3: heartbeat and holdover ----------------------------------------

TEST(SharedMappingHeartbeat, PublishAndHeartbeatStoreTheRawClock) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  const std::int64_t t0 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  cn::MappingPublisher pub(path);
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  auto s = reader->read();
  ASSERT_TRUE(s.has_value());
  const std::int64_t t1 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  EXPECT_GE(s->heartbeat_raw_ns, t0);  // the constructor's snapshot is a heartbeat too
  EXPECT_LE(s->heartbeat_raw_ns, t1);

  cn::MappingSnapshot in = snapshot_for(2);
  in.heartbeat_raw_ns = 42;  // ignored by publish()
  pub.publish(in);
  const std::int64_t t2 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  s = reader->read();
  ASSERT_TRUE(s.has_value());
  EXPECT_GE(s->heartbeat_raw_ns, t1);
  EXPECT_LE(s->heartbeat_raw_ns, t2);
  const std::uint64_t generation = s->generation;

  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const std::int64_t t3 = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  pub.heartbeat();
  s = reader->read();
  ASSERT_TRUE(s.has_value());
  EXPECT_GE(s->heartbeat_raw_ns, t3);
  EXPECT_EQ(s->generation, generation);  // the snapshot itself is unchanged
  EXPECT_TRUE(consistent(*s));
}

// effective_status is a pure function: synthetic times, no sleeping.
TEST(SharedMappingHeartbeat, EffectiveStatus) {
  cn::MappingSnapshot s;
  s.valid = true;
  s.status = cs::SyncStatus::kSynchronised;
  s.updated_local_ns = 1'000'000'000'000;
  s.heartbeat_raw_ns = 5'000'000'000'000;
  s.holdover_after_ns = 3'000'000'000;
  const std::int64_t local = s.updated_local_ns;
  const std::int64_t raw = s.heartbeat_raw_ns;
  using cs::SyncStatus;
  EXPECT_EQ(cn::effective_status(s, local, raw), SyncStatus::kSynchronised);
  // No exchange used for holdover_after_ns (local clock), the writer alive.
  EXPECT_EQ(cn::effective_status(s, local + 3'000'000'000, raw), SyncStatus::kSynchronised);
  EXPECT_EQ(cn::effective_status(s, local + 3'000'000'001, raw), SyncStatus::kHoldover);
  // The writer's heartbeat stopped (raw clock), the last exchange recent.
  EXPECT_EQ(cn::effective_status(s, local, raw + cn::kWriterTimeoutNs), SyncStatus::kSynchronised);
  EXPECT_EQ(cn::effective_status(s, local, raw + cn::kWriterTimeoutNs + 1), SyncStatus::kHoldover);
  // Other published states become holdover as well; nothing valid stays unsynchronised.
  s.status = cs::SyncStatus::kConverging;
  EXPECT_EQ(cn::effective_status(s, local, raw), SyncStatus::kConverging);
  EXPECT_EQ(cn::effective_status(s, local, raw + 3'000'000'000), SyncStatus::kHoldover);
  s.valid = false;
  EXPECT_EQ(cn::effective_status(s, local, raw + 3'000'000'000), SyncStatus::kUnsynchronised);
  s.valid = true;
  // holdover_after_ns 0: no age limit; heartbeat_raw_ns 0: no heartbeat known (in-process).
  s.holdover_after_ns = 0;
  EXPECT_EQ(cn::effective_status(s, local + 1'000'000'000'000, raw), SyncStatus::kConverging);
  s.heartbeat_raw_ns = 0;
  EXPECT_EQ(cn::effective_status(s, local, raw), SyncStatus::kConverging);
}

// ---- issue 13, fault 5: a writer that died mid-write ----------------------------------

// Before the fix every read() of such a mapping spun 31 times and called sched_yield 96
// times (~130 us) until the daemon was restarted; now only the first read does.
TEST(SharedMapping, OddSequenceFailsFastUntilItChanges) {
  TempDir dir;
  const std::string image = valid_image(dir);
  const std::string path = dir.file("crashed-mid-write");
  write_bytes(path, image);
  patch_word(path, 48, word_at(image, 48) + 1);  // the sequence left odd
  auto reader = cn::MappingReader::open(path, nullptr);
  ASSERT_TRUE(reader.has_value());
  EXPECT_EQ(reader->retries(), 0u);
  EXPECT_FALSE(reader->read().has_value());
  const std::uint64_t first = reader->retries();
  EXPECT_GT(first, 0u);  // the bounded retries, once
  for (int i = 0; i < 1000; ++i) EXPECT_FALSE(reader->read().has_value());
  EXPECT_EQ(reader->retries(), first);  // no retry (no spin, no sched_yield) since
  // A moved reader keeps what it learnt.
  cn::MappingReader moved = std::move(*reader);
  EXPECT_FALSE(moved.read().has_value());
  EXPECT_EQ(moved.retries(), first);

  // A new writer takes the object over (clearing the odd sequence): reads work again.
  cn::MappingPublisher pub(path);
  EXPECT_FALSE(pub.created());
  pub.publish(snapshot_for(30));
  const auto s = moved.read();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->exchanges, 30u);
  EXPECT_EQ(moved.retries(), first);
}
