// data/mrpt_scans: converts the 2D laser scans (and the wheel odometry) of an MRPT rawlog
// into chronoscan's CSV files, reading the rawlog with MRPT's own library (mrpt-obs). Built
// and run by data/fetch.sh on the real SICK rawlogs that Debian's mrpt-common ships; it does
// not link chronoscan (standalone, MRPT only).
//
//   mrpt_scans [--sensor LABEL] RAWLOG SCANS.csv [ODOMETRY.csv]
//   mrpt_scans --info RAWLOG
//
// SCANS.csv: docs/laser-formats.md "2D scan files" (include/chronoscan/laser/scan_log_2d.hpp):
//   t,angle_min,angle_step,n,r0,...,r(n-1)
// t in seconds from the first converted scan; beam i at angle_min + i angle_step (radians,
// anticlockwise, 0 = the scanner's x axis, ahead): MRPT's scans span [-aperture/2,
// +aperture/2] over N beams, anticlockwise if rightToLeft (clockwise scans are written in
// reverse beam order so that the step is positive); MRPT's invalid returns and ranges at or
// beyond maxRange are written as 0 (no return).
// ODOMETRY.csv: docs/laser-formats.md "Odometry files" (include/chronoscan/laser/odometry.hpp):
//   t,x,y,yaw
// in the same clock as the scans; the poses are the accumulated CActionRobotMovement2D
// increments (the pose is 0,0,0 before the first one) or CObservationOdometry's absolute
// readings; yaw is the robot's heading (its +x, forward, from world +x), unwrapped. The
// velocities that some rawlogs carry are not written: in the old rawlogs that mrpt-common
// ships they are not measurements (e.g. 1.7e-39 m/s in uwb_ro-localization_demo).
// Samples whose time stamp does not increase are dropped.
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CRawlog.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/system/datetime.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

using mrpt::obs::CObservation;
using mrpt::obs::CObservation2DRangeScan;
using mrpt::obs::CRawlog;

struct ScanRow {
  double stamp_s = 0;  ///< MRPT's clock (seconds since 1970)
  double angle_min_rad = 0, angle_step_rad = 0;
  std::vector<float> ranges_m;  ///< 0 = no return
};

struct OdometryRow {
  double stamp_s = 0;
  double x_m = 0, y_m = 0, yaw_rad = 0;
};

struct SensorInfo {
  std::size_t scans = 0;
  std::size_t beams = 0;
  double aperture_deg = 0, max_range_m = 0;
  bool right_to_left = true;
  std::string sensor_pose;
};

/// The whole conversion's state: the rawlog walked in order.
struct Conversion {
  std::string wanted_label;  ///< empty = the first 2D scanner seen
  std::map<std::string, SensorInfo> sensors;
  std::vector<ScanRow> scans;
  std::vector<OdometryRow> odometry;
  mrpt::poses::CPose2D pose_from_increments;
  bool have_increments = false, have_absolute = false;
  std::size_t skipped_stamps = 0;  ///< samples without a usable time stamp
  std::size_t entries = 0;

  void observation(const CObservation::Ptr& obs);
  void actions(const mrpt::obs::CActionCollection& actions);
  void scan(const CObservation2DRangeScan& scan);
  void add_odometry(mrpt::system::TTimeStamp stamp, const mrpt::poses::CPose2D& pose);
};

bool valid(mrpt::system::TTimeStamp stamp) {
  return stamp != INVALID_TIMESTAMP && mrpt::Clock::toDouble(stamp) > 0;
}

void Conversion::scan(const CObservation2DRangeScan& s) {
  SensorInfo& info = sensors[s.sensorLabel];
  const std::size_t n = s.getScanSize();
  if (info.scans++ == 0) {
    info.beams = n;
    info.aperture_deg = s.aperture * 180.0 / M_PI;
    info.max_range_m = s.maxRange;
    info.right_to_left = s.rightToLeft;
    std::ostringstream pose;
    pose << s.sensorPose;
    info.sensor_pose = pose.str();
  }
  if (wanted_label.empty()) wanted_label = s.sensorLabel;
  if (s.sensorLabel != wanted_label || n == 0) return;
  if (!valid(s.timestamp)) {
    ++skipped_stamps;
    return;
  }
  ScanRow row;
  row.stamp_s = mrpt::Clock::toDouble(s.timestamp);
  const double aperture_rad = s.aperture;
  row.angle_step_rad = n > 1 ? aperture_rad / static_cast<double>(n - 1) : 0;
  row.angle_min_rad = -0.5 * aperture_rad;
  row.ranges_m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t beam = s.rightToLeft ? i : n - 1 - i;  // anticlockwise order
    const float r = s.getScanRange(beam);
    const bool ok = s.getScanRangeValidity(beam) && std::isfinite(r) && r > 0 && r < s.maxRange;
    row.ranges_m[i] = ok ? r : 0.0f;
  }
  scans.push_back(std::move(row));
}

void Conversion::add_odometry(mrpt::system::TTimeStamp stamp, const mrpt::poses::CPose2D& pose) {
  if (!valid(stamp)) {
    ++skipped_stamps;
    return;
  }
  OdometryRow row;
  row.stamp_s = mrpt::Clock::toDouble(stamp);
  row.x_m = pose.x();
  row.y_m = pose.y();
  row.yaw_rad = pose.phi();
  odometry.push_back(row);
}

void Conversion::observation(const CObservation::Ptr& obs) {
  if (!obs) return;
  if (const auto* s = dynamic_cast<const CObservation2DRangeScan*>(obs.get())) {
    scan(*s);
  } else if (const auto* o = dynamic_cast<const mrpt::obs::CObservationOdometry*>(obs.get())) {
    have_absolute = true;
    add_odometry(o->timestamp, o->odometry);
  }
}

void Conversion::actions(const mrpt::obs::CActionCollection& collection) {
  for (auto it = collection.begin(); it != collection.end(); ++it) {
    const auto* move = dynamic_cast<const mrpt::obs::CActionRobotMovement2D*>(it->get());
    if (!move) continue;
    mrpt::poses::CPose2D increment = move->rawOdometryIncrementReading;
    if (move->estimationMethod != mrpt::obs::CActionRobotMovement2D::emOdometry && move->poseChange)
      increment = move->poseChange->getMeanVal();
    pose_from_increments = pose_from_increments + increment;
    have_increments = true;
    add_odometry(move->timestamp, pose_from_increments);
  }
}

void walk(const CRawlog& rawlog, Conversion& c) {
  c.entries = rawlog.size();
  for (std::size_t i = 0; i < rawlog.size(); ++i) {
    switch (rawlog.getType(i)) {
      case CRawlog::etSensoryFrame: {
        const auto frame = rawlog.getAsObservations(i);
        for (auto it = frame->begin(); it != frame->end(); ++it) c.observation(*it);
        break;
      }
      case CRawlog::etActionCollection:
        c.actions(*rawlog.getAsAction(i));
        break;
      case CRawlog::etObservation:
        c.observation(rawlog.getAsObservation(i));
        break;
      default:
        break;
    }
  }
}

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string g9(float v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
}

std::string scans_csv(const Conversion& c, const std::string& source) {
  const SensorInfo& info = c.sensors.at(c.wanted_label);
  std::string out = "# " + std::to_string(c.scans.size()) + " scans of sensor '" + c.wanted_label +
                    "' from " + source + "\n";
  out += "# converted by data/mrpt_scans (MRPT's mrpt-obs): " + std::to_string(info.beams) +
         " beams over " + g17(info.aperture_deg) + " deg, maxRange " + g17(info.max_range_m) +
         " m, " + (info.right_to_left ? "rightToLeft" : "clockwise (beams reversed)") +
         ", sensorPose on the robot " + info.sensor_pose + "\n";
  out += "t,angle_min,angle_step,n,ranges\n";
  const double t0 = c.scans.front().stamp_s;
  for (const ScanRow& s : c.scans) {
    out += g17(s.stamp_s - t0) + "," + g17(s.angle_min_rad) + "," + g17(s.angle_step_rad) + "," +
           std::to_string(s.ranges_m.size());
    for (const float r : s.ranges_m) out += "," + g9(r);
    out += "\n";
  }
  return out;
}

/// Odometry rows in increasing time (rows whose stamp does not increase are dropped), yaw
/// unwrapped.
std::string odometry_csv(const Conversion& c, const std::string& source, std::size_t* dropped) {
  const double t0 = c.scans.front().stamp_s;
  std::vector<OdometryRow> rows;
  for (OdometryRow r : c.odometry) {
    if (!rows.empty() && !(r.stamp_s > rows.back().stamp_s)) {
      ++*dropped;
      continue;
    }
    if (!rows.empty()) {
      const double prev = rows.back().yaw_rad;
      r.yaw_rad = prev + std::remainder(r.yaw_rad - prev, 2 * M_PI);
    }
    rows.push_back(r);
  }
  std::string out = "# " + std::to_string(rows.size()) + " odometry samples from " + source + " (" +
                    (c.have_increments ? "CActionRobotMovement2D increments, accumulated"
                                       : "CObservationOdometry") +
                    "), converted by data/mrpt_scans; t from the first scan\n";
  out += "t,x,y,yaw\n";
  for (const OdometryRow& r : rows) {
    out += g17(r.stamp_s - t0) + "," + g17(r.x_m) + "," + g17(r.y_m) + "," + g17(r.yaw_rad) + "\n";
  }
  return out;
}

void print_info(const Conversion& c, const std::string& path) {
  std::printf("%s: %zu entries, %zu odometry samples (%s), %zu without time stamps\n", path.c_str(),
              c.entries, c.odometry.size(),
              c.have_increments ? "increments" : (c.have_absolute ? "absolute" : "none"),
              c.skipped_stamps);
  for (const auto& [label, s] : c.sensors)
    std::printf(
        "  2D scanner '%s': %zu scans, %zu beams, aperture %.3f deg, maxRange %.1f m, %s, "
        "sensorPose %s\n",
        label.c_str(), s.scans, s.beams, s.aperture_deg, s.max_range_m,
        s.right_to_left ? "rightToLeft" : "clockwise", s.sensor_pose.c_str());
  if (!c.scans.empty())
    std::printf("  converted sensor '%s': %zu scans over %.3f s\n", c.wanted_label.c_str(),
                c.scans.size(), c.scans.back().stamp_s - c.scans.front().stamp_s);
}

int usage() {
  std::fprintf(stderr,
               "usage: mrpt_scans [--sensor LABEL] RAWLOG SCANS.csv [ODOMETRY.csv]\n"
               "       mrpt_scans --info RAWLOG\n");
  return 2;
}

int run(int argc, char** argv) {
  std::vector<std::string> args;
  bool info = false;
  Conversion c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--info") {
      info = true;
    } else if (a == "--sensor" && i + 1 < argc) {
      c.wanted_label = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      return usage();
    } else {
      args.push_back(a);
    }
  }
  if (args.empty() || (info ? args.size() != 1 : args.size() < 2 || args.size() > 3))
    return usage();
  CRawlog rawlog;
  if (!rawlog.loadFromRawLogFile(args[0]))
    throw std::runtime_error("MRPT cannot read the rawlog " + args[0]);
  walk(rawlog, c);
  if (info) {
    print_info(c, args[0]);
    return 0;
  }
  if (c.scans.empty())
    throw std::runtime_error(args[0] + ": no time-stamped 2D range scans" +
                             (c.wanted_label.empty() ? "" : " of sensor '" + c.wanted_label + "'"));
  for (std::size_t i = 1; i < c.scans.size(); ++i)
    if (c.scans[i].stamp_s < c.scans[i - 1].stamp_s)
      throw std::runtime_error(args[0] + ": scan " + std::to_string(i) + " goes back in time");
  write_atomically(args[1], scans_csv(c, args[0]));
  std::printf("mrpt_scans: %s: %zu scans\n", args[1].c_str(), c.scans.size());
  if (args.size() == 3) {
    if (c.odometry.empty()) throw std::runtime_error(args[0] + ": no time-stamped odometry");
    std::size_t dropped = 0;
    write_atomically(args[2], odometry_csv(c, args[0], &dropped));
    std::printf("mrpt_scans: %s: %zu odometry samples (%zu with a repeated time stamp dropped)\n",
                args[2].c_str(), c.odometry.size() - dropped, dropped);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mrpt_scans: error: %s\n", e.what());
    return 1;
  }
}
