// Point generation, thesis sec. 3.3.3 (docs/laser.md, "Point generation").
#include "chronoscan/laser/points.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/stripe.hpp"

namespace chronoscan::laser {

namespace {
constexpr double kDeg = M_PI / 180.0;

// Per-scan work item: where its points go in the output.
struct ScanJob {
  std::size_t scan = 0;
  std::size_t out = 0;  // first output index
  long k0 = 0;          // encoder index of this scan's sweep start
};

}  // namespace

void generate_points_into(const RawLog& log, const LaserCalibration& cal, const PointOptions& o,
                          const Trajectory* trajectory, PointSummary* summary,
                          cloud::PointCloud& out) {
  if (!cal.timing)
    throw std::invalid_argument("generate_points: the calibration has no timing part");
  if (!cal.mechanics)
    throw std::invalid_argument("generate_points: the calibration has no mechanics part");
  if (const std::string m = cal.mechanics->validate(); !m.empty())
    throw std::invalid_argument("generate_points: mechanics: " + m);
  PointSummary sum;
  // Keep the buffers (and their pages): a caller that reuses `out` pays no allocation.
  out.points.clear();
  out.normals.clear();
  out.colors.clear();
  out.viewpoints.clear();
  out.times.clear();
  std::vector<double> scan_ids, beams;
  for (auto& e : out.extra) {
    if (e.name == "scan_id") scan_ids.swap(e.values);
    if (e.name == "beam") beams.swap(e.values);
  }
  out.extra.clear();
  if (log.scans.empty() || log.encoder.size() < 2) {
    if (summary) *summary = sum;
    return;
  }
  const std::uint32_t first = log.scans.front().scan_id;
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
  const Isometry3 T_vn = cal.T_vehicle_nodder ? *cal.T_vehicle_nodder : mount_transform(log.header);
  const Eigen::Matrix3d R_vn = T_vn.rotation();
  const Vec3 t_vn = T_vn.translation();

  // Elevations (radians) of the encoder samples, and the encoder's jitter-free time axis
  // for the points' timestamps.
  const std::size_t M = log.encoder.size();
  std::vector<double> elev(M);
  for (std::size_t i = 0; i < M; ++i)
    elev[i] = cal.mechanics->elevation_deg(log.encoder[i].voltage) * kDeg;
  const StreamAxis axis = encoder_axis(log);
  const double T = axis.period_s > 0 ? axis.period_s : 1.0 / log.header.mirror_hz;
  const double shift = o.time_shift_s / T;  // in revolutions
  const double lat = cal.timing->encoder_latency_s;

  // Beam angle tables per interleave (0..3): cos, sin and the fraction of the revolution.
  std::vector<double> ctab[4], stab[4], ftab[4];
  for (int il = 0; il < 4; ++il) {
    for (int i = 0; i < 181; ++i) {
      const double th = 0.25 * il + i;
      ctab[il].push_back(std::cos(th * kDeg));
      stab[il].push_back(std::sin(th * kDeg));
      ftab[il].push_back(th / 360.0);
    }
  }

  // Which scans can be paired (the encoder samples around their sweep exist), and where
  // their points go.
  const int p = cal.timing->pairing_offset_scans;
  const std::uint32_t rmin =
      static_cast<std::uint32_t>(std::max(0.0, std::ceil(o.min_range_m * 1000)));
  std::vector<ScanJob> jobs;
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
    const double unit = 0.001 * sc.range_unit_mm;
    for (std::uint16_t v : sc.ranges) {
      const double r = v * unit;
      if (v != kNoReturn && v * static_cast<std::uint32_t>(sc.range_unit_mm) >= rmin &&
          r <= o.max_range_m)
        ++n;
    }
    sum.returns_dropped += sc.ranges.size() - n;
    jobs.push_back({s, total, k0});
    total += n;
  }
  sum.scans_used = jobs.size();
  sum.points = total;
  out.points.resize(total);
  out.viewpoints.resize(total);
  out.times.resize(total);
  if (o.per_point_ids) {
    scan_ids.resize(total);
    beams.resize(total);
  }

  auto work = [&](std::size_t j0, std::size_t j1) {
    for (std::size_t j = j0; j < j1; ++j) {
      const ScanJob& job = jobs[j];
      const ScanRecord& sc = log.scans[job.scan];
      const int il = sc.interleave & 3;
      const double unit = 0.001 * sc.range_unit_mm;
      // The scan's sweep lies between encoder samples k0 and k0 + 1 (+ shift): take the
      // Catmull-Rom cubic of that segment once per scan (sec. 3.3.3: interpolate across the
      // sweep), or the next one if the shift moves part of the sweep past a sample.
      std::size_t o_i = job.out;
      Isometry3 pose0 = Isometry3::Identity(), pose1 = Isometry3::Identity();
      const double t_start = axis.at(static_cast<double>(job.k0) + shift) - lat;
      if (trajectory) {
        pose0 = trajectory->at(t_start);
        pose1 = trajectory->at(t_start + 0.5 * T);
      }
      const Eigen::Quaterniond q0(pose0.rotation()), q1(pose1.rotation());
      const double g_ref = interpolate_elevation(elev, static_cast<double>(job.k0) + shift);
      const double s_ref = std::sin(g_ref), c_ref = std::cos(g_ref);
      for (std::size_t i = 0; i < sc.ranges.size(); ++i) {
        const std::uint16_t v = sc.ranges[i];
        const double r = v * unit;
        if (v == kNoReturn || v * static_cast<std::uint32_t>(sc.range_unit_mm) < rmin ||
            r > o.max_range_m)
          continue;
        const double f = ftab[il][i];
        const double k = static_cast<double>(job.k0) + f + shift;
        double g;
        if (o.cubic) {
          g = interpolate_elevation(elev, k);
        } else {
          const std::size_t kk = std::min(static_cast<std::size_t>(k), M - 2);
          const double w = k - static_cast<double>(kk);
          g = elev[kk] + w * (elev[kk + 1] - elev[kk]);
        }
        // sin and cos of the elevation from those of the scan's first beam: across one
        // sweep it changes by at most ~0.02 rad, where seven Taylor terms are exact to
        // rounding (and cost a fraction of a libm call).
        double sg, cg;
        const double d = g - g_ref;
        if (std::abs(d) < 0.1) {
          const double d2 = d * d;
          const double sd = d * (1 - d2 / 6 * (1 - d2 / 20 * (1 - d2 / 42)));
          const double cd = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30 * (1 - d2 / 56)));
          sg = s_ref * cd + c_ref * sd;
          cg = c_ref * cd - s_ref * sd;
        } else {
          sg = std::sin(g);
          cg = std::cos(g);
        }
        const double h = r * stab[il][i];
        const Vec3 pn(r * ctab[il][i], h * cg, h * sg);
        Vec3 pv = R_vn * pn + t_vn;
        Vec3 origin = t_vn;
        if (trajectory) {
          const double a = 2 * f;  // fraction of the half-revolution sweep
          const Eigen::Quaterniond q = q0.slerp(a, q1);
          const Vec3 tr = (1 - a) * pose0.translation() + a * pose1.translation();
          pv = q * pv + tr;
          origin = q * origin + tr;
        }
        out.points[o_i] = pv;
        out.viewpoints[o_i] = origin;
        out.times[o_i] = t_start + f * T;
        if (o.per_point_ids) {
          scan_ids[o_i] = sc.scan_id;
          beams[o_i] = static_cast<double>(i);
        }
        ++o_i;
      }
    }
  };
  unsigned threads = o.threads > 0 ? static_cast<unsigned>(o.threads)
                                   : std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads,
                               static_cast<unsigned>(std::max<std::size_t>(1, jobs.size() / 64)));
  if (threads <= 1) {
    work(0, jobs.size());
  } else {
    std::vector<std::thread> pool;
    const std::size_t chunk = (jobs.size() + threads - 1) / threads;
    for (unsigned t = 0; t < threads; ++t) {
      const std::size_t a = t * chunk, b = std::min(jobs.size(), a + chunk);
      if (a < b) pool.emplace_back(work, a, b);
    }
    for (auto& th : pool) th.join();
  }
  if (o.per_point_ids) {
    out.extra.push_back({"scan_id", "uint", std::move(scan_ids)});
    out.extra.push_back({"beam", "ushort", std::move(beams)});
  }
  if (summary) *summary = sum;
}

cloud::PointCloud generate_points(const RawLog& log, const LaserCalibration& cal,
                                  const PointOptions& o, const Trajectory* trajectory,
                                  PointSummary* summary) {
  cloud::PointCloud out;
  generate_points_into(log, cal, o, trajectory, summary, out);
  return out;
}

}  // namespace chronoscan::laser
