// Stage 7 of the demo as a library call on a short run: its report, its summary against the
// truth, its files, and its options' validation.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/correction_stage.hpp"

namespace fs = std::filesystem;
namespace ex = chronoscan::experiments;

TEST(CorrectionStage, ReportsTheTableAndWritesItsFiles) {
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-correction-stage-" + std::to_string(::getpid()));
  fs::remove_all(out);
  ex::CorrectionStageOptions o;
  o.seconds = 5;  // short: the demo's 20 s is for the figures
  o.seed = 5;
  SCOPED_TRACE("seed 5, 5 s");
  nlohmann::json s;
  {
    chronoscan::common::StagedDirectory dir(out.string());
    const ex::StageReport r = ex::run_correction_stage(o, dir);
    EXPECT_TRUE(r.ran);
    EXPECT_NE(r.text.find("== Stage 7: point clouds from a moving platform"), std::string::npos)
        << r.text;
    EXPECT_NE(r.text.find("true trajectory"), std::string::npos) << r.text;
    s = r.summary;
    dir.commit();
  }
  EXPECT_GE(s["subclouds"].get<int>(), 4) << s.dump(2);
  EXPECT_GT(s["planes_found"].get<int>(), 0);
  for (const char* m : {"odometry", "planes"})
    for (const char* f : {"roll_rms_deg", "pitch_rms_deg", "yaw_final_abs_deg", "surface_rms_m"})
      EXPECT_TRUE(s[m][f].is_number()) << m << " " << f;
  // The correction beats the odometry on roll, pitch and crispness; no method beats the truth.
  EXPECT_LT(s["planes"]["roll_rms_deg"].get<double>(), s["odometry"]["roll_rms_deg"].get<double>());
  EXPECT_LT(s["planes"]["pitch_rms_deg"].get<double>(),
            s["odometry"]["pitch_rms_deg"].get<double>());
  EXPECT_LT(s["planes"]["surface_rms_m"].get<double>(),
            s["odometry"]["surface_rms_m"].get<double>());
  EXPECT_LE(s["truth_surface_rms_m"].get<double>(), s["planes"]["surface_rms_m"].get<double>());
  for (const char* f : {"corrected.ply", "before.ply", "corrections.svg", "plan_before.png",
                        "plan_after.png", "oblique_before.png", "oblique_after.png", "report.json"})
    EXPECT_TRUE(fs::exists(out / "correction" / f)) << f;
  const auto report = nlohmann::json::parse(
      chronoscan::common::read_file((out / "correction" / "report.json").string()));
  EXPECT_EQ(report["subclouds"], s["subclouds"]);
  const auto cloud =
      chronoscan::cloud::read_point_cloud((out / "correction" / "corrected.ply").string());
  EXPECT_EQ(cloud.size(), s["points"].get<std::size_t>());
  EXPECT_NE(chronoscan::common::read_file((out / "correction" / "corrections.svg").string())
                .find(">truth<"),
            std::string::npos);
  fs::remove_all(out);
}

TEST(CorrectionStage, RejectsBadOptionsNamingTheField) {
  ex::CorrectionStageOptions o;
  o.speed_mps = 0;
  EXPECT_NE(o.validate().find("speed_mps"), std::string::npos);
  o = {};
  o.correction.tilt.lambda = -1;
  EXPECT_NE(o.validate().find("lambda"), std::string::npos);
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-correction-stage-bad-" + std::to_string(::getpid()));
  chronoscan::common::StagedDirectory dir(out.string());
  EXPECT_THROW(ex::run_correction_stage(o, dir), std::invalid_argument);
}
