// Crash-safe file output.
//
// Every writer here follows the same pattern: the data goes to a temporary in the same
// directory as the target, is flushed and fsync()ed, and only then renamed over the
// target. rename(2) within one file system is atomic, so a reader (or a rerun after a
// crash or a full disk) sees either the complete old file or the complete new one, never
// a truncated mix. On any failure the temporary is removed and the target is untouched.
//
// Notes that apply to all of them:
//  - The target directory must exist; nothing creates parent directories.
//  - If the target is a symbolic link, the link itself is replaced by a regular file.
//  - An existing target's permission bits are carried over to the new file (best effort);
//    a new file gets 0666 minus the umask. Ownership is not preserved.
//  - After the rename the containing directory is fsync()ed too (best effort: some file
//    systems refuse directory fsync, which is not reported).
#pragma once

#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace chronoscan::common {

/// Replaces `path` with `contents` atomically (temporary `<path>.tmp.<pid>.<n>`, fsync,
/// rename). Throws std::runtime_error naming the path and the OS error on any failure,
/// after removing the temporary; `path` is then left exactly as it was.
void write_file_atomically(const std::string& path, std::string_view contents);

/// The whole content of `path`. Throws std::runtime_error naming the path and the OS
/// error if it cannot be opened or read (e.g. it does not exist or is a directory).
std::string read_file(const std::string& path);

/// read_file() for a parser with its own error type: a read failure is rethrown as `Error`
/// (constructed from the message), so a caller catches one type for a file it cannot read
/// and a file it cannot parse.
template <class Error>
std::string read_file_as(const std::string& path) {
  try {
    return read_file(path);
  } catch (const std::runtime_error& e) {
    throw Error(e.what());
  }
}

/// Streaming counterpart of write_file_atomically():
///
///   AtomicFileWriter out(path);
///   out.stream() << ...;
///   out.commit();  // nothing is visible at `path` before this returns
///
/// If the writer is destroyed without a successful commit() (an exception unwound past
/// it, or commit() itself failed) the temporary is removed and `path` is untouched.
class AtomicFileWriter {
 public:
  /// Creates the temporary next to `path`; throws std::runtime_error if it cannot.
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();

  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  /// A moved-from writer owns nothing; only destroying or assigning to it is allowed.
  AtomicFileWriter(AtomicFileWriter&&) noexcept;
  /// Discards this writer's own uncommitted temporary first.
  AtomicFileWriter& operator=(AtomicFileWriter&&) noexcept;

  /// The stream writing into the temporary (buffered; binary, no newline translation).
  /// Throws std::invalid_argument after commit() or on a moved-from writer.
  std::ostream& stream();

  /// Flushes, checks the stream state, fsyncs, closes and renames the temporary over the
  /// target. Throws std::runtime_error (naming the path and the OS error) on failure,
  /// having removed the temporary; std::invalid_argument if called a second time.
  void commit();

  /// The final path given to the constructor.
  const std::string& path() const;
  /// Where the data is staged until commit() (empty once committed or discarded).
  const std::string& temporary_path() const;
  bool committed() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Replaces a whole output directory at once:
///
///   StagedDirectory out("results/run1");
///   write_file_atomically(out.path("summary.json"), ...);
///   out.commit();
///
/// The constructor creates the sibling `<final_dir>.staging.<pid>` (removing a stale one
/// left by an earlier process with the same pid). commit() renames an existing final_dir
/// to `<final_dir>.old.<pid>`, renames the staging directory to final_dir and then deletes
/// the old tree. Between the two renames final_dir briefly does not exist; it is never
/// half-written. Destroying an uncommitted StagedDirectory deletes the staging tree and
/// leaves final_dir untouched.
class StagedDirectory {
 public:
  /// Throws std::invalid_argument for an empty final_dir, "/", or one whose last
  /// component is "." or ".."; also if another live StagedDirectory in this process uses
  /// the same staging path. Throws std::runtime_error if the staging directory cannot be
  /// created (e.g. the parent directory does not exist).
  explicit StagedDirectory(std::string final_dir);
  ~StagedDirectory();

  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;

  /// `file` (a relative path such as "a.csv" or "plots/b.svg") inside the staging
  /// directory. Sub-directories are not created. Throws std::invalid_argument for an
  /// empty or absolute `file` or one with a ".." component.
  std::string path(std::string_view file) const;

  /// Swaps the staging directory into place (see the class comment). Throws
  /// std::runtime_error naming the paths and the OS error if a rename fails (the previous
  /// final_dir is restored when possible) or if final_dir exists but is not a directory;
  /// std::invalid_argument if already committed. Failing to delete the old tree after a
  /// successful swap is not reported: the new contents are in place either way.
  void commit();

  /// final_dir as given, without trailing slashes.
  const std::string& final_dir() const { return final_dir_; }
  const std::string& staging_dir() const { return staging_dir_; }
  bool committed() const { return committed_; }

 private:
  std::string final_dir_;
  std::string staging_dir_;
  bool committed_ = false;
};

}  // namespace chronoscan::common
