#include "chronoscan/common/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <set>
#include <stdexcept>
#include <streambuf>
#include <system_error>
#include <utility>
#include <vector>

#include "chronoscan/common/os_error.hpp"

namespace chronoscan::common {

namespace fs = std::filesystem;

namespace {

std::string in_quotes(const std::string& path) { return "'" + path + "'"; }

[[noreturn]] void throw_os_error(const char* who, const std::string& what, int err) {
  throw std::runtime_error(std::string(who) + ": " + what + ": " + os_error(err));
}

/// Writes all of [data, data + size) to fd; 0 on success, else the errno.
int write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return 0;
}

std::string parent_directory(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

/// Best effort: makes a completed rename durable. Errors are deliberately ignored (some
/// file systems reject fsync on directories); the rename itself has already happened.
void sync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  (void)::close(fd);
}

std::atomic<unsigned long> g_temp_counter{0};

/// An open temporary file that is unlinked on destruction unless released.
class TempFile {
 public:
  TempFile(const char* who, const std::string& target) {
    const std::string prefix = target + ".tmp." + std::to_string(::getpid()) + ".";
    for (int attempt = 0;; ++attempt) {
      name_ = prefix + std::to_string(g_temp_counter.fetch_add(1));
      fd_ = ::open(name_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
      if (fd_ >= 0) break;
      const int err = errno;
      if (err == EEXIST && attempt < 100) continue;  // a stale leftover: try the next name
      throw_os_error(
          who, "cannot create temporary " + in_quotes(name_) + " for " + in_quotes(target), err);
    }
    // Carry over the permission bits of a file being replaced.
    struct stat st {};
    if (::stat(target.c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
      (void)::fchmod(fd_, st.st_mode & 07777);
    }
  }
  ~TempFile() { discard(); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  int fd() const { return fd_; }
  const std::string& name() const { return name_; }

  /// fsync + close + rename over target; throws (after discarding) on failure.
  void commit(const char* who, const std::string& target) {
    if (::fsync(fd_) != 0)
      fail(who, "cannot fsync " + in_quotes(name_) + " for " + in_quotes(target));
    const int fd = std::exchange(fd_, -1);
    if (::close(fd) != 0)
      fail(who, "cannot close " + in_quotes(name_) + " for " + in_quotes(target));
    if (::rename(name_.c_str(), target.c_str()) != 0) {
      fail(who, "cannot rename " + in_quotes(name_) + " to " + in_quotes(target));
    }
    name_.clear();
    sync_directory(parent_directory(target));
  }

  /// Closes and unlinks the temporary; never throws. Idempotent.
  void discard() noexcept {
    if (fd_ >= 0) (void)::close(std::exchange(fd_, -1));
    if (!name_.empty()) {
      (void)::unlink(name_.c_str());
      name_.clear();
    }
  }

  /// Discards, then throws with errno as it was on entry.
  [[noreturn]] void fail(const char* who, const std::string& what) {
    const int err = errno;
    discard();
    throw_os_error(who, what, err);
  }

 private:
  int fd_ = -1;
  std::string name_;
};

/// An output stream buffer over a file descriptor that remembers the first write error.
class FdStreamBuf : public std::streambuf {
 public:
  explicit FdStreamBuf(int fd) : fd_(fd), buffer_(kBufferSize) {
    setp(buffer_.data(), buffer_.data() + buffer_.size());
  }
  /// The errno of the first failed write, 0 if none.
  int error() const { return error_; }
  /// Called before the descriptor is closed: later writes fail instead of reaching a
  /// descriptor number that may have been reused by then.
  void detach() {
    fd_ = -1;
    setp(buffer_.data(), buffer_.data() + buffer_.size());
  }

 protected:
  int_type overflow(int_type ch) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }

  std::streamsize xsputn(const char* s, std::streamsize n) override {
    const auto room = static_cast<std::streamsize>(epptr() - pptr());
    if (n <= room) {
      std::memcpy(pptr(), s, static_cast<std::size_t>(n));
      pbump(static_cast<int>(n));
      return n;
    }
    if (!drain()) return 0;
    if (n < static_cast<std::streamsize>(buffer_.size())) {
      std::memcpy(pptr(), s, static_cast<std::size_t>(n));
      pbump(static_cast<int>(n));
      return n;
    }
    return record(write_all(fd_, s, static_cast<std::size_t>(n))) ? n : 0;
  }

  int sync() override { return drain() ? 0 : -1; }

 private:
  static constexpr std::size_t kBufferSize = 64 * 1024;

  bool drain() {
    if (fd_ < 0) record(EBADF);
    if (error_ != 0) return false;
    const auto pending = static_cast<std::size_t>(pptr() - pbase());
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return record(write_all(fd_, buffer_.data(), pending));
  }

  bool record(int err) {
    if (err != 0 && error_ == 0) error_ = err;
    return error_ == 0;
  }

  int fd_;
  int error_ = 0;
  std::vector<char> buffer_;
};

}  // namespace

// ---- write_file_atomically / read_file ---------------------------------------------

void write_file_atomically(const std::string& path, std::string_view contents) {
  static constexpr const char* kWho = "write_file_atomically";
  TempFile tmp(kWho, path);
  const int err = write_all(tmp.fd(), contents.data(), contents.size());
  if (err != 0) {
    errno = err;
    tmp.fail(kWho, "cannot write " + in_quotes(tmp.name()) + " for " + in_quotes(path));
  }
  tmp.commit(kWho, path);
}

std::string read_file(const std::string& path) {
  static constexpr const char* kWho = "read_file";
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw_os_error(kWho, "cannot open " + in_quotes(path), errno);
  std::string out;
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    out.reserve(static_cast<std::size_t>(st.st_size));
  }
  char chunk[64 * 1024];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      (void)::close(fd);
      throw_os_error(kWho, "cannot read " + in_quotes(path), err);
    }
    out.append(chunk, static_cast<std::size_t>(n));
  }
  (void)::close(fd);
  return out;
}

// ---- AtomicFileWriter --------------------------------------------------------------

namespace {
constexpr const char* kWriterWho = "AtomicFileWriter";
}  // namespace

struct AtomicFileWriter::Impl {
  explicit Impl(std::string target)
      : path(std::move(target)), tmp(kWriterWho, path), buf(tmp.fd()), out(&buf) {}

  std::string path;
  TempFile tmp;
  FdStreamBuf buf;
  std::ostream out;
  bool committed = false;
};

AtomicFileWriter::AtomicFileWriter(std::string path)
    : impl_(std::make_unique<Impl>(std::move(path))) {}

AtomicFileWriter::~AtomicFileWriter() = default;  // ~TempFile discards an uncommitted file
AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&&) noexcept = default;
AtomicFileWriter& AtomicFileWriter::operator=(AtomicFileWriter&&) noexcept = default;

std::ostream& AtomicFileWriter::stream() {
  if (!impl_) throw std::invalid_argument("AtomicFileWriter::stream: moved-from writer");
  if (impl_->committed || impl_->tmp.name().empty()) {
    throw std::invalid_argument("AtomicFileWriter::stream: " + in_quotes(impl_->path) +
                                " is already committed (or its commit failed)");
  }
  return impl_->out;
}

void AtomicFileWriter::commit() {
  if (!impl_) throw std::invalid_argument("AtomicFileWriter::commit: moved-from writer");
  Impl& s = *impl_;
  if (s.committed) {
    throw std::invalid_argument("AtomicFileWriter::commit: " + in_quotes(s.path) +
                                " is already committed");
  }
  if (s.tmp.name().empty()) {
    throw std::invalid_argument("AtomicFileWriter::commit: an earlier commit of " +
                                in_quotes(s.path) + " failed");
  }
  s.out.flush();
  const bool good = s.out.good();
  const int write_error = s.buf.error();
  s.buf.detach();
  if (!good) {
    // A failed write leaves its errno in the buffer; a stream that went bad for another
    // reason (e.g. a throwing operator<<) is reported as an I/O error.
    errno = write_error != 0 ? write_error : EIO;
    s.tmp.fail(kWriterWho, "cannot write " + in_quotes(s.tmp.name()) + " for " + in_quotes(s.path));
  }
  s.tmp.commit(kWriterWho, s.path);
  s.committed = true;
}

const std::string& AtomicFileWriter::path() const {
  static const std::string kEmpty;
  return impl_ ? impl_->path : kEmpty;
}

const std::string& AtomicFileWriter::temporary_path() const {
  static const std::string kEmpty;
  return impl_ ? impl_->tmp.name() : kEmpty;
}

bool AtomicFileWriter::committed() const { return impl_ && impl_->committed; }

// ---- StagedDirectory ---------------------------------------------------------------

namespace {

constexpr const char* kStagedWho = "StagedDirectory";

std::mutex g_staging_mutex;
std::set<std::string>& live_staging_dirs() {
  static std::set<std::string> dirs;
  return dirs;
}

std::string last_component(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

[[noreturn]] void throw_fs_error(const std::string& what, const std::error_code& ec) {
  // error_code::message() of the system category is the strerror text.
  throw std::runtime_error(std::string(kStagedWho) + ": " + what + ": " + ec.message());
}

void unregister_staging(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(g_staging_mutex);
  live_staging_dirs().erase(dir);
}

}  // namespace

StagedDirectory::StagedDirectory(std::string final_dir) : final_dir_(std::move(final_dir)) {
  while (final_dir_.size() > 1 && final_dir_.back() == '/') final_dir_.pop_back();
  const std::string last = last_component(final_dir_);
  if (final_dir_.empty() || final_dir_ == "/" || last == "." || last == "..") {
    throw std::invalid_argument(std::string(kStagedWho) + ": refusing to replace " +
                                in_quotes(final_dir_));
  }
  staging_dir_ = final_dir_ + ".staging." + std::to_string(::getpid());
  {
    const std::lock_guard<std::mutex> lock(g_staging_mutex);
    if (!live_staging_dirs().insert(staging_dir_).second) {
      throw std::invalid_argument(std::string(kStagedWho) + ": " + in_quotes(staging_dir_) +
                                  " is already in use by this process");
    }
  }
  std::error_code ec;
  fs::remove_all(staging_dir_, ec);  // stale leftover of a crashed run with the same pid
  if (!fs::create_directory(staging_dir_, ec) || ec) {
    unregister_staging(staging_dir_);
    if (!ec) ec = std::make_error_code(std::errc::file_exists);
    throw_fs_error("cannot create staging directory " + in_quotes(staging_dir_) + " for " +
                       in_quotes(final_dir_),
                   ec);
  }
}

StagedDirectory::~StagedDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_dir_, ec);
  unregister_staging(staging_dir_);
}

std::string StagedDirectory::path(std::string_view file) const {
  bool escapes = false;
  std::size_t begin = 0;
  while (begin <= file.size()) {
    const auto end = std::min(file.find('/', begin), file.size());
    if (file.substr(begin, end - begin) == "..") escapes = true;
    begin = end + 1;
  }
  if (file.empty() || file.front() == '/' || escapes) {
    throw std::invalid_argument(std::string(kStagedWho) +
                                "::path: " + in_quotes(std::string(file)) +
                                " is not a relative path inside the directory");
  }
  return staging_dir_ + "/" + std::string(file);
}

void StagedDirectory::commit() {
  if (committed_) {
    throw std::invalid_argument(std::string(kStagedWho) + "::commit: " + in_quotes(final_dir_) +
                                " is already committed");
  }
  std::error_code ec;
  const fs::file_status st = fs::status(final_dir_, ec);
  const bool final_exists = fs::exists(st);
  if (final_exists && !fs::is_directory(st)) {
    throw_fs_error(in_quotes(final_dir_) + " exists and is not a directory",
                   std::make_error_code(std::errc::not_a_directory));
  }

  const std::string old_dir = final_dir_ + ".old." + std::to_string(::getpid());
  if (final_exists) {
    fs::remove_all(old_dir, ec);  // stale leftover of a crashed run with the same pid
    fs::rename(final_dir_, old_dir, ec);
    if (ec)
      throw_fs_error("cannot rename " + in_quotes(final_dir_) + " to " + in_quotes(old_dir), ec);
  }
  fs::rename(staging_dir_, final_dir_, ec);
  if (ec) {
    const std::error_code cause = ec;
    if (final_exists) fs::rename(old_dir, final_dir_, ec);  // put the previous one back
    throw_fs_error("cannot rename " + in_quotes(staging_dir_) + " to " + in_quotes(final_dir_),
                   cause);
  }
  committed_ = true;
  unregister_staging(staging_dir_);
  sync_directory(parent_directory(final_dir_));
  if (final_exists) fs::remove_all(old_dir, ec);
}

}  // namespace chronoscan::common
