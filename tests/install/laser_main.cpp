// Uses the installed chronoscan::laser (Eigen, chronoscan::cloud and nlohmann_json behind it):
// a 3 s capture of the calibration room, simulated, then temporally calibrated. 3 s at the
// 1.2 s nod holds one complete nod period the turning-point search accepts (the default
// asks for two, which takes about 3.6 s): enough to find the pairing.
#include <cstdio>

#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

int main() {
  namespace cl = chronoscan::laser;
  cl::SimulationOptions o;
  o.scene = cl::builtin_scene("room");
  o.seconds = 3;
  o.seed = 2;
  const cl::SimulatedCapture cap = cl::simulate_capture(o);
  cl::TimingCalibrationOptions to;
  to.min_nod_periods = 1;
  const cl::TimingCalibrationResult r = cl::calibrate_timing(cap.log, to);
  std::printf(
      "installed chronoscan::laser: %zu scans, pairing offset %d (truth %d), offset %.3f ms "
      "(truth %.3f ms)%s%s\n",
      cap.log.scans.size(), r.pairing_offset_scans, cap.truth.pairing_offset_scans,
      r.offset_s * 1e3, cap.truth.timing_offset_s * 1e3, r.ok ? "" : ": ", r.message.c_str());
  return r.ok && r.pairing_offset_scans == cap.truth.pairing_offset_scans ? 0 : 1;
}
