#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "chronoscan/common/param_file.hpp"

namespace cc = chronoscan::common;
namespace fs = std::filesystem;

namespace {

class ParamFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("chronoscan-param-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& text) {
    const std::string path = (dir_ / "params.json").string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  /// The message read_param_file throws for a file with `text`.
  std::string error_for(const std::string& text) {
    const std::string path = write(text);
    try {
      cc::read_param_file(path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(no error)";
  }

  fs::path dir_;
};

}  // namespace

TEST_F(ParamFileTest, RoundTrip) {
  const cc::ParamTable t = {{"mrf2", {{"sigma_c", 12.5}, {"lambda_2nd", 0.1}}},
                            {"cv-fgs", {{"lambda", 1e-300}}}};
  const std::string path = write(cc::param_file_json(t));
  EXPECT_EQ(cc::read_param_file(path), t);
}

TEST_F(ParamFileTest, ParamsWrapperAndBareObject) {
  const cc::ParamTable want = {{"mrf2", {{"sigma_c", 3}}}};
  EXPECT_EQ(cc::read_param_file(write(R"({"params": {"mrf2": {"sigma_c": 3}}})")), want);
  EXPECT_EQ(cc::read_param_file(write(R"({"mrf2": {"sigma_c": 3}})")), want);
  EXPECT_TRUE(cc::read_param_file(write("{}")).empty());
}

TEST_F(ParamFileTest, ErrorsNameTheFileAndEntry) {
  const std::string path = (dir_ / "params.json").string();
  EXPECT_EQ(error_for(R"({"mrf2": {"sigma_c": "12"}})"),
            path + ": mrf2.sigma_c must be a finite number");
  // JSON has no non-finite numbers: an overflowing one is rejected by the JSON reader.
  const std::string huge = error_for(R"({"mrf2": {"sigma_c": 1e999}})");
  EXPECT_EQ(huge.rfind(path + ": not JSON: ", 0), 0u) << huge;
  EXPECT_NE(huge.find("1e999"), std::string::npos) << huge;
  EXPECT_EQ(error_for(R"({"mrf2": {"sigma_c": null}})"),
            path + ": mrf2.sigma_c must be a finite number");
  EXPECT_EQ(error_for(R"({"mrf2": 5})"), path + ": \"mrf2\" must be an object");
  EXPECT_EQ(error_for(R"([1, 2])"), path + ": expected an object of methods");
  EXPECT_EQ(error_for(R"({"params": 3})"), path + ": expected an object of methods");
  EXPECT_EQ(error_for("{not json").rfind(path + ": not JSON: ", 0), 0u);
}

TEST_F(ParamFileTest, MissingFile) {
  const std::string path = (dir_ / "absent.json").string();
  try {
    cc::read_param_file(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), path + ": cannot open");
  }
}
