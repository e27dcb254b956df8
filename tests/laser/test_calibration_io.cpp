// The calibration file: round trips with every combination of parts, the flat convenience
// keys (written alongside, read only when the nested part is absent), and a table of bad
// documents whose errors must name the source and the key.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

cl::Isometry3 mount(double x, double y, double z, double roll, double pitch, double yaw) {
  cl::Isometry3 p = cl::Isometry3::Identity();
  p.linear() = (Eigen::AngleAxisd(yaw * kDeg, cl::Vec3::UnitZ()) *
                Eigen::AngleAxisd(pitch * kDeg, cl::Vec3::UnitY()) *
                Eigen::AngleAxisd(roll * kDeg, cl::Vec3::UnitX()))
                   .toRotationMatrix();
  p.translation() = cl::Vec3(x, y, z);
  return p;
}

cl::LaserCalibration full() {
  cl::LaserCalibration c;
  c.timing = cl::TimingCalibration{-17, 4000000000u, 0.0123456789, 0.0124, 0.001};
  c.mechanics = cl::NodderMechanics{-25.5, 43.75, 0.48, 4.51};
  c.T_vehicle_nodder = mount(0.1, 0.2, 1.5, 1, -2, 90);
  return c;
}

void expect_equal(const cl::LaserCalibration& a, const cl::LaserCalibration& b) {
  ASSERT_EQ(a.timing.has_value(), b.timing.has_value());
  if (a.timing) {
    EXPECT_EQ(a.timing->pairing_offset_scans, b.timing->pairing_offset_scans);
    EXPECT_EQ(a.timing->first_scan_id, b.timing->first_scan_id);
    EXPECT_EQ(a.timing->offset_s, b.timing->offset_s);
    EXPECT_EQ(a.timing->offset_timestamps_s, b.timing->offset_timestamps_s);
    EXPECT_EQ(a.timing->encoder_latency_s, b.timing->encoder_latency_s);
  }
  ASSERT_EQ(a.mechanics.has_value(), b.mechanics.has_value());
  if (a.mechanics) {
    EXPECT_EQ(a.mechanics->gamma_min_deg, b.mechanics->gamma_min_deg);
    EXPECT_EQ(a.mechanics->gamma_max_deg, b.mechanics->gamma_max_deg);
    EXPECT_EQ(a.mechanics->encoder_v_min, b.mechanics->encoder_v_min);
    EXPECT_EQ(a.mechanics->encoder_v_max, b.mechanics->encoder_v_max);
  }
  ASSERT_EQ(a.T_vehicle_nodder.has_value(), b.T_vehicle_nodder.has_value());
  if (a.T_vehicle_nodder) {
    EXPECT_EQ(a.T_vehicle_nodder->translation(), b.T_vehicle_nodder->translation());
    EXPECT_LE((a.T_vehicle_nodder->linear() - b.T_vehicle_nodder->linear()).norm(), 1e-14);
  }
}

std::string error_of(const std::string& text) {
  try {
    cl::parse_calibration_json(text, "cal.json");
  } catch (const cl::CalibrationError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(CalibrationIo, RoundTripsEveryCombinationOfParts) {
  for (int mask = 0; mask < 8; ++mask) {
    SCOPED_TRACE(mask);
    cl::LaserCalibration c = full();
    if (!(mask & 1)) c.timing.reset();
    if (!(mask & 2)) c.mechanics.reset();
    if (!(mask & 4)) c.T_vehicle_nodder.reset();
    const std::string text = cl::format_calibration_json(c);
    const auto j = nlohmann::json::parse(text);
    EXPECT_EQ(j.at("format"), "chronoscan-laser-calibration");
    EXPECT_EQ(j.at("version"), 1);
    // The flat copies are there exactly when their part is.
    EXPECT_EQ(j.contains("offset_s"), c.timing.has_value());
    EXPECT_EQ(j.contains("pairing_offset_scans"), c.timing.has_value());
    EXPECT_EQ(j.contains("gamma_min_deg"), c.mechanics.has_value());
    EXPECT_EQ(j.contains("gamma_max_deg"), c.mechanics.has_value());
    if (c.timing) {
      EXPECT_EQ(j.at("offset_s").get<double>(), c.timing->offset_s);
    }
    expect_equal(c, cl::parse_calibration_json(text, "rt"));
  }
}

TEST(CalibrationIo, DocumentedLayout) {
  const char* text = R"({
    "format": "chronoscan-laser-calibration", "version": 1,
    "timing": {"pairing_offset_scans": 3, "first_scan_id": 1001, "offset_s": 0.0125,
               "offset_timestamps_s": 0.0126, "encoder_latency_s": 0.002},
    "mechanics": {"gamma_min_deg": -26, "gamma_max_deg": 44, "encoder_v_min": 0.5,
                  "encoder_v_max": 4.5},
    "T_vehicle_nodder": {"xyz_m": [0, 0.5, 1.2], "rpy_deg": [0, 0, 90]},
    "comment": "unknown keys are ignored"
  })";
  const cl::LaserCalibration c = cl::parse_calibration_json(text, "doc");
  ASSERT_TRUE(c.timing && c.mechanics && c.T_vehicle_nodder);
  EXPECT_EQ(c.timing->pairing_offset_scans, 3);
  EXPECT_EQ(c.timing->first_scan_id, 1001u);
  EXPECT_EQ(c.timing->encoder_latency_s, 0.002);
  EXPECT_EQ(c.mechanics->gamma_max_deg, 44);
  EXPECT_LE((c.T_vehicle_nodder->linear() * cl::Vec3::UnitX() - cl::Vec3::UnitY()).norm(), 1e-15);
  EXPECT_EQ(c.T_vehicle_nodder->translation(), cl::Vec3(0, 0.5, 1.2));
  const cl::LaserCalibration none =
      cl::parse_calibration_json(R"({"format":"chronoscan-laser-calibration","version":1})", "n");
  EXPECT_FALSE(none.timing || none.mechanics || none.T_vehicle_nodder);
}

TEST(CalibrationIo, FlatKeysAreReadOnlyWithoutTheNestedPart) {
  // Nested present: the flat copies are ignored, even when they disagree or are malformed.
  const cl::LaserCalibration nested = cl::parse_calibration_json(R"({
    "format": "chronoscan-laser-calibration", "version": 1,
    "offset_s": "junk", "pairing_offset_scans": 99, "gamma_min_deg": 50, "gamma_max_deg": 0,
    "timing": {"pairing_offset_scans": 3, "first_scan_id": 1, "offset_s": 0.01,
               "offset_timestamps_s": 0, "encoder_latency_s": 0},
    "mechanics": {"gamma_min_deg": -20, "gamma_max_deg": 40, "encoder_v_min": 1,
                  "encoder_v_max": 4}})",
                                                                 "n");
  EXPECT_EQ(nested.timing->pairing_offset_scans, 3);
  EXPECT_EQ(nested.timing->offset_s, 0.01);
  EXPECT_EQ(nested.mechanics->gamma_min_deg, -20);
  // Flat only: parts built from them (the rest zero / nominal).
  const cl::LaserCalibration flat = cl::parse_calibration_json(R"({
    "format": "chronoscan-laser-calibration", "version": 1,
    "offset_s": 0.02, "pairing_offset_scans": -4, "gamma_min_deg": -30, "gamma_max_deg": 40})",
                                                               "f");
  ASSERT_TRUE(flat.timing && flat.mechanics);
  EXPECT_EQ(flat.timing->pairing_offset_scans, -4);
  EXPECT_EQ(flat.timing->offset_s, 0.02);
  EXPECT_EQ(flat.timing->first_scan_id, 0u);
  EXPECT_EQ(flat.mechanics->gamma_min_deg, -30);
  EXPECT_EQ(flat.mechanics->gamma_max_deg, 40);
  EXPECT_EQ(flat.mechanics->encoder_v_min, cl::nominal_mechanics().encoder_v_min);
  EXPECT_FALSE(flat.T_vehicle_nodder);
}

TEST(CalibrationIo, ErrorsNameSourceAndKey) {
  const std::string head = R"({"format":"chronoscan-laser-calibration","version":1,)";
  const std::string timing_ok =
      R"("pairing_offset_scans":1,"first_scan_id":2,"offset_s":0.1,"offset_timestamps_s":0.1,)";
  const std::string mech_ok = R"("gamma_min_deg":-26,"gamma_max_deg":44,"encoder_v_min":0.5,)";
  struct Case {
    std::string text;
    std::string expect;  // the whole prefix "cal.json: key: ..."
  } cases[] = {
      {"", "cal.json: invalid JSON"},
      {"{", "cal.json: invalid JSON"},
      {"[1,2]", "cal.json: expected a JSON object at the top level"},
      {std::string(100, '[') + std::string(100, ']'), "cal.json: nested deeper than 64 levels"},
      {R"({"version":1})", "cal.json: format: missing"},
      {R"({"format":"other","version":1})",
       "cal.json: format: expected \"chronoscan-laser-calibration\""},
      {R"({"format":"chronoscan-laser-calibration"})", "cal.json: version: missing"},
      {R"({"format":"chronoscan-laser-calibration","version":2})",
       "cal.json: version: unsupported version 2"},
      {R"({"format":"chronoscan-laser-calibration","version":"1"})",
       "cal.json: version: expected an integer"},
      {R"({"format":"chronoscan-laser-calibration","version":1.5})",
       "cal.json: version: expected an integer"},
      {head + R"("timing":[]})", "cal.json: timing: expected an object"},
      {head + R"("timing":{}})", "cal.json: timing.pairing_offset_scans: missing"},
      {head + R"("timing":{"pairing_offset_scans":1.5}})",
       "cal.json: timing.pairing_offset_scans: expected an integer"},
      {head + R"("timing":{"pairing_offset_scans":3000000000}})",
       "cal.json: timing.pairing_offset_scans: out of range"},
      {head + R"("timing":{"pairing_offset_scans":1,"first_scan_id":-1}})",
       "cal.json: timing.first_scan_id: -1 out of range"},
      {head + R"("timing":{"pairing_offset_scans":1,"first_scan_id":4294967296}})",
       "cal.json: timing.first_scan_id: out of range"},
      {head + R"("timing":{"pairing_offset_scans":1,"first_scan_id":2,"offset_s":"x"}})",
       "cal.json: timing.offset_s: expected a number"},
      {head + R"("timing":{"pairing_offset_scans":1,"first_scan_id":2,"offset_s":1e999}})",
       "cal.json: invalid JSON"},
      {head + R"("timing":{)" + timing_ok + R"("encoder_latency_s":null}})",
       "cal.json: timing.encoder_latency_s: expected a number"},
      {head + R"("timing":{)" + timing_ok + "}}", "cal.json: invalid JSON"},
      {head + R"("mechanics":{)" + mech_ok + R"("encoder_v_max":true}})",
       "cal.json: mechanics.encoder_v_max: expected a number"},
      {head + R"("mechanics":{)" + mech_ok + R"("encoder_v_max":0.5}})", "cal.json: mechanics: "},
      {head +
           R"("mechanics":{"gamma_min_deg":50,"gamma_max_deg":44,"encoder_v_min":0.5,"encoder_v_max":4}})",
       "cal.json: mechanics: "},
      {head + R"("gamma_min_deg":-26})", "cal.json: gamma_max_deg: missing"},
      {head + R"("offset_s":"x"})", "cal.json: offset_s: expected a number"},
      {head + R"("T_vehicle_nodder":{"xyz_m":[0,0]}})",
       "cal.json: T_vehicle_nodder.xyz_m: expected an array of 3 numbers"},
      {head + R"("T_vehicle_nodder":{"xyz_m":[0,0,"z"]}})",
       "cal.json: T_vehicle_nodder.xyz_m[2]: expected a number"},
      {head + R"("T_vehicle_nodder":{"xyz_m":[0,0,0]}})",
       "cal.json: T_vehicle_nodder.rpy_deg: missing"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind(c.expect, 0), 0u) << e;
  }
}

TEST(CalibrationIo, WriteAndReadFiles) {
  chronoscan::testing::TempDir dir("cal");
  const std::string path = dir.file("cal.json");
  cl::write_calibration(path, full());
  expect_equal(full(), cl::read_calibration(path));
  // Overwrite with fewer parts: atomically replaced.
  cl::LaserCalibration mech_only;
  mech_only.mechanics = cl::nominal_mechanics();
  cl::write_calibration(path, mech_only);
  expect_equal(mech_only, cl::read_calibration(path));
  EXPECT_THROW(cl::read_calibration(dir.file("missing.json")), cl::CalibrationError);
  EXPECT_THROW(cl::write_calibration(dir.file("no/dir/cal.json"), full()), cl::CalibrationError);
  std::ofstream(dir.file("bad.json"))
      << R"({"format":"chronoscan-laser-calibration","version":1,"timing":3})";
  try {
    cl::read_calibration(dir.file("bad.json"));
    FAIL();
  } catch (const cl::CalibrationError& e) {
    EXPECT_EQ(std::string(e.what()), dir.file("bad.json") + ": timing: expected an object");
  }
}

// The capture fingerprint: 16 hex digits in the file, round-tripped exactly (a 64-bit value
// that a JSON number would not carry), optional, and rejected when malformed.
TEST(CalibrationIo, CaptureFingerprintRoundTripsAndIsChecked) {
  cl::LaserCalibration c;
  cl::TimingCalibration t;
  t.pairing_offset_scans = 3;
  t.first_scan_id = 1002;
  t.capture_fingerprint = 0xfedcba9876543210ULL;
  c.timing = t;
  const std::string text = cl::format_calibration_json(c);
  EXPECT_NE(text.find("\"fedcba9876543210\""), std::string::npos) << text;
  const cl::LaserCalibration back = cl::parse_calibration_json(text, "fp.json");
  ASSERT_TRUE(back.timing);
  EXPECT_EQ(back.timing->capture_fingerprint, 0xfedcba9876543210ULL);
  // Absent: 0 (not recorded), and not written.
  c.timing->capture_fingerprint = 0;
  const std::string none = cl::format_calibration_json(c);
  EXPECT_EQ(none.find("capture_fingerprint"), std::string::npos);
  EXPECT_EQ(cl::parse_calibration_json(none, "fp.json").timing->capture_fingerprint, 0u);
  for (const char* bad : {"\"123\"", "\"zzzzzzzzzzzzzzzz\"", "12345", "\"0123456789abcdef0\""}) {
    SCOPED_TRACE(bad);
    nlohmann::json j = nlohmann::json::parse(text);
    j["timing"]["capture_fingerprint"] = nlohmann::json::parse(bad);
    try {
      cl::parse_calibration_json(j.dump(), "fp.json");
      ADD_FAILURE() << "accepted";
    } catch (const cl::CalibrationError& e) {
      EXPECT_NE(std::string(e.what()).find("fp.json: timing.capture_fingerprint"),
                std::string::npos)
          << e.what();
    }
  }
}
