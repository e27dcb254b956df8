// End-to-end tests of the chronoscan CLI: each starts the real executable.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/mesh.hpp"
#include "support/cli_run.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using chronoscan::testing::run_shell;
using chronoscan::testing::slurp;
using Result = chronoscan::testing::CliRun;

// Runs the CLI with `args` (a shell-quoted string) in `dir`; stderr joins stdout.
Result run(const std::string& args, const fs::path& dir) {
  return chronoscan::testing::run_in(CHRONOSCAN_CLI, args, dir);
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

}  // namespace

TEST_F(Cli, HelpAndVersion) {
  const auto h = run("--help", dir_);
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("sync"), std::string::npos);
  EXPECT_NE(h.out.find("demo"), std::string::npos);
  const auto s = run("sync simulate --help", dir_);
  EXPECT_EQ(s.status, 0);
  EXPECT_NE(s.out.find("Example"), std::string::npos);
  EXPECT_EQ(run("--version", dir_).status, 0);
  EXPECT_EQ(run("no-such-command", dir_).status, 2);
  EXPECT_EQ(run("sync simulate --runs notanumber", dir_).status, 2);
}

TEST_F(Cli, SimulateWritesTheContractJson) {
  const auto r =
      run("sync simulate --runs 40 --seconds 10 --rate 10 --delay weibull:k=0.4,lambda=1.35e-3 "
          "--min-delay 0.005 --seed 3 --estimators moon,maxsep,ticsync+ --json mc.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json j = json::parse(slurp(dir_ / "mc.json"));
  ASSERT_EQ(j["time_s"].size(), 100u);
  EXPECT_DOUBLE_EQ(j["time_s"][10].get<double>(), 1.0);
  for (const char* e : {"moon", "maxsep", "ticsync+"}) {
    ASSERT_TRUE(j["estimators"].contains(e)) << e;
    EXPECT_EQ(j["estimators"][e]["skew_abs_error_mean"].size(), 100u);
    EXPECT_EQ(j["estimators"][e]["offset_abs_error_mean"].size(), 100u);
    EXPECT_TRUE(j["estimators"][e]["skew_abs_error_mean"][0].is_null());  // one exchange: no line
    EXPECT_TRUE(j["estimators"][e]["skew_abs_error_mean"][50].is_number());
  }
  EXPECT_TRUE(j["predicted"]["maxsep"]["skew_error_expected"][50].is_number());
  EXPECT_TRUE(j["predicted"]["moon"]["skew_error_expected"][50].is_number());
  // Moon's offset is biased by the 5 ms minimum delay; MaxSep's is not (sec. 7.6).
  const double moon = j["estimators"]["moon"]["offset_abs_error_mean"][99].get<double>();
  const double maxsep = j["estimators"]["maxsep"]["offset_abs_error_mean"][99].get<double>();
  EXPECT_GT(moon, 4e-3);
  EXPECT_LT(maxsep, 1e-3);
  // Same seed, same numbers, whatever the thread count.
  ASSERT_EQ(
      run("sync simulate --runs 40 --seconds 10 --rate 10 --delay weibull:k=0.4,lambda=1.35e-3 "
          "--min-delay 0.005 --seed 3 --estimators moon,maxsep,ticsync+ --threads 1 --json "
          "mc1.json",
          dir_)
          .status,
      0);
  EXPECT_EQ(json::parse(slurp(dir_ / "mc1.json"))["estimators"], j["estimators"]);
}

TEST_F(Cli, SimulateRejectsBadArguments) {
  EXPECT_EQ(run("sync simulate --runs 1 --delay gamma:k=1", dir_).status, 1);
  EXPECT_EQ(run("sync simulate --runs 1 --delay weibull:k=-1,lambda=1", dir_).status, 1);
  EXPECT_EQ(run("sync simulate --runs 1 --estimators maxsep,nope", dir_).status, 1);
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
}

TEST_F(Cli, ReplayIsCausalAndWritesOneRowPerExchange) {
  // Simulate via the demo's exchange log (stage 1 alone), then replay it.
  ASSERT_EQ(
      run("demo --out d --live-seconds 0 --no-depth --no-laser --no-calib --no-correction", dir_)
          .status,
      0);
  const auto in = dir_ / "d" / "sync_exchanges.csv";
  for (const char* est :
       {"ticsync+", "maxsep", "moon", "midpoint", "least-squares", "kalman", "switching"}) {
    const auto r = run(
        std::string("sync replay d/sync_exchanges.csv --estimator ") + est + " --out o.csv", dir_);
    ASSERT_EQ(r.status, 0) << est << ": " << r.out;
    std::istringstream rows(slurp(dir_ / "o.csv"));
    std::string line;
    std::getline(rows, line);
    EXPECT_EQ(line, "client_recv,server_time,error_bound,event");
    std::size_t n = 0;
    while (std::getline(rows, line)) ++n;
    EXPECT_EQ(n, 1800u) << est;
  }
  // Causality: replaying a prefix gives the same rows as the prefix of the full replay.
  {
    std::istringstream src(slurp(in));
    std::ofstream head(dir_ / "head.csv");
    std::string line;
    for (int i = 0; i < 501 && std::getline(src, line); ++i) head << line << '\n';
  }
  ASSERT_EQ(run("sync replay d/sync_exchanges.csv --out full.csv", dir_).status, 0);
  ASSERT_EQ(run("sync replay head.csv --out part.csv", dir_).status, 0);
  const std::string full = slurp(dir_ / "full.csv"), part = slurp(dir_ / "part.csv");
  EXPECT_EQ(full.substr(0, part.size()), part);
}

TEST_F(Cli, ReplayMalformedInputFailsWithTheLineAndWritesNothing) {
  std::ofstream(dir_ / "bad.csv") << "client_send,server_recv,server_send,client_recv\n"
                                     "1,2,3,4\n"
                                     "1.1,2.1,oops,4.1\n";
  const auto r = run("sync replay bad.csv --out out.csv", dir_);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("bad.csv:3"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));
  // Nothing left behind, not even a temporary.
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename(), "bad.csv") << e.path();
  }
  EXPECT_EQ(run("sync replay missing.csv --out out.csv", dir_).status, 1);
  std::ofstream(dir_ / "empty.csv");
  EXPECT_EQ(run("sync replay empty.csv --out out.csv", dir_).status, 1);
  EXPECT_EQ(run("sync replay bad.csv --estimator nope --out out.csv", dir_).status, 1);
}

TEST_F(Cli, BoundsReproducesTable81) {
  const auto r =
      run("sync bounds --weibull-k 2.52 --weibull-lambda 0.00035 --rate 5 --confidence 0.95 "
          "--windows 4,8,16,32,64,128,256,512,1024,2048 --target-skew-ppb 50 --json t.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json j = json::parse(slurp(dir_ / "t.json"));
  const double thesis[] = {136.39, 51.80, 19.67, 7.47, 2.84, 1.08, 0.41};
  ASSERT_EQ(j["rows"].size(), 10u);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(j["rows"][i]["min_detectable_skew_ppm"].get<double>(), thesis[i], 0.01 * thesis[i])
        << i;
  }
  EXPECT_EQ(j["rows"][0]["samples"], 20);
  EXPECT_GT(j["required_samples"]["moon"].get<double>(),
            j["required_samples"]["maxsep"].get<double>());
}

TEST_F(Cli, DemoReplacesItsOutputDirectory) {
  fs::create_directories(dir_ / "chronoscan-demo");
  std::ofstream(dir_ / "chronoscan-demo" / "stale.txt") << "old";
  // The whole demo in the release build; under the sanitizers (about 5x slower, and every
  // stage has its own tests there) stages 1 and 5 only, which this test checks.
#if defined(CHRONOSCAN_SANITIZED)
  const auto r = run("demo --live-seconds 0 --no-depth --no-calib --no-correction", dir_);
#else
  const auto r = run("demo", dir_);
#endif
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("ticsync+"), std::string::npos);
  for (const char* f : {"summary.json", "sync_corridor.svg", "sync_error.svg", "sync_exchanges.csv",
                        "sync_truth.csv", "sync_ticsync_estimates.csv"}) {
    EXPECT_TRUE(fs::exists(dir_ / "chronoscan-demo" / f)) << f;
  }
  EXPECT_FALSE(fs::exists(dir_ / "chronoscan-demo" / "stale.txt"));
  const json s = json::parse(slurp(dir_ / "chronoscan-demo" / "summary.json"));
  EXPECT_EQ(s["sync"]["ticsync_plus_false_alarms"], 0);
  for (const auto& d : s["sync"]["ticsync_plus_detections"])
    EXPECT_TRUE(d["detected_after_s"].is_number());
  // Stage 5: the nodding laser, calibrated, and its cloud reconstructed.
  for (const char* f : {"laser_area_curve.svg", "laser_cloud_before.png", "laser_cloud_after.png",
                        "laser_slice_before.png", "laser_slice_after.png", "laser_calibration.json",
                        "laser_cloud.ply", "laser_mesh.ply", "laser_mesh.png"}) {
    EXPECT_TRUE(fs::exists(dir_ / "chronoscan-demo" / f)) << f;
  }
  const json& l = s["laser"];
  EXPECT_EQ(l["pairing"], l["true_pairing"]);
  EXPECT_NEAR(l["offset_s"].get<double>(), l["true_offset_s"].get<double>(), 5e-4);
  EXPECT_LT(l["calibrated_rms_m"].get<double>(), 1.5 * l["range_noise_rms_m"].get<double>());
  EXPECT_GT(l["uncalibrated_rms_m"].get<double>(), 5 * l["calibrated_rms_m"].get<double>());
  EXPECT_GT(l["mesh_triangles"].get<double>(), 10000);
}

// ---- chronoscan cloud ----------------------------------------------------------------

namespace {

// A noisy unit sphere as ASCII PLY with one sensor position (vx, vy, vz) per point, as a
// scanner that circles it would record them.
void write_sphere_ply(const fs::path& path, int n, double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::ofstream out(path);
  out << "ply\nformat ascii 1.0\nelement vertex " << n
      << "\nproperty double x\nproperty double y\nproperty double z\n"
         "property float vx\nproperty float vy\nproperty float vz\nend_header\n";
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z), a = golden * i;
    const double x = r * std::cos(a), y = r * std::sin(a);
    out << x + noise * g(rng) << ' ' << y + noise * g(rng) << ' ' << z + noise * g(rng) << ' '
        << 3 * x << ' ' << 3 * y << ' ' << 3 * z << '\n';
  }
}

}  // namespace

TEST_F(Cli, CloudNormalsMeshCompareOnANoisySphere) {
  const std::uint64_t seed = 11;
  write_sphere_ply(dir_ / "sphere.ply", 20000, 0.002, seed);
  auto r = run("cloud info sphere.ply --json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json info = json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(info["points"], 20000);
  EXPECT_EQ(info["viewpoints"], true);

  r = run("cloud normals sphere.ply -o n.ply --orient mst+viewpoints --json n.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto cloud = chronoscan::cloud::read_point_cloud((dir_ / "n.ply").string());
  ASSERT_EQ(cloud.size(), 20000u);
  ASSERT_TRUE(cloud.has_normals());
  std::size_t outward = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    outward += cloud.normals[i].dot(cloud.points[i]) > 0;
  EXPECT_EQ(outward, cloud.size()) << "seed " << seed;

  r = run("cloud mesh sphere.ply -o m.ply --png m.png --json m.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto mesh = chronoscan::cloud::read_mesh((dir_ / "m.ply").string());
  const auto topo = chronoscan::cloud::mesh_topology(mesh);
  EXPECT_GT(topo.triangles, 1000u);
  EXPECT_EQ(topo.duplicate_vertices, 0u);
  double worst = 0;
  for (const auto& v : mesh.vertices) worst = std::max(worst, std::fabs(v.norm() - 1));
  EXPECT_LT(worst, 0.02) << "seed " << seed;
  EXPECT_EQ(slurp(dir_ / "m.png").substr(1, 3), "PNG");

  r = run("cloud compare m.ply --reference n.ply --json c.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json c = json::parse(slurp(dir_ / "c.json"));
  EXPECT_LT(c["chamfer_mean"].get<double>(), 0.01) << c.dump();
}

TEST_F(Cli, CloudBadInputFailsWithTheFileAndWritesNothing) {
  std::ofstream(dir_ / "bad.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex 100\n"
                                     "property float x\nproperty float y\nproperty float z\n"
                                     "end_header\nshort";
  std::ofstream(dir_ / "empty.xyz") << "";
  for (const char* cmd : {"cloud normals bad.ply -o out.ply", "cloud mesh bad.ply -o out.ply",
                          "cloud normals empty.xyz -o out.ply", "cloud info missing.pcd",
                          "cloud normals bad.ply -o out.ply --orient sideways"}) {
    const auto r = run(cmd, dir_);
    EXPECT_NE(r.status, 0) << cmd << "\n" << r.out;
    EXPECT_NE(r.out.find("error"), std::string::npos) << cmd << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.ply")) << cmd;
  }
  EXPECT_NE(run("cloud normals bad.ply -o out.ply", dir_).out.find("bad.ply"), std::string::npos);
  // A good cloud with out-of-range options: the message names the option.
  {
    std::ofstream good(dir_ / "good.xyz");
    for (int i = 0; i < 100; ++i) good << i % 10 << ' ' << i / 10 << " 0\n";
  }
  for (const auto& [cmd, name] : std::vector<std::pair<std::string, std::string>>{
           {"cloud normals good.xyz -o out.ply --min-sight-cos 2 --viewpoint 0,0,5",
            "min_sight_cos"},
           {"cloud normals good.xyz -o out.ply --adaptive --patience 0", "patience"}}) {
    const auto r = run(cmd, dir_);
    EXPECT_NE(r.status, 0) << cmd << "\n" << r.out;
    EXPECT_NE(r.out.find(name), std::string::npos) << cmd << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.ply")) << cmd;
  }
  ASSERT_EQ(run("cloud normals good.xyz -o out.ply --viewpoint 0,0,5", dir_).status, 0);
}

TEST_F(Cli, DepthSynthDensifyEvalEndToEnd) {
  // The thesis's Three Planes (Fig. 5.4): written, densified by mrf2 with a point cloud, and
  // scored by the sec. 5.8 protocol, whose mrf2 must beat nr at every density.
  auto r = run("depth synth --scene three-planes --projective --out tp", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  r =
      run("depth densify --image tp/image.png --sparse tp/sparse.csv --method mrf2 --sigma-c 1 "
          "--intrinsics tp/intrinsics.txt -o d.pfm --cloud d.ply --json d.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json d = json::parse(slurp(dir_ / "d.json"));
  EXPECT_TRUE(d["solver"]["converged"].get<bool>()) << d.dump();
  EXPECT_GE(d["solver"]["linear_solves"].get<int>(), 2) << d.dump();  // projective re-solves
  const auto cloud = chronoscan::cloud::read_point_cloud((dir_ / "d.ply").string());
  EXPECT_EQ(cloud.size(), 60u * 40u);
  EXPECT_TRUE(cloud.has_colors());
  r =
      run("depth eval --image tp/image.png --depth-gt tp/truth.pfm --densities 0.04,0.01 "
          "--sigma-c 1 --seed 3 --methods thesis --json e.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json e = json::parse(slurp(dir_ / "e.json"));
  ASSERT_EQ(e["results"].size(), 16u) << e.dump();  // the thesis's eight, two densities
  for (double density : {0.04, 0.01}) {
    double nr = 0, mrf2 = 0;
    for (const auto& row : e["results"]) {
      if (row["density"].get<double>() != density) continue;
      for (const char* k : {"mse", "rmse", "median_abs", "variance", "seconds"})
        EXPECT_TRUE(row[k].is_number()) << row.dump();
      if (row["method"] == "nr") nr = row["rmse"].get<double>();
      if (row["method"] == "mrf2") mrf2 = row["rmse"].get<double>();
    }
    EXPECT_LT(mrf2, nr) << "density " << density;
  }
}

TEST_F(Cli, DepthTuneWritesParametersThatEvalUses) {
  // Sec. 5.8's training: a grid search on one image, the winners frozen in a file that eval
  // then applies; a flag on the command line still wins over the file.
  ASSERT_EQ(run("depth synth --scene dome --out s", dir_).status, 0);
  auto r =
      run("depth tune --image s/image.png --depth-gt s/truth.pfm --density 0.04 --methods nrc,mrf2 "
          "--grid mrf2.lambda_1st=0 --grid mrf2.lambda_2nd=1,45 --grid mrf2.sigma_c=1000 "
          "--params-out p.json --json t.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json t = json::parse(slurp(dir_ / "t.json"));
  ASSERT_EQ(t["methods"].size(), 2u) << t.dump();
  for (const auto& m : t["methods"]) {  // the winner is the grid's smallest MSE
    double lowest = INFINITY;
    for (const auto& run : m["runs"]) lowest = std::min(lowest, run["mse"].get<double>());
    EXPECT_DOUBLE_EQ(m["best_mse"].get<double>(), lowest) << m["method"];
  }
  EXPECT_GT(t["methods"][0]["runs"].size(), 4u);  // nrc: the built-in two-axis grid
  EXPECT_EQ(t["methods"][1]["runs"].size(), 2u);
  const json p = json::parse(slurp(dir_ / "p.json"));
  const double l2 = p["params"]["mrf2"]["lambda_2nd"].get<double>();
  EXPECT_TRUE(l2 == 1 || l2 == 45) << p.dump();
  r =
      run("depth eval --image s/image.png --depth-gt s/truth.pfm --densities 0.04 --methods "
          "mrf2,nrc --params p.json --lambda-1st 0.5 --json e.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json e = json::parse(slurp(dir_ / "e.json"));
  const auto& mp = e["results"][0]["params"];
  EXPECT_EQ(mp["lambda_2nd"].get<double>(), l2);
  EXPECT_EQ(mp["sigma_c"].get<double>(), 1000);
  EXPECT_EQ(mp["lambda_1st"].get<double>(), 0.5);  // the flag wins
  EXPECT_EQ(e["results"][1]["params"]["sigma_d"], p["params"]["nrc"]["sigma_d"]);
  // With the tuned table the eval reproduces the tuning run's MSE (same sample, seed 1).
  double tuned_nrc = t["methods"][0]["best_mse"].get<double>();
  EXPECT_DOUBLE_EQ(e["results"][1]["mse"].get<double>(), tuned_nrc);
}

TEST_F(Cli, DepthBadInputFailsAndWritesNothing) {
  ASSERT_EQ(run("depth synth --scene dome --out s", dir_).status, 0);
  ASSERT_EQ(run("depth synth --scene dome --width 30 --out small", dir_).status, 0);
  std::ofstream(dir_ / "bad.pfm") << "Pf\n10 10\n-1.0\nshort";
  std::ofstream(dir_ / "empty.csv") << "u,v,range\n";
  std::ofstream(dir_ / "junk.csv") << "1,2\n";
  std::ofstream(dir_ / "notjson.json") << "{\"mrf2\": ";
  std::ofstream(dir_ / "badparam.json") << R"({"params": {"mrf2": {"lambda_3rd": 1}}})";
  std::ofstream(dir_ / "badmethod.json") << R"({"mrf9": {"sigma_c": 1}})";
  for (const auto& [cmd, what] : std::vector<std::pair<std::string, std::string>>{
           {"depth densify --image s/image.png --sparse empty.csv -o out.pfm", "no measurement"},
           {"depth densify --image s/image.png --sparse junk.csv -o out.pfm", "junk.csv:1"},
           {"depth densify --image s/image.png --sparse bad.pfm -o out.pfm", "bad.pfm"},
           {"depth densify --image s/image.png --sparse s/sparse.csv --method magic -o out.pfm",
            "unknown method"},
           {"depth densify --image s/image.png --sparse s/sparse.csv --lambda-data 0 -o out.pfm",
            "lambda_data"},
           {"depth eval --image s/image.png --depth-gt small/truth.pfm", "is 30x40"},
           {"depth densify --image missing.png --sparse s/sparse.csv -o out.pfm", "missing.png"},
           {"depth densify --image s/image.png --sparse s/sparse.csv --params notjson.json "
            "-o out.pfm",
            "notjson.json"},
           {"depth densify --image s/image.png --sparse s/sparse.csv --params badparam.json "
            "-o out.pfm",
            "lambda_3rd"},
           {"depth densify --image s/image.png --sparse s/sparse.csv --params badmethod.json "
            "-o out.pfm",
            "mrf9"},
           {"depth tune --image s/image.png --depth-gt s/truth.pfm --grid mrf2=1 "
            "--params-out out.pfm",
            "method.param"},
           {"depth tune --image s/image.png --depth-gt s/truth.pfm --methods mrf2 "
            "--grid mrf2.lambda_3rd=1 --params-out out.pfm",
            "lambda_3rd"},
       }) {
    const auto r = run(cmd, dir_);
    EXPECT_NE(r.status, 0) << cmd << "\n" << r.out;
    EXPECT_NE(r.out.find(what), std::string::npos) << cmd << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.pfm")) << cmd;
  }
}

// ---- chronoscan laser ----------------------------------------------------------------

namespace {

// Like run(), but stdout and stderr apart.
struct SplitResult {
  int status = -1;
  std::string out, err;
};

SplitResult run_split(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / ".stderr";
  const std::string cmd =
      "cd '" + dir.string() + "' && '" CHRONOSCAN_CLI "' " + args + " 2>'" + err.string() + "'";
  const Result o = run_shell(cmd);
  SplitResult r;
  r.status = o.status;
  r.out = o.out;
  r.err = slurp(err);
  fs::remove(err);
  return r;
}

json read_json(const fs::path& p) { return json::parse(slurp(p)); }

std::string read_binary(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_binary(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

// The PLY header: everything up to and including "end_header\n".
std::string ply_header(const fs::path& p) {
  const std::string bytes = read_binary(p);
  const auto end = bytes.find("end_header\n");
  return end == std::string::npos ? std::string() : bytes.substr(0, end + 11);
}

const std::vector<double>* extra(const chronoscan::cloud::PointCloud& c, const std::string& name) {
  for (const auto& e : c.extra)
    if (e.name == name) return &e.values;
  return nullptr;
}

// Distances from each point of `cloud` to its noise-free counterpart in the simulator's
// truth_points.ply (matched by scan_id and beam), for true ranges in [lo, hi] m from the
// sensor, mixed returns left out.
std::vector<double> errors_against_truth(const chronoscan::cloud::PointCloud& cloud,
                                         const chronoscan::cloud::PointCloud& truth, double lo,
                                         double hi) {
  std::vector<double> out;
  const auto *sid = extra(cloud, "scan_id"), *beam = extra(cloud, "beam");
  const auto *tsid = extra(truth, "scan_id"), *tbeam = extra(truth, "beam"),
             *mixed = extra(truth, "mixed"), *range = extra(truth, "true_range");
  if (!sid || !beam || !tsid || !tbeam || !mixed || !range) return out;
  std::map<std::uint64_t, std::size_t> index;
  for (std::size_t i = 0; i < truth.size(); ++i)
    index[(static_cast<std::uint64_t>((*tsid)[i]) << 16) |
          static_cast<std::uint64_t>((*tbeam)[i])] = i;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto it = index.find((static_cast<std::uint64_t>((*sid)[i]) << 16) |
                               static_cast<std::uint64_t>((*beam)[i]));
    if (it == index.end()) continue;
    const std::size_t j = it->second;
    if ((*mixed)[j] != 0 || (*range)[j] < lo || (*range)[j] > hi) continue;
    out.push_back((cloud.points[i] - truth.points[j]).norm());
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_F(Cli, LaserSimulateCalibrateCloudEndToEnd) {
  // A stationary room capture: the temporal calibration finds the simulator's pairing and
  // offset, the mechanical one its nod limits, and the cloud is written with everything a
  // later stage needs (per-point time, sensor origin, scan and beam).
  auto r =
      run("laser simulate --scene room --seconds 8 --timing-offset-ms 27 --seed 5 --out D", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* f :
       {"raw.cslog", "truth.json", "truth_points.ply", "truth_poses.csv", "scene.txt"})
    EXPECT_TRUE(fs::exists(dir_ / "D" / f)) << f;
  const json truth = read_json(dir_ / "D" / "truth.json");
  EXPECT_EQ(truth["format"], "chronoscan-laser-truth");
  EXPECT_DOUBLE_EQ(truth["timing_offset_s"].get<double>(), 0.027);

  r = run("laser info D --json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json info = json::parse(r.out.substr(r.out.find('{')));
  const double hz = info["mirror_hz"].get<double>();
  EXPECT_EQ(hz, 75.0);
  const auto scans = info["scans"].get<std::size_t>();
  const auto samples = info["encoder_samples"].get<std::size_t>();
  EXPECT_NEAR(static_cast<double>(scans + info["dropped_scans"].get<std::size_t>()), 8 * hz, 3)
      << info.dump();
  EXPECT_NEAR(static_cast<double>(samples), 8 * hz, 10) << info.dump();
  EXPECT_EQ(info["dropped_scans"], truth["dropped_scans"]);
  EXPECT_EQ(info["first_scan_id"], truth["first_scan_id"]);
  EXPECT_EQ(info["truncated_tail_bytes"], 0);
  EXPECT_GT(info["returns"].get<std::size_t>(), 100000u);
  EXPECT_GE(info["encoder"]["complete_nods"].get<int>(), 5) << info.dump();

  r = run("laser calibrate-timing D --json cal.json --report rep.json --svg a.svg --curve c.csv",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json cal = read_json(dir_ / "cal.json");
  EXPECT_EQ(cal["format"], "chronoscan-laser-calibration");
  EXPECT_EQ(cal["version"], 1);
  EXPECT_EQ(cal["pairing_offset_scans"], truth["pairing_offset_scans"]) << cal.dump();
  EXPECT_EQ(cal["timing"]["pairing_offset_scans"], truth["pairing_offset_scans"]) << cal.dump();
  EXPECT_EQ(cal["timing"]["first_scan_id"], truth["first_scan_id"]) << cal.dump();
  EXPECT_NEAR(cal["offset_s"].get<double>(), truth["timing_offset_s"].get<double>(), 0.5e-3);
  EXPECT_NEAR(cal["timing"]["offset_s"].get<double>(), truth["timing_offset_s"].get<double>(),
              0.5e-3);
  EXPECT_FALSE(cal.contains("mechanics"));
  EXPECT_TRUE(read_json(dir_ / "rep.json").is_object());
  EXPECT_NE(slurp(dir_ / "a.svg").find("<svg"), std::string::npos);
  {
    std::istringstream csv(slurp(dir_ / "c.csv"));
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line, "kind,pairing_offset_scans,offset_s,signed_area_m2,points");
    std::size_t discrete = 0;
    while (std::getline(csv, line)) discrete += line.rfind("discrete,", 0) == 0;
    EXPECT_GE(discrete, 3u);
  }

  r = run("laser calibrate-mechanics D --calibration cal.json --json cal2.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json cal2 = read_json(dir_ / "cal2.json");
  EXPECT_EQ(cal2["timing"], cal["timing"]);  // the timing part is kept as it was
  EXPECT_NEAR(cal2["mechanics"]["gamma_min_deg"].get<double>(),
              truth["gamma_min_deg"].get<double>(), 0.15)
      << cal2.dump();
  EXPECT_NEAR(cal2["mechanics"]["gamma_max_deg"].get<double>(),
              truth["gamma_max_deg"].get<double>(), 0.15)
      << cal2.dump();
  EXPECT_DOUBLE_EQ(cal2["gamma_min_deg"].get<double>(),
                   cal2["mechanics"]["gamma_min_deg"].get<double>());

  r = run("laser cloud D --calibration cal2.json -o out.ply --png out.png --json s.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  ASSERT_TRUE(fs::exists(dir_ / "out.ply"));
  const std::string header = ply_header(dir_ / "out.ply");
  for (const char* p : {"property double x\n", "property double t\n", "property double vx\n",
                        "property double vy\n", "property double vz\n", "property uint scan_id\n",
                        "property ushort beam\n"})
    EXPECT_NE(header.find(p), std::string::npos) << p << "\n" << header;
  const json s = read_json(dir_ / "s.json");
  EXPECT_EQ(s["frame"], "vehicle");
  EXPECT_GT(s["points"].get<std::size_t>(), 100000u) << s.dump();
  EXPECT_EQ(s["scans_used"].get<std::size_t>() + s["scans_unpaired"].get<std::size_t>(), scans);
  EXPECT_EQ(slurp(dir_ / "out.png").substr(1, 3), "PNG");
  // The points sit where the simulator put them, up to the 15 mm range noise.
  const auto cloud = chronoscan::cloud::read_point_cloud((dir_ / "out.ply").string());
  EXPECT_EQ(cloud.size(), s["points"].get<std::size_t>());
  EXPECT_TRUE(cloud.has_times());
  EXPECT_TRUE(cloud.has_viewpoints());
  const auto tp = chronoscan::cloud::read_point_cloud((dir_ / "D" / "truth_points.ply").string());
  const auto err = errors_against_truth(cloud, tp, 2, 10);
  ASSERT_GT(err.size(), 10000u);
  EXPECT_LT(median(err), 0.03);
}

TEST_F(Cli, LaserCloudOfAMovingCaptureWithATrajectory) {
  // A street capture while driving at 2 m/s: calibrate-timing still finds the pairing here
  // (the calibration is meant for stationary captures; at 2 m/s the wrong pairings' areas
  // stay far larger), and with the truth's mechanics and poses the points land in the
  // world frame where the simulator put them.
  auto r = run("laser simulate --scene street --speed 2 --seconds 6 --out S", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json truth = read_json(dir_ / "S" / "truth.json");
  EXPECT_TRUE(truth["moving"].get<bool>());
  r = run("laser calibrate-timing S --json t.json --quiet", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json timing = read_json(dir_ / "t.json")["timing"];
  EXPECT_EQ(timing["pairing_offset_scans"], truth["pairing_offset_scans"]) << timing.dump();
  EXPECT_NEAR(timing["offset_s"].get<double>(), truth["timing_offset_s"].get<double>(), 0.5e-3);
  json cal = {{"format", "chronoscan-laser-calibration"},
              {"version", 1},
              {"timing", timing},
              {"mechanics",
               {{"gamma_min_deg", truth["gamma_min_deg"]},
                {"gamma_max_deg", truth["gamma_max_deg"]},
                {"encoder_v_min", truth["encoder_v_min"]},
                {"encoder_v_max", truth["encoder_v_max"]}}}};
  // The encoder latency is not in the log (calibrate-timing writes 0): the trajectory
  // lookups need it from outside. Without it every point is looked up that much too late.
  EXPECT_EQ(timing["encoder_latency_s"].get<double>(), 0.0);
  std::ofstream(dir_ / "cal0.json") << cal.dump(2);
  cal["timing"]["encoder_latency_s"] = truth["encoder_latency_s"];
  std::ofstream(dir_ / "cal.json") << cal.dump(2);
  r =
      run("laser cloud S --calibration cal.json --trajectory S/truth_poses.csv -o w.ply --json "
          "s.json",
          dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json s = read_json(dir_ / "s.json");
  EXPECT_EQ(s["frame"], "world");
  EXPECT_GT(s["points"].get<std::size_t>(), 50000u) << s.dump();
  const auto cloud = chronoscan::cloud::read_point_cloud((dir_ / "w.ply").string());
  const auto tp = chronoscan::cloud::read_point_cloud((dir_ / "S" / "truth_points.ply").string());
  const auto err = errors_against_truth(cloud, tp, 2, 10);
  ASSERT_GT(err.size(), 5000u);
  EXPECT_LT(median(err), 0.03);
  // The sensor moves: the viewpoints span the drive (2 m/s for 6 s).
  double y_lo = INFINITY, y_hi = -INFINITY;
  for (const auto& v : cloud.viewpoints) {
    y_lo = std::min(y_lo, v.y());
    y_hi = std::max(y_hi, v.y());
  }
  EXPECT_GT(y_hi - y_lo, 10.0);
  // With latency 0 the points land speed * latency (2 m/s * 50 ms) off along the drive.
  r = run("laser cloud S --calibration cal0.json --trajectory S/truth_poses.csv -o w0.ply", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto late = errors_against_truth(
      chronoscan::cloud::read_point_cloud((dir_ / "w0.ply").string()), tp, 2, 10);
  EXPECT_NEAR(median(late), 2 * truth["encoder_latency_s"].get<double>(), 0.02);
  // Without the trajectory the same log gives a vehicle-frame cloud.
  r = run("laser cloud S --calibration cal.json -o v.ply --json v.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(read_json(dir_ / "v.json")["frame"], "vehicle");
}

TEST_F(Cli, LaserBadInputFailsAndWritesNothing) {
  ASSERT_EQ(run("laser simulate --scene room --seconds 5 --seed 2 --out D", dir_).status, 0);
  const std::string log = read_binary(dir_ / "D" / "raw.cslog");
  ASSERT_GT(log.size(), 10000u);

  // A corrupt record in the middle: an error naming the file and the record.
  {
    std::string bad = log;
    for (std::size_t i = bad.size() / 2; i < bad.size() / 2 + 8; ++i)
      bad[i] = static_cast<char>(~bad[i]);
    write_binary(dir_ / "bad.cslog", bad);
    const auto r = run_split("laser info bad.cslog", dir_);
    EXPECT_EQ(r.status, 1) << r.out << r.err;
    EXPECT_NE(r.err.find("bad.cslog"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("record"), std::string::npos) << r.err;
    const auto c = run_split("laser calibrate-timing bad.cslog --json out.json", dir_);
    EXPECT_EQ(c.status, 1) << c.err;
    EXPECT_NE(c.err.find("bad.cslog"), std::string::npos) << c.err;
    EXPECT_FALSE(fs::exists(dir_ / "out.json"));
  }
  // Cut mid-record (a logger that died mid-write): every complete record is kept, with a note.
  {
    const auto whole = run_split("laser info D/raw.cslog --json", dir_);
    ASSERT_EQ(whole.status, 0) << whole.err;
    const json w = json::parse(whole.out);
    write_binary(dir_ / "cut.cslog", log.substr(0, log.size() - 10));
    const auto r = run_split("laser info cut.cslog --json", dir_);
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    const json j = json::parse(r.out);
    EXPECT_GT(j["truncated_tail_bytes"].get<std::size_t>(), 0u) << j.dump();
    EXPECT_EQ(j["scans"].get<std::size_t>() + j["encoder_samples"].get<std::size_t>() + 1,
              w["scans"].get<std::size_t>() + w["encoder_samples"].get<std::size_t>());
    EXPECT_NE(r.err.find("cut.cslog"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("cut short"), std::string::npos) << r.err;
  }
  // A calibration made on another capture (its first scan ID differs): refused, no cloud.
  {
    ASSERT_EQ(run("laser simulate --scene room --seconds 5 --seed 2 --encoder-lead-ms -100 "
                  "--out other",
                  dir_)
                  .status,
              0);
    ASSERT_NE(read_json(dir_ / "other" / "truth.json")["first_scan_id"],
              read_json(dir_ / "D" / "truth.json")["first_scan_id"]);
    auto r = run("laser calibrate-timing D --json cal.json --quiet", dir_);
    ASSERT_EQ(r.status, 0) << r.out;
    // With mechanics (nominal ones will do), so that only the capture is wrong.
    std::ofstream(dir_ / "nominal.json")
        << R"({"format": "chronoscan-laser-calibration", "version": 1, "timing": )"
        << read_json(dir_ / "cal.json")["timing"].dump()
        << R"(, "mechanics": {"gamma_min_deg": -26, "gamma_max_deg": 44, "encoder_v_min": 0.5,)"
        << R"( "encoder_v_max": 4.5}})";
    r = run("laser cloud other --calibration nominal.json -o out.ply", dir_);
    EXPECT_NE(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("another capture"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.ply"));
    // ... while the capture it was made on works.
    r = run("laser cloud D --calibration nominal.json -o good.ply", dir_);
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(fs::exists(dir_ / "good.ply"));
    // A calibration without mechanics cannot make points either.
    r = run("laser cloud D --calibration cal.json -o out.ply", dir_);
    EXPECT_NE(r.status, 0) << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.ply"));
  }
  // One second holds no complete nod: the temporal calibration says so.
  {
    ASSERT_EQ(run("laser simulate --scene room --seconds 1 --out one", dir_).status, 0);
    const auto r = run("laser calibrate-timing one --json out.json", dir_);
    EXPECT_NE(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("nod"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out.json"));
  }
  // Bad arguments and unwritable outputs: non-zero, nothing written.
  for (const char* cmd : {"laser simulate --scene missing-scene.txt --seconds 2 --out out",
                          "laser simulate --mode 0.5 --seconds 2 --out out",
                          "laser simulate --seconds 2 --out nodir/out", "laser info missing.cslog",
                          "laser calibrate-timing D --json nodir/out.json",
                          "laser cloud D --calibration nominal.json -o nodir/out.ply",
                          "laser cloud D --calibration missing.json -o out.ply"}) {
    const auto r = run(cmd, dir_);
    EXPECT_NE(r.status, 0) << cmd << "\n" << r.out;
    EXPECT_NE(r.out.find("error"), std::string::npos) << cmd << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir_ / "out")) << cmd;
    EXPECT_FALSE(fs::exists(dir_ / "out.ply")) << cmd;
    EXPECT_FALSE(fs::exists(dir_ / "nodir")) << cmd;
  }
  EXPECT_NE(
      run("laser simulate --scene missing-scene.txt --out out", dir_).out.find("missing-scene.txt"),
      std::string::npos);
  EXPECT_NE(run("laser simulate --mode 0.5 --out out", dir_).out.find("--mode"), std::string::npos);
  // Nothing left behind, not even a temporary or a staging directory.
  for (const auto& e : fs::directory_iterator(dir_)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find("tmp"), std::string::npos) << name;
    EXPECT_EQ(name.find("staging"), std::string::npos) << name;
  }
}

TEST_F(Cli, LaserEvaluateFindsEveryPairing) {
  const auto r =
      run("laser evaluate --trials 2 --seconds 6 --calibration-seconds 10 --json e.json", dir_);
  ASSERT_EQ(r.status, 0) << r.out;
  const json e = read_json(dir_ / "e.json");
  EXPECT_EQ(e["trials"].size(), 2u);
  EXPECT_EQ(e["summary"]["pairing_correct_fraction"].get<double>(), 1.0) << e["summary"].dump();
  EXPECT_EQ(e["summary"]["timing_calibrations"], 4) << e["summary"].dump();
  EXPECT_EQ(e["summary"]["failures"], 0) << e["summary"].dump();  // mechanics included
}

// ---- the time service (issue 13) ------------------------------------------------------

TEST_F(Cli, KeyFileOpenToOthersIsWarnedAboutAndStillUsed) {
  const std::string hex = "00112233445566778899aabbccddeeff";
  {
    std::ofstream(dir_ / "open.key") << "# test key\n7 " << hex << "\n";
    std::ofstream(dir_ / "private.key") << "7 " << hex << "\n";
  }
  fs::permissions(dir_ / "open.key", fs::perms(0644));
  fs::permissions(dir_ / "private.key", fs::perms(0600));
  const std::string serve = "sync serve --listen 127.0.0.1:0 --no-ntp --duration 0.3 --key ";
  const auto open = run(serve + "open.key", dir_);
  ASSERT_EQ(open.status, 0) << open.out;
  EXPECT_NE(open.out.find("warning: open.key: accessible by group or others (mode 0644)"),
            std::string::npos)
      << open.out;
  EXPECT_EQ(open.out.find(hex), std::string::npos) << "key material printed: " << open.out;
  const auto quiet = run(serve + "private.key", dir_);
  ASSERT_EQ(quiet.status, 0) << quiet.out;
  EXPECT_EQ(quiet.out.find("warning"), std::string::npos) << quiet.out;
}

#ifdef CHRONOSCAN_RAW_UDP_SEND
TEST_F(Cli, ServeSurvivesRequestsFromPortZeroAndBroadcastInANetworkNamespace) {
  if (run_shell("unshare -n true 2>&1").status != 0) {
    GTEST_SKIP() << "unshare -n failed (needs root / CAP_SYS_ADMIN)";
  }
  // Inside a private namespace: the server with --status-json and --duration (the mode
  // that aborted with std::terminate), spoofed requests once it is up, then its exit code.
  const std::string script =
      "ip link set lo up || exit 90; "
      "\"" CHRONOSCAN_CLI
      "\" sync serve --listen 127.0.0.1:12300 --status-json status.json --duration 3 "
      "> serve.log 2>&1 & pid=$!; "
      "for i in $(seq 100); do [ -f status.json ] && break; sleep 0.05; done; "
      "\"" CHRONOSCAN_RAW_UDP_SEND
      "\" 127.0.0.1 0 127.0.0.1 12300 native 3 || exit 91; "
      "\"" CHRONOSCAN_RAW_UDP_SEND
      "\" 127.0.0.1 0 127.0.0.1 12300 ntp || exit 92; "
      "\"" CHRONOSCAN_RAW_UDP_SEND
      "\" 255.255.255.255 9 127.0.0.1 12300 native || exit 93; "
      "wait $pid; echo serve-exit=$?";
  const auto r = run_shell("cd '" + dir_.string() + "' && unshare -n sh -c '" + script + "' 2>&1");
  ASSERT_NE(r.out.find("serve-exit=0"), std::string::npos) << r.out << "\nserve.log:\n"
                                                           << slurp(dir_ / "serve.log");
  const json status = json::parse(slurp(dir_ / "status.json"));
  EXPECT_GE(status.value("dropped_bad_source", 0), 4) << status.dump();
  EXPECT_EQ(status.value("answered_native", -1) + status.value("answered_ntp", -1), 0)
      << status.dump();
}
#endif
