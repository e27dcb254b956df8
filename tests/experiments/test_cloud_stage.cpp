// Stage 3 of the demo as a library call: a missing mesh skips it with the reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/cloud_stage.hpp"

namespace fs = std::filesystem;
namespace ex = chronoscan::experiments;

TEST(CloudStage, AMissingMeshSkipsTheStage) {
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-cloud-stage-" + std::to_string(::getpid()));
  fs::remove_all(out);
  {
    chronoscan::common::StagedDirectory dir(out.string());
    ex::CloudStageOptions o;
    o.mesh = (out.parent_path() / "no-such-bunny.off").string();
    const ex::StageReport r = ex::run_cloud_stage(o, dir);
    EXPECT_FALSE(r.ran);
    EXPECT_EQ(r.text.rfind("\n== Stage 3: surface reconstruction", 0), 0u) << r.text;
    EXPECT_NE(r.text.find("skipped: "), std::string::npos) << r.text;
    EXPECT_NE(r.summary["skipped"].get<std::string>().find("no-such-bunny.off"), std::string::npos);
  }
  fs::remove_all(out);
}
