// The laser calibration file (docs/laser-formats.md, "Calibration file"): one JSON document
// with optional timing, mechanics and mount parts.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/calibration.hpp"

namespace chronoscan::laser {
namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kFormat = "chronoscan-laser-calibration";
/// Deeper nesting than this is refused before the JSON parser sees it (a calibration file
/// nests three levels; the limit keeps hostile input from exhausting the stack).
constexpr int kMaxDepth = 64;

/// The deepest nesting of arrays/objects in `text`, outside strings (a pre-check only; the
/// JSON parser does the real syntax checking).
int nesting_depth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escape = false;
  for (char c : text) {
    if (in_string) {
      if (escape)
        escape = false;
      else if (c == '\\')
        escape = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

class Reader {
 public:
  explicit Reader(std::string_view source) : source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    std::string m(source_);
    m += ": ";
    if (!key.empty()) m += key + ": ";
    throw CalibrationError(m + what);
  }

  const Json& object(const Json& parent, const std::string& prefix, const char* key) const {
    const Json& v = parent.at(key);
    if (!v.is_object()) fail(prefix + key, "expected an object");
    return v;
  }

  const Json& member(const Json& obj, const std::string& prefix, const char* key) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail(prefix + key, "missing");
    return *it;
  }

  double number(const Json& v, const std::string& key) const {
    if (!v.is_number()) fail(key, "expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(key, "expected a finite number");
    return d;
  }
  double number(const Json& obj, const std::string& prefix, const char* key) const {
    return number(member(obj, prefix, key), prefix + key);
  }

  std::int64_t integer(const Json& v, const std::string& key, std::int64_t lo,
                       std::int64_t hi) const {
    std::int64_t i = 0;
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(hi)) fail(key, "out of range");
      i = static_cast<std::int64_t>(u);
    } else if (v.is_number_integer()) {
      i = v.get<std::int64_t>();
    } else {
      fail(key, "expected an integer");
    }
    if (i < lo || i > hi)
      fail(key, std::to_string(i) + " out of range [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
    return i;
  }
  std::int64_t integer(const Json& obj, const std::string& prefix, const char* key, std::int64_t lo,
                       std::int64_t hi) const {
    return integer(member(obj, prefix, key), prefix + key, lo, hi);
  }

  void vec3(const Json& obj, const std::string& prefix, const char* key, double out[3]) const {
    const Json& v = member(obj, prefix, key);
    const std::string name = prefix + key;
    if (!v.is_array() || v.size() != 3) fail(name, "expected an array of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i) out[i] = number(v[i], name + "[" + std::to_string(i) + "]");
  }

  void check_mechanics(const NodderMechanics& m, const std::string& key) const {
    const std::string why = m.validate();
    if (!why.empty()) fail(key, why);
  }

  LaserCalibration run(std::string_view text) const {
    if (nesting_depth(text) > kMaxDepth)
      fail("", "nested deeper than " + std::to_string(kMaxDepth) + " levels");
    Json doc;
    try {
      doc = Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
      fail("", std::string("invalid JSON: ") + e.what());
    }
    if (!doc.is_object()) fail("", "expected a JSON object at the top level");
    {
      const Json& f = member(doc, "", "format");
      if (!f.is_string() || f.get<std::string>() != kFormat)
        fail("format", std::string("expected \"") + kFormat + "\"");
      const std::int64_t version =
          integer(member(doc, "", "version"), "version", std::numeric_limits<std::int64_t>::min(),
                  std::numeric_limits<std::int64_t>::max());
      if (version != kCalibrationVersion)
        fail("version", "unsupported version " + std::to_string(version) + " (expected " +
                            std::to_string(kCalibrationVersion) + ")");
    }
    constexpr std::int64_t kIntMin = std::numeric_limits<int>::min();
    constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();
    LaserCalibration cal;

    if (doc.contains("timing")) {
      const Json& t = object(doc, "", "timing");
      const std::string p = "timing.";
      TimingCalibration tc;
      tc.pairing_offset_scans =
          static_cast<int>(integer(t, p, "pairing_offset_scans", kIntMin, kIntMax));
      tc.first_scan_id = static_cast<std::uint32_t>(
          integer(t, p, "first_scan_id", 0, std::numeric_limits<std::uint32_t>::max()));
      tc.offset_s = number(t, p, "offset_s");
      tc.offset_timestamps_s = number(t, p, "offset_timestamps_s");
      tc.encoder_latency_s = number(t, p, "encoder_latency_s");
      if (t.contains("capture_fingerprint")) {
        const Json& f = t["capture_fingerprint"];
        const std::string key = p + "capture_fingerprint";
        if (!f.is_string()) fail(key, "expected a string of 16 hex digits");
        const std::string hex = f.get<std::string>();
        if (hex.size() != 16 ||
            hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
          fail(key, "expected 16 hex digits");
        tc.capture_fingerprint = std::stoull(hex, nullptr, 16);
      }
      cal.timing = tc;
    } else if (doc.contains("offset_s") || doc.contains("pairing_offset_scans")) {
      // Flat convenience keys only (a file written by another tool).
      TimingCalibration tc;
      if (doc.contains("pairing_offset_scans"))
        tc.pairing_offset_scans =
            static_cast<int>(integer(doc, "", "pairing_offset_scans", kIntMin, kIntMax));
      if (doc.contains("offset_s")) tc.offset_s = number(doc, "", "offset_s");
      cal.timing = tc;
    }

    if (doc.contains("mechanics")) {
      const Json& m = object(doc, "", "mechanics");
      const std::string p = "mechanics.";
      NodderMechanics nm;
      nm.gamma_min_deg = number(m, p, "gamma_min_deg");
      nm.gamma_max_deg = number(m, p, "gamma_max_deg");
      nm.encoder_v_min = number(m, p, "encoder_v_min");
      nm.encoder_v_max = number(m, p, "encoder_v_max");
      check_mechanics(nm, "mechanics");
      cal.mechanics = nm;
    } else if (doc.contains("gamma_min_deg") || doc.contains("gamma_max_deg")) {
      // Flat keys: both limits needed; the encoder voltages stay nominal.
      NodderMechanics nm = nominal_mechanics();
      nm.gamma_min_deg = number(doc, "", "gamma_min_deg");
      nm.gamma_max_deg = number(doc, "", "gamma_max_deg");
      check_mechanics(nm, "gamma_min_deg");
      cal.mechanics = nm;
    }

    if (doc.contains("T_vehicle_nodder")) {
      const Json& m = object(doc, "", "T_vehicle_nodder");
      const std::string p = "T_vehicle_nodder.";
      double xyz[3], rpy[3];
      vec3(m, p, "xyz_m", xyz);
      vec3(m, p, "rpy_deg", rpy);
      Isometry3 iso = Isometry3::Identity();
      iso.linear() = pose_from_xyz_rpy(Vec3::Zero(), Vec3(rpy[0], rpy[1], rpy[2])).linear();
      iso.translation() = Vec3(xyz[0], xyz[1], xyz[2]);
      cal.T_vehicle_nodder = iso;
    }
    return cal;
  }

 private:
  std::string_view source_;
};

}  // namespace

LaserCalibration parse_calibration_json(std::string_view text, std::string_view source_name) {
  return Reader(source_name).run(text);
}

LaserCalibration read_calibration(const std::string& path) {
  return parse_calibration_json(common::read_file_as<CalibrationError>(path), path);
}

std::string format_calibration_json(const LaserCalibration& calibration) {
  Json doc = Json::object();
  doc["format"] = kFormat;
  doc["version"] = kCalibrationVersion;
  // Flat copies for external tools first, then the authoritative parts.
  if (calibration.timing) {
    doc["offset_s"] = calibration.timing->offset_s;
    doc["pairing_offset_scans"] = calibration.timing->pairing_offset_scans;
  }
  if (calibration.mechanics) {
    doc["gamma_min_deg"] = calibration.mechanics->gamma_min_deg;
    doc["gamma_max_deg"] = calibration.mechanics->gamma_max_deg;
  }
  if (calibration.timing) {
    const TimingCalibration& t = *calibration.timing;
    Json j = Json::object();
    j["pairing_offset_scans"] = t.pairing_offset_scans;
    j["first_scan_id"] = t.first_scan_id;
    j["offset_s"] = t.offset_s;
    j["offset_timestamps_s"] = t.offset_timestamps_s;
    j["encoder_latency_s"] = t.encoder_latency_s;
    if (t.capture_fingerprint != 0) {
      char buf[17];
      std::snprintf(buf, sizeof buf, "%016llx",
                    static_cast<unsigned long long>(t.capture_fingerprint));
      j["capture_fingerprint"] = buf;
    }
    doc["timing"] = j;
  }
  if (calibration.mechanics) {
    const NodderMechanics& m = *calibration.mechanics;
    Json j = Json::object();
    j["gamma_min_deg"] = m.gamma_min_deg;
    j["gamma_max_deg"] = m.gamma_max_deg;
    j["encoder_v_min"] = m.encoder_v_min;
    j["encoder_v_max"] = m.encoder_v_max;
    doc["mechanics"] = j;
  }
  if (calibration.T_vehicle_nodder) {
    const Isometry3& iso = *calibration.T_vehicle_nodder;
    const Vec3 t = iso.translation();
    const Vec3 rpy = rpy_deg_from_rotation(iso.linear());
    Json j = Json::object();
    j["xyz_m"] = Json::array({t.x(), t.y(), t.z()});
    j["rpy_deg"] = Json::array({rpy.x(), rpy.y(), rpy.z()});
    doc["T_vehicle_nodder"] = j;
  }
  return doc.dump(2) + "\n";
}

void write_calibration(const std::string& path, const LaserCalibration& calibration) {
  const std::string text = format_calibration_json(calibration);
  try {
    common::write_file_atomically(path, text);
  } catch (const std::runtime_error& e) {
    throw CalibrationError(e.what());
  }
}

}  // namespace chronoscan::laser
