// Running the chronoscan executable from a test: a shell command line's stdout (stderr
// joined where the command says 2>&1) and exit status, and reading a file whole.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace chronoscan::testing {

struct CliRun {
  int status = -1;  ///< exit status; -1 if it did not exit normally
  std::string out;  ///< what it printed
};

/// Runs a shell command line; its stdout and exit status.
inline CliRun run_shell(const std::string& command) {
  CliRun r;
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

/// Runs `executable` with `args` (a shell-quoted string) in `dir`; stderr joins stdout.
inline CliRun run_in(const std::string& executable, const std::string& args,
                     const std::filesystem::path& dir) {
  return run_shell("cd '" + dir.string() + "' && '" + executable + "' " + args + " 2>&1");
}

/// The whole file ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace chronoscan::testing
