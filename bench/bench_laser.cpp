// The nodding laser (thesis ch. 3) on one 10 s capture of the calibration room, simulated
// once: point generation (points/s, one and two worker threads), parsing the raw log
// (bytes/s), the temporal calibration, the mechanical calibration (plane and stripe
// methods) and, on its own, the simulation of such a capture.
//
//   build/bin/chronoscan-bench-laser
//   build/bin/chronoscan-bench-laser --benchmark_filter='BM_GeneratePoints|BM_TemporalCalibration'
#include <benchmark/benchmark.h>

#include <cstdint>
#include <string>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace cl = chronoscan::laser;

namespace {

// As `chronoscan laser simulate --scene room --seconds 10` draws them: limits off nominal by
// under a degree, a nod period that is not a whole number of mirror revolutions.
cl::SimulationOptions room_options() {
  cl::SimulationOptions o;
  o.scene = cl::builtin_scene("room");
  o.seconds = 10;
  o.seed = 5;
  o.nodder.gamma_min_deg = -25.6;
  o.nodder.gamma_max_deg = 44.4;
  o.nodder.period_s = 1.2 * 1.007;
  o.nodder.phase = 0.3;
  return o;
}

// The capture, its log's bytes and its calibration (the truth), made once.
struct Fixture {
  cl::SimulatedCapture capture;
  std::string bytes;
  cl::LaserCalibration calibration;

  Fixture()
      : capture(cl::simulate_capture(room_options())), bytes(cl::encode_raw_log(capture.log)) {
    const cl::SimulationTruth& t = capture.truth;
    cl::TimingCalibration timing;
    timing.pairing_offset_scans = t.pairing_offset_scans;
    timing.first_scan_id = t.first_scan_id;
    timing.offset_s = t.timing_offset_s;
    timing.offset_timestamps_s = t.timing_offset_s;
    timing.encoder_latency_s = t.encoder_latency_s;
    calibration.timing = timing;
    calibration.mechanics =
        cl::NodderMechanics{t.gamma_min_deg, t.gamma_max_deg, t.encoder_v_min, t.encoder_v_max};
  }
};

// Keeps a result alive. Through a pointer: benchmark::DoNotOptimize on a double (or a struct
// of them) can corrupt the value under GCC (google/benchmark#903).
template <typename T>
void escape(T* p) {
  benchmark::DoNotOptimize(p);
  benchmark::ClobberMemory();
}

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

// A pipeline that turns log after log into clouds keeps its output buffers
// (generate_points_into): what is measured is the work per point.
void BM_GeneratePoints(benchmark::State& state) {
  const Fixture& f = fixture();
  cl::PointOptions o;
  o.threads = static_cast<int>(state.range(0));
  cl::PointSummary summary;
  chronoscan::cloud::PointCloud cloud;
  for (auto _ : state) {
    cl::generate_points_into(f.capture.log, f.calibration, o, nullptr, &summary, cloud);
    escape(cloud.points.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(summary.points));
  state.counters["points"] = static_cast<double>(summary.points);
}
// A fresh cloud per call: the same work plus allocating and first touching ~10 MB, which on
// these virtual machines costs more than the points themselves (page faults).
void BM_GeneratePoints_FreshBuffers(benchmark::State& state) {
  const Fixture& f = fixture();
  cl::PointOptions o;
  o.threads = static_cast<int>(state.range(0));
  cl::PointSummary summary;
  for (auto _ : state) {
    auto cloud = cl::generate_points(f.capture.log, f.calibration, o, nullptr, &summary);
    escape(cloud.points.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(summary.points));
  state.counters["points"] = static_cast<double>(summary.points);
}
BENCHMARK(BM_GeneratePoints_FreshBuffers)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
// Wall time (UseRealTime): with two workers the CPU time of the calling thread says little.
BENCHMARK(BM_GeneratePoints)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_ParseRawLog(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    auto log = cl::parse_raw_log(f.bytes, "bench");
    escape(log.scans.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(f.bytes.size()));
  state.counters["scans"] = static_cast<double>(f.capture.log.scans.size());
}
BENCHMARK(BM_ParseRawLog)->Unit(benchmark::kMillisecond);

void BM_TemporalCalibration_10s(benchmark::State& state) {
  const Fixture& f = fixture();
  cl::TimingCalibrationResult r;
  for (auto _ : state) {
    r = cl::calibrate_timing(f.capture.log);
    escape(&r);
  }
  if (!r.ok) {
    state.SkipWithError(("temporal calibration failed: " + r.message).c_str());
    return;
  }
  state.counters["pairing_ok"] = r.pairing_offset_scans == f.capture.truth.pairing_offset_scans;
  state.counters["offset_error_us"] = 1e6 * (r.offset_s - f.capture.truth.timing_offset_s);
}
BENCHMARK(BM_TemporalCalibration_10s)->Unit(benchmark::kMillisecond);

void mechanical(benchmark::State& state, cl::MechanicsMethod method) {
  const Fixture& f = fixture();
  cl::MechanicalCalibrationOptions o;
  o.method = method;
  cl::MechanicalCalibrationResult r;
  for (auto _ : state) {
    r = cl::calibrate_mechanics(f.capture.log, f.capture.truth.pairing_offset_scans, o);
    escape(&r);
  }
  if (!r.ok) {
    state.SkipWithError(("mechanical calibration failed: " + r.message).c_str());
    return;
  }
  state.counters["gamma_min_error_mdeg"] =
      1e3 * (r.mechanics.gamma_min_deg - f.capture.truth.gamma_min_deg);
  state.counters["gamma_max_error_mdeg"] =
      1e3 * (r.mechanics.gamma_max_deg - f.capture.truth.gamma_max_deg);
}

void BM_MechanicalCalibration_10s(benchmark::State& state) {
  mechanical(state, cl::MechanicsMethod::kPlane);
}
BENCHMARK(BM_MechanicalCalibration_10s)->Unit(benchmark::kMillisecond);

void BM_MechanicalCalibration_10s_Stripe(benchmark::State& state) {
  mechanical(state, cl::MechanicsMethod::kStripe);
}
BENCHMARK(BM_MechanicalCalibration_10s_Stripe)->Unit(benchmark::kMillisecond);

void BM_SimulateCapture_10s(benchmark::State& state) {
  const cl::SimulationOptions o = room_options();
  std::size_t returns = 0;
  for (auto _ : state) {
    auto cap = cl::simulate_capture(o);
    returns = cap.points.points.size();
    escape(cap.log.scans.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(returns));
}
BENCHMARK(BM_SimulateCapture_10s)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
