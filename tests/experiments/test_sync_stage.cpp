// Stage 1 of the demo as a library call: its report, its summary and its files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/sync_stage.hpp"

namespace fs = std::filesystem;
namespace ex = chronoscan::experiments;

TEST(SyncStage, ReportsTheTableAndWritesItsFiles) {
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-sync-stage-" + std::to_string(::getpid()));
  fs::remove_all(out);
  {
    chronoscan::common::StagedDirectory dir(out.string());
    ex::SyncStageOptions o;  // the demo's seed
    const ex::StageReport r = ex::run_sync_stage(o, dir);
    EXPECT_TRUE(r.ran);
    EXPECT_EQ(r.text.rfind("== Stage 1: clock synchronisation", 0), 0u) << r.text;
    EXPECT_NE(r.text.find("ticsync+"), std::string::npos);
    EXPECT_NE(r.text.find("TICSync+ detections:"), std::string::npos);
    ASSERT_EQ(r.summary["estimators"].size(), 7u);
    EXPECT_EQ(r.summary["estimators"][0]["estimator"], "ticsync+");
    EXPECT_EQ(r.summary["scenario"]["seed"], ex::kDemoSeed);
    EXPECT_EQ(r.summary["ticsync_plus_detections"].size(), 2u);
    dir.commit();
  }
  for (const char* f : {"sync_exchanges.csv", "sync_truth.csv", "sync_ticsync_estimates.csv",
                        "sync_corridor.svg", "sync_error.svg"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  fs::remove_all(out);
}
