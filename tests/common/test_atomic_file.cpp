#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

#include "chronoscan/common/atomic_file.hpp"

namespace cc = chronoscan::common;
namespace fs = std::filesystem;

namespace {

/// A fresh, empty directory per test, removed afterwards.
class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("chronoscan-" + std::string(info->test_suite_name()) + "-" + info->name() + "-" +
            std::to_string(::getpid()) + "-" + std::to_string(rd()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string at(const std::string& name) const { return (dir_ / name).string(); }

  /// Names of the entries directly in `d` (default: the test directory).
  std::set<std::string> entries(const fs::path& d = {}) const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(d.empty() ? dir_ : d)) {
      names.insert(e.path().filename().string());
    }
    return names;
  }

  fs::path dir_;
};

std::string binary_blob(std::size_t n) {
  std::string s(n, '\0');
  std::mt19937 rng(42);
  for (auto& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

template <class F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected std::runtime_error";
  return {};
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

}  // namespace

TEST_F(AtomicFileTest, RoundTripsContents) {
  const std::string path = at("data.bin");
  const std::string small = "hello\nworld\n";
  cc::write_file_atomically(path, small);
  EXPECT_EQ(cc::read_file(path), small);

  const std::string big = binary_blob(3 * 1024 * 1024 + 17);  // NULs, > any buffer
  cc::write_file_atomically(path, big);
  EXPECT_EQ(cc::read_file(path), big);

  cc::write_file_atomically(path, "");
  EXPECT_EQ(cc::read_file(path), "");
  EXPECT_EQ(entries(), std::set<std::string>{"data.bin"});
}

TEST_F(AtomicFileTest, OverwritesExistingFileAndKeepsItsMode) {
  const std::string path = at("out.txt");
  cc::write_file_atomically(path, std::string(10000, 'a'));
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  cc::write_file_atomically(path, "short");
  EXPECT_EQ(cc::read_file(path), "short");
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(entries(), std::set<std::string>{"out.txt"});
}

TEST_F(AtomicFileTest, MissingDirectoryThrowsNamingPath) {
  const std::string path = at("no/such/dir/file.txt");
  const std::string msg = thrown_message([&] { cc::write_file_atomically(path, "x"); });
  EXPECT_TRUE(contains(msg, path)) << msg;
  EXPECT_TRUE(contains(msg, "No such file or directory")) << msg;
  EXPECT_TRUE(entries().empty());
}

TEST_F(AtomicFileTest, PathIsDirectoryThrowsAndLeavesNoTemporary) {
  const std::string path = at("target");
  fs::create_directory(path);
  cc::write_file_atomically(at("target/keep.txt"), "kept");
  const std::string msg = thrown_message([&] { cc::write_file_atomically(path, "x"); });
  EXPECT_TRUE(contains(msg, "'" + path + "'")) << msg;
  EXPECT_EQ(entries(), std::set<std::string>{"target"});
  EXPECT_TRUE(fs::is_directory(path));
  EXPECT_EQ(cc::read_file(at("target/keep.txt")), "kept");
}

TEST_F(AtomicFileTest, ReadFileFailuresNamePath) {
  const std::string missing = at("missing.txt");
  std::string msg = thrown_message([&] { cc::read_file(missing); });
  EXPECT_TRUE(contains(msg, missing)) << msg;
  EXPECT_TRUE(contains(msg, "No such file or directory")) << msg;

  msg = thrown_message([&] { cc::read_file(dir_.string()); });
  EXPECT_TRUE(contains(msg, dir_.string())) << msg;
  EXPECT_TRUE(contains(msg, "Is a directory")) << msg;
}

TEST_F(AtomicFileTest, WriterCommitPublishesStreamedContents) {
  const std::string path = at("stream.csv");
  cc::write_file_atomically(path, "old contents");
  std::string expected;
  {
    cc::AtomicFileWriter writer(path);
    EXPECT_EQ(writer.path(), path);
    EXPECT_TRUE(fs::exists(writer.temporary_path()));
    for (int i = 0; i < 100000; ++i) {
      writer.stream() << i << ',' << i * 0.5 << '\n';
      expected += std::to_string(i) + ',';
      expected += (i % 2 ? std::to_string(i / 2) + ".5" : std::to_string(i / 2));
      expected += '\n';
    }
    writer.stream().write(expected.data(), 0);
    EXPECT_EQ(cc::read_file(path), "old contents");  // nothing visible before commit
    writer.commit();
    EXPECT_TRUE(writer.committed());
    EXPECT_THROW(writer.commit(), std::invalid_argument);
    EXPECT_THROW(writer.stream(), std::invalid_argument);
  }
  EXPECT_EQ(cc::read_file(path), expected);
  EXPECT_EQ(entries(), std::set<std::string>{"stream.csv"});
}

TEST_F(AtomicFileTest, WriterWithoutCommitLeavesNothing) {
  const std::string path = at("never.txt");
  {
    cc::AtomicFileWriter writer(path);
    writer.stream() << std::string(200000, 'z');  // some of it reached the temporary
    EXPECT_FALSE(entries().empty());
  }
  EXPECT_TRUE(entries().empty());

  // An existing file survives an abandoned rewrite untouched.
  cc::write_file_atomically(path, "original");
  {
    cc::AtomicFileWriter writer(path);
    writer.stream() << "replacement";
  }
  EXPECT_EQ(cc::read_file(path), "original");
  EXPECT_EQ(entries(), std::set<std::string>{"never.txt"});
}

TEST_F(AtomicFileTest, WriterMoveTransfersOwnership) {
  const std::string path = at("moved.txt");
  cc::AtomicFileWriter a(path);
  a.stream() << "moved";
  cc::AtomicFileWriter b(std::move(a));
  EXPECT_THROW(a.stream(), std::invalid_argument);  // NOLINT(bugprone-use-after-move)
  b.commit();
  EXPECT_EQ(cc::read_file(path), "moved");

  cc::AtomicFileWriter c(at("discarded.txt"));
  c = cc::AtomicFileWriter(at("kept.txt"));  // drops discarded.txt's temporary
  c.commit();
  EXPECT_EQ(entries(), (std::set<std::string>{"kept.txt", "moved.txt"}));
}

TEST_F(AtomicFileTest, WriterFailuresThrowNamingPathAndCleanUp) {
  EXPECT_TRUE(contains(thrown_message([&] { cc::AtomicFileWriter w(at("nodir/f.txt")); }),
                       at("nodir/f.txt")));

  const std::string path = at("isdir");
  fs::create_directory(path);
  cc::AtomicFileWriter writer(path);
  writer.stream() << "data";
  const std::string msg = thrown_message([&] { writer.commit(); });
  EXPECT_TRUE(contains(msg, "'" + path + "'")) << msg;
  EXPECT_EQ(entries(), std::set<std::string>{"isdir"});
  EXPECT_TRUE(writer.temporary_path().empty());
  EXPECT_THROW(writer.commit(), std::invalid_argument);
}

TEST_F(AtomicFileTest, StagedDirectoryReplacesExistingDirectory) {
  const std::string final_dir = at("results");
  fs::create_directories(final_dir + "/sub");
  cc::write_file_atomically(final_dir + "/a.csv", "old a");
  cc::write_file_atomically(final_dir + "/stale.csv", "old stale");
  cc::write_file_atomically(final_dir + "/sub/deep.txt", "old deep");

  cc::StagedDirectory staged(final_dir + "/");  // trailing slash is ignored
  EXPECT_EQ(staged.final_dir(), final_dir);
  EXPECT_TRUE(fs::is_directory(staged.staging_dir()));
  cc::write_file_atomically(staged.path("a.csv"), "new a");
  fs::create_directory(staged.path("plots"));
  cc::write_file_atomically(staged.path("plots/b.svg"), "<svg/>");
  EXPECT_EQ(cc::read_file(final_dir + "/a.csv"), "old a");  // untouched until commit
  staged.commit();
  EXPECT_TRUE(staged.committed());
  EXPECT_THROW(staged.commit(), std::invalid_argument);

  EXPECT_EQ(entries(), std::set<std::string>{"results"});  // no .staging / .old left
  EXPECT_EQ(entries(final_dir), (std::set<std::string>{"a.csv", "plots"}));
  EXPECT_EQ(cc::read_file(final_dir + "/a.csv"), "new a");
  EXPECT_EQ(cc::read_file(final_dir + "/plots/b.svg"), "<svg/>");
}

TEST_F(AtomicFileTest, StagedDirectoryCreatesMissingFinalDirectory) {
  const std::string final_dir = at("fresh");
  {
    cc::StagedDirectory staged(final_dir);
    cc::write_file_atomically(staged.path("x.txt"), "x");
    staged.commit();
  }
  EXPECT_EQ(entries(), std::set<std::string>{"fresh"});
  EXPECT_EQ(cc::read_file(final_dir + "/x.txt"), "x");
}

TEST_F(AtomicFileTest, UncommittedStagedDirectoryLeavesOldUntouched) {
  const std::string final_dir = at("results");
  fs::create_directory(final_dir);
  cc::write_file_atomically(final_dir + "/a.csv", "old a");
  {
    cc::StagedDirectory staged(final_dir);
    cc::write_file_atomically(staged.path("a.csv"), "new a");
    cc::write_file_atomically(staged.path("b.csv"), "new b");
    // A second live StagedDirectory for the same target would share the staging path.
    EXPECT_THROW(cc::StagedDirectory again(final_dir), std::invalid_argument);
  }
  EXPECT_EQ(entries(), std::set<std::string>{"results"});
  EXPECT_EQ(entries(final_dir), std::set<std::string>{"a.csv"});
  EXPECT_EQ(cc::read_file(final_dir + "/a.csv"), "old a");
}

TEST_F(AtomicFileTest, StagedDirectoryRefusesDangerousTargets) {
  for (const char* bad : {"", "/", "//", ".", "./", "..", "../", "foo/..", "foo/."}) {
    EXPECT_THROW(cc::StagedDirectory{bad}, std::invalid_argument) << "'" << bad << "'";
  }
  cc::StagedDirectory staged(at("ok"));
  for (const char* bad : {"", "/etc/passwd", "../x", "a/../../x", ".."}) {
    EXPECT_THROW(staged.path(bad), std::invalid_argument) << "'" << bad << "'";
  }
  EXPECT_EQ(staged.path("a/b.txt"), staged.staging_dir() + "/a/b.txt");
}

TEST_F(AtomicFileTest, StagedDirectoryErrorsNamePaths) {
  const std::string orphan = at("no/parent/out");
  std::string msg = thrown_message([&] { cc::StagedDirectory staged(orphan); });
  EXPECT_TRUE(contains(msg, orphan)) << msg;
  EXPECT_TRUE(contains(msg, "No such file or directory")) << msg;

  const std::string file = at("plain.txt");
  cc::write_file_atomically(file, "not a directory");
  {
    cc::StagedDirectory staged(file);
    msg = thrown_message([&] { staged.commit(); });
    EXPECT_TRUE(contains(msg, file)) << msg;
  }
  EXPECT_EQ(cc::read_file(file), "not a directory");
  EXPECT_EQ(entries(), std::set<std::string>{"plain.txt"});
}
