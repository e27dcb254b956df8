// Expensive test inputs made once per build and shared by every test process: ctest runs
// each GoogleTest case in its own process, so a SetUpTestSuite() alone would remake them per
// case. The first process to take the lock makes the output; the others wait for it and
// reuse it. Outputs live beside the build's executables (bin/../test-cache/), keyed by the
// size and modification time of the executable that makes them, so a rebuilt CLI remakes
// them.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

namespace chronoscan::testing {

/// The directory holding `name`'s output, made by make(dir) (true = success) into a fresh
/// directory if no process has made it yet for this build of `maker_executable`. Empty path
/// if make() fails (it is retried by the next caller).
inline std::filesystem::path shared_output(
    const std::string& name, const std::string& maker_executable,
    const std::function<bool(const std::filesystem::path&)>& make) {
  namespace fs = std::filesystem;
  struct stat st {};
  if (::stat(maker_executable.c_str(), &st) != 0) return {};
  const fs::path root = fs::path(maker_executable).parent_path().parent_path() / "test-cache";
  fs::create_directories(root);
  const std::string key = name + "-" + std::to_string(st.st_size) + "-" +
                          std::to_string(st.st_mtim.tv_sec) + "." +
                          std::to_string(st.st_mtim.tv_nsec);
  const fs::path dir = root / key, done = root / (key + ".done");
  const int lock = ::open((root / (name + ".lock")).c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0) return {};
  ::flock(lock, LOCK_EX);
  fs::path result;
  if (fs::exists(done)) {
    result = dir;
  } else {
    std::error_code ec;
    fs::remove_all(dir, ec);
    fs::create_directories(dir);
    if (make(dir)) {
      std::ofstream(done) << "ok\n";
      result = dir;
    }
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  return result;
}

}  // namespace chronoscan::testing
