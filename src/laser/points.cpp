// Point generation, thesis sec. 3.3.3 (docs/laser.md, "Point generation").
#include "chronoscan/laser/points.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/common/parallel.hpp"
#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/stripe.hpp"

namespace chronoscan::laser {

namespace {
constexpr double kDeg = M_PI / 180.0;
/// Scans per chunk of the parallel loop (fewer are not worth a thread).
constexpr std::size_t kScansPerChunk = 64;

// Per-scan work item: where its points go in the output.
struct ScanJob {
  std::size_t scan = 0;
  std::size_t out = 0;  // first output index
  long k0 = 0;          // encoder index of this scan's sweep start
};

// What one scan's beams share: the sweep's start time, the vehicle poses at the sweep's ends
// and the elevation at its first beam.
struct SweepFrame {
  double t_start = 0;
  Isometry3 pose0 = Isometry3::Identity(), pose1 = Isometry3::Identity();
  Eigen::Quaterniond q0, q1;
  double s_ref = 0, c_ref = 0, g_ref = 0;
};

// sin and cos of the elevation g from those of the scan's first beam (g_ref): across one
// sweep it changes by at most ~0.02 rad, where seven Taylor terms are exact to rounding (and
// cost a fraction of a libm call).
void sin_cos_near(double g, const SweepFrame& f, double& sg, double& cg) {
  const double d = g - f.g_ref;
  if (std::abs(d) < 0.1) {
    const double d2 = d * d;
    const double sd = d * (1 - d2 / 6 * (1 - d2 / 20 * (1 - d2 / 42)));
    const double cd = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30 * (1 - d2 / 56)));
    sg = f.s_ref * cd + f.c_ref * sd;
    cg = f.c_ref * cd - f.s_ref * sd;
  } else {
    sg = std::sin(g);
    cg = std::cos(g);
  }
}

// The stages of generate_points_into, with their state.
struct PointGeneration {
  const RawLog& log;
  const LaserCalibration& cal;
  const PointOptions& o;
  const Trajectory* trajectory;
  cloud::PointCloud& out;

  PointGeneration(const RawLog& l, const LaserCalibration& c, const PointOptions& opts,
                  const Trajectory* tr, cloud::PointCloud& o_)
      : log(l), cal(c), o(opts), trajectory(tr), out(o_) {}

  PointSummary sum;
  std::vector<double> scan_ids, beams;  // the per-point ID columns (reused buffers)
  std::uint32_t first = 0;              // the log's first scan ID
  Eigen::Matrix3d R_vn;
  Vec3 t_vn;
  std::vector<double> elev;  // elevations (radians) of the encoder samples
  StreamAxis axis;           // the encoder's jitter-free time axis
  double T = 0, shift = 0, lat = 0;
  // Beam angle tables per interleave (0..3): cos, sin and the fraction of the revolution.
  std::vector<double> ctab[4], stab[4], ftab[4];
  std::uint32_t rmin = 0;  // mm
  std::vector<ScanJob> jobs;

  void check_calibration() const;
  void clear_output();
  bool empty_log() const { return log.scans.empty() || log.encoder.size() < 2; }
  void check_capture() const;
  void prepare_geometry();
  bool kept(const ScanRecord& sc, std::uint16_t v) const;
  void plan_scans();
  void allocate_output();
  double elevation(double k) const;
  SweepFrame sweep_frame(const ScanJob& job) const;
  void generate_scan(const ScanJob& job);
  void finish(PointSummary* summary);
};

void PointGeneration::check_calibration() const {
  if (!cal.timing)
    throw std::invalid_argument("generate_points: the calibration has no timing part");
  if (!cal.mechanics)
    throw std::invalid_argument("generate_points: the calibration has no mechanics part");
  if (const std::string m = cal.mechanics->validate(); !m.empty())
    throw std::invalid_argument("generate_points: mechanics: " + m);
}

// Keep the buffers (and their pages): a caller that reuses `out` pays no allocation.
void PointGeneration::clear_output() {
  out.points.clear();
  out.normals.clear();
  out.colors.clear();
  out.viewpoints.clear();
  out.times.clear();
  for (auto& e : out.extra) {
    if (e.name == "scan_id") scan_ids.swap(e.values);
    if (e.name == "beam") beams.swap(e.values);
  }
  out.extra.clear();
}

void PointGeneration::check_capture() const {
  if (cal.timing->first_scan_id != first)
    throw std::invalid_argument(
        "generate_points: the timing calibration was made on another capture (its first scan ID "
        "is " +
        std::to_string(cal.timing->first_scan_id) + ", this log's is " + std::to_string(first) +
        "); run calibrate-timing on this log");
  if (cal.timing->capture_fingerprint != 0 &&
      cal.timing->capture_fingerprint != capture_fingerprint(log))
    throw std::invalid_argument(
        "generate_points: the timing calibration was made on another capture (its capture "
        "fingerprint differs from this log's); run calibrate-timing on this log");
}

void PointGeneration::prepare_geometry() {
  const Isometry3 T_vn = cal.T_vehicle_nodder ? *cal.T_vehicle_nodder : mount_transform(log.header);
  R_vn = T_vn.rotation();
  t_vn = T_vn.translation();
  const std::size_t M = log.encoder.size();
  elev.resize(M);
  for (std::size_t i = 0; i < M; ++i)
    elev[i] = cal.mechanics->elevation_deg(log.encoder[i].voltage) * kDeg;
  axis = encoder_axis(log);
  T = axis.period_s > 0 ? axis.period_s : 1.0 / log.header.mirror_hz;
  shift = o.time_shift_s / T;  // in revolutions
  lat = cal.timing->encoder_latency_s;
  for (int il = 0; il < 4; ++il) {
    for (int i = 0; i < 181; ++i) {
      const double th = 0.25 * il + i;
      ctab[il].push_back(std::cos(th * kDeg));
      stab[il].push_back(std::sin(th * kDeg));
      ftab[il].push_back(th / 360.0);
    }
  }
  rmin = static_cast<std::uint32_t>(std::max(0.0, std::ceil(o.min_range_m * 1000)));
}

// Whether a return becomes a point: not kNoReturn, within [min_range_m, max_range_m].
bool PointGeneration::kept(const ScanRecord& sc, std::uint16_t v) const {
  const double unit = 0.001 * sc.range_unit_mm;
  const double r = v * unit;
  return v != kNoReturn && v * static_cast<std::uint32_t>(sc.range_unit_mm) >= rmin &&
         r <= o.max_range_m;
}

// Which scans can be paired (the encoder samples around their sweep exist), and where their
// points go.
void PointGeneration::plan_scans() {
  const int p = cal.timing->pairing_offset_scans;
  const std::size_t M = log.encoder.size();
  jobs.reserve(log.scans.size());
  std::size_t total = 0;
  for (std::size_t s = 0; s < log.scans.size(); ++s) {
    const ScanRecord& sc = log.scans[s];
    const long k0 = static_cast<long>(sc.scan_id - first) + p;
    const double kmin = static_cast<double>(k0) + shift, kmax = kmin + 0.5;
    if (kmin < 0 || kmax > static_cast<double>(M - 1)) {
      ++sum.scans_unpaired;
      continue;
    }
    std::size_t n = 0;
    for (std::uint16_t v : sc.ranges)
      if (kept(sc, v)) ++n;
    sum.returns_dropped += sc.ranges.size() - n;
    jobs.push_back({s, total, k0});
    total += n;
  }
  sum.scans_used = jobs.size();
  sum.points = total;
}

void PointGeneration::allocate_output() {
  out.points.resize(sum.points);
  out.viewpoints.resize(sum.points);
  out.times.resize(sum.points);
  if (o.per_point_ids) {
    scan_ids.resize(sum.points);
    beams.resize(sum.points);
  }
}

// The elevation at fractional encoder index k: Catmull-Rom (sec. 3.3.3: interpolate across
// the sweep) or linear.
double PointGeneration::elevation(double k) const {
  if (o.cubic) return interpolate_elevation(elev, k);
  const std::size_t kk = std::min(static_cast<std::size_t>(k), elev.size() - 2);
  const double w = k - static_cast<double>(kk);
  return elev[kk] + w * (elev[kk + 1] - elev[kk]);
}

// The scan's sweep lies between encoder samples k0 and k0 + 1 (+ shift): the poses at its
// ends, and the elevation of its first beam.
SweepFrame PointGeneration::sweep_frame(const ScanJob& job) const {
  SweepFrame f;
  f.t_start = axis.at(static_cast<double>(job.k0) + shift) - lat;
  if (trajectory) {
    f.pose0 = trajectory->at(f.t_start);
    f.pose1 = trajectory->at(f.t_start + 0.5 * T);
  }
  f.q0 = Eigen::Quaterniond(f.pose0.rotation());
  f.q1 = Eigen::Quaterniond(f.pose1.rotation());
  f.g_ref = interpolate_elevation(elev, static_cast<double>(job.k0) + shift);
  f.s_ref = std::sin(f.g_ref);
  f.c_ref = std::cos(f.g_ref);
  return f;
}

// One scan's points, into its own range of the output (scans run in parallel).
void PointGeneration::generate_scan(const ScanJob& job) {
  const ScanRecord& sc = log.scans[job.scan];
  const int il = sc.interleave & 3;
  const double unit = 0.001 * sc.range_unit_mm;
  const SweepFrame fr = sweep_frame(job);
  std::size_t o_i = job.out;
  for (std::size_t i = 0; i < sc.ranges.size(); ++i) {
    const std::uint16_t v = sc.ranges[i];
    if (!kept(sc, v)) continue;
    const double r = v * unit;
    const double f = ftab[il][i];
    const double g = elevation(static_cast<double>(job.k0) + f + shift);
    double sg, cg;
    sin_cos_near(g, fr, sg, cg);
    const double h = r * stab[il][i];
    const Vec3 pn(r * ctab[il][i], h * cg, h * sg);
    Vec3 pv = R_vn * pn + t_vn;
    Vec3 origin = t_vn;
    if (trajectory) {
      const double a = 2 * f;  // fraction of the half-revolution sweep
      const Eigen::Quaterniond q = fr.q0.slerp(a, fr.q1);
      const Vec3 tr = (1 - a) * fr.pose0.translation() + a * fr.pose1.translation();
      pv = q * pv + tr;
      origin = q * origin + tr;
    }
    out.points[o_i] = pv;
    out.viewpoints[o_i] = origin;
    out.times[o_i] = fr.t_start + f * T;
    if (o.per_point_ids) {
      scan_ids[o_i] = sc.scan_id;
      beams[o_i] = static_cast<double>(i);
    }
    ++o_i;
  }
}

void PointGeneration::finish(PointSummary* summary) {
  if (o.per_point_ids) {
    out.extra.push_back({"scan_id", "uint", std::move(scan_ids)});
    out.extra.push_back({"beam", "ushort", std::move(beams)});
  }
  if (summary) *summary = sum;
}

}  // namespace

void generate_points_into(const RawLog& log, const LaserCalibration& cal, const PointOptions& o,
                          const Trajectory* trajectory, PointSummary* summary,
                          cloud::PointCloud& out) {
  PointGeneration g(log, cal, o, trajectory, out);
  g.check_calibration();
  g.clear_output();
  if (g.empty_log()) {
    if (summary) *summary = g.sum;
    return;
  }
  g.first = log.scans.front().scan_id;
  g.check_capture();
  g.prepare_geometry();
  g.plan_scans();
  g.allocate_output();
  // Each scan writes only its own output range: the result does not depend on the threads.
  const unsigned threads = o.threads > 0 ? static_cast<unsigned>(o.threads) : 0;
  common::parallel_for(
      g.jobs.size(),
      [&g](std::size_t j0, std::size_t j1) {
        for (std::size_t j = j0; j < j1; ++j) g.generate_scan(g.jobs[j]);
      },
      threads, kScansPerChunk);
  g.finish(summary);
}

cloud::PointCloud generate_points(const RawLog& log, const LaserCalibration& cal,
                                  const PointOptions& o, const Trajectory* trajectory,
                                  PointSummary* summary) {
  cloud::PointCloud out;
  generate_points_into(log, cal, o, trajectory, summary, out);
  return out;
}

}  // namespace chronoscan::laser
