// Stage 6 of the demo as a library call, on a small, quick session: its report, its summary
// against the truth, its files, and its options' validation.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "chronoscan/calib/extrinsics_io.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/calib_stage.hpp"

namespace fs = std::filesystem;
namespace ex = chronoscan::experiments;

namespace {

ex::CalibStageOptions quick_options() {
  ex::CalibStageOptions o;
  o.spec.poses = 5;
  o.spec.seed = 4;
  o.spec.supersample = 1;
  o.spec.laser_seconds = 10;  // fast: the default 20 s is for accuracy
  o.test_poses = 1;
  o.chessboard_dir = "";  // the real images are exercised by the demo, not here
  return o;
}

}  // namespace

TEST(CalibStage, ReportsTheTableAndWritesItsFiles) {
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-calib-stage-" + std::to_string(::getpid()));
  fs::remove_all(out);
  {
    chronoscan::common::StagedDirectory dir(out.string());
    const ex::StageReport r = ex::run_calib_stage(quick_options(), dir);
    EXPECT_TRUE(r.ran);
    EXPECT_NE(r.text.find("== Stage 6: laser-camera calibration"), std::string::npos) << r.text;
    EXPECT_NE(r.text.find("against the truth"), std::string::npos) << r.text;
    EXPECT_NE(r.text.find("plane (chessboard)"), std::string::npos) << r.text;
    EXPECT_NE(r.text.find("real chessboards: none"), std::string::npos) << r.text;
    EXPECT_EQ(r.summary["poses"], 5);
    EXPECT_GE(r.summary["poses_located"].get<int>(), 4) << r.summary.dump(2);
    EXPECT_TRUE(r.summary["target"]["converged"].get<bool>());
    EXPECT_EQ(r.summary["target"]["test"]["poses"], 1);
    // Loose bounds for 4 training poses; the demo's 14 do far better (docs/calib.md).
    EXPECT_LT(r.summary["target"]["truth"]["rotation_error_deg"].get<double>(), 0.5);
    EXPECT_LT(r.summary["target"]["truth"]["translation_error_m"].get<double>(), 0.03);
    EXPECT_TRUE(r.summary["plane"].contains("converged"));
    EXPECT_GT(r.summary["coloured_points"].get<int>(), 1000);
    dir.commit();
  }
  for (const char* f : {"calib_errors.svg", "calib_extrinsics.json", "calib_classified.ply",
                        "calib_coloured.ply", "calib_pose00.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "calib_real_intrinsics.yaml"));
  const auto ext = chronoscan::calib::read_extrinsics((out / "calib_extrinsics.json").string());
  EXPECT_EQ(ext.poses, 4);
  EXPECT_TRUE(
      chronoscan::cloud::read_point_cloud((out / "calib_coloured.ply").string()).has_colors());
  fs::remove_all(out);
}

TEST(CalibStage, ValidatesItsOptions) {
  ex::CalibStageOptions o = quick_options();
  EXPECT_EQ(o.validate(), "");
  o.test_poses = 3;
  EXPECT_NE(o.validate().find("test_poses"), std::string::npos);
  o = quick_options();
  o.test_poses = -1;
  EXPECT_NE(o.validate().find("test_poses"), std::string::npos);
  o = quick_options();
  o.spec.poses = 0;
  EXPECT_NE(o.validate().find("poses"), std::string::npos);
  const fs::path out =
      fs::temp_directory_path() / ("chronoscan-calib-stage-v" + std::to_string(::getpid()));
  chronoscan::common::StagedDirectory dir(out.string());
  EXPECT_THROW(ex::run_calib_stage(o, dir), std::invalid_argument);
}
