// `laser evaluate` (calibration_evaluation.hpp): each trial is a TrialRun -- simulate both
// captures, calibrate their timing, the room's mechanics, then make and score the survey's
// points -- and the summary is computed from the typed trials afterwards.
#include "chronoscan/laser/calibration_evaluation.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/evaluation.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::laser {

using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

SampleStats stats(const std::vector<double>& v) {
  return {percentile(v, 0.5), percentile(v, 0.95),
          v.empty() ? NAN : *std::max_element(v.begin(), v.end())};
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
}

// One trial: one set of hardware (the true nod limits), two captures, each with its own
// start-up offset and jitter drawn from the trial's stream.
struct TrialRun {
  const CalibrationEvaluationOptions& e;
  CalibrationTrial t;
  std::mt19937_64 rng;
  std::uniform_real_distribution<double> off, jit, lead, pm1;
  SimulationOptions room_opt, survey_opt;
  SimulatedCapture room, survey;
  TimingCalibrationResult room_timing, survey_timing;
  MechanicalCalibrationResult mechanics;

  TrialRun(const CalibrationEvaluationOptions& options, std::uint64_t seed)
      : e(options),
        rng(seed * 0xD1B54A32D192ED03ULL + 7),
        off(-e.max_offset_s, e.max_offset_s),
        jit(e.jitter_min_s, e.jitter_max_s),
        lead(-0.1, 0.1),
        pm1(-1, 1) {
    t.seed = seed;
    t.true_gamma_min_deg = -26 + pm1(rng);
    t.true_gamma_max_deg = 44 + pm1(rng);
  }

  CaptureSpec spec(const std::string& scene, double seconds, std::uint64_t sd) {
    CaptureSpec s;
    s.scene = scene;
    s.seconds = seconds;
    s.seed = sd;
    s.timing_offset_s = off(rng);
    s.laser_jitter_s = jit(rng);
    s.encoder_jitter_s = jit(rng);
    s.encoder_lead_s = lead(rng);
    s.gamma_min_deg = t.true_gamma_min_deg;
    s.gamma_max_deg = t.true_gamma_max_deg;
    return s;
  }

  void simulate() {
    const auto t0 = std::chrono::steady_clock::now();
    room_opt = simulation_options(spec(e.calibration_scene, e.calibration_seconds, t.seed));
    room = simulate_capture(room_opt);
    survey_opt = simulation_options(spec(e.scene, e.seconds, t.seed + 1000000007ULL));
    survey = simulate_capture(survey_opt);
    t.simulation_seconds = seconds_since(t0);
  }

  // Temporal calibration of one capture, checked against its truth.
  static bool timing(const SimulatedCapture& cap, TimingTrial& j, TimingCalibrationResult& tr) {
    const auto t0 = std::chrono::steady_clock::now();
    tr = calibrate_timing(cap.log);
    j.seconds = seconds_since(t0);
    j.true_offset_s = cap.truth.timing_offset_s;
    j.true_pairing = cap.truth.pairing_offset_scans;
    j.ok = tr.ok;
    if (!tr.ok) {
      j.error = tr.message;
      return false;
    }
    j.pairing = tr.pairing_offset_scans;
    j.pairing_correct = tr.pairing_offset_scans == cap.truth.pairing_offset_scans;
    j.offset_error_s = tr.offset_s - cap.truth.timing_offset_s;
    j.offset_timestamps_error_s = tr.offset_timestamps_s - cap.truth.timing_offset_s;
    j.offset_area_root_error_s = tr.offset_area_root_s - cap.truth.timing_offset_s;
    j.area_margin = tr.second_area_m2 / std::max(1e-12, tr.best_area_m2);
    return true;
  }

  // The room's mechanics (sec. 3.3.1), and the thesis's stripe method for comparison.
  bool calibrate_room_mechanics() {
    const auto t0 = std::chrono::steady_clock::now();
    mechanics = calibrate_mechanics(room.log, room_timing.pairing_offset_scans);
    t.mechanics_seconds = seconds_since(t0);
    t.mechanics_ran = true;
    if (!mechanics.ok) {
      t.error = "mechanics: " + mechanics.message;
      return false;
    }
    t.mechanics_ok = true;
    const double gmin = t.true_gamma_min_deg, dtrue = t.true_gamma_max_deg - gmin;
    const NodderMechanics& m = mechanics.mechanics;
    MechanicalCalibrationOptions so;
    so.method = MechanicsMethod::kStripe;
    const MechanicalCalibrationResult sr =
        calibrate_mechanics(room.log, room_timing.pairing_offset_scans, so);
    if (sr.ok) {
      t.stripe_delta_error_deg = sr.mechanics.gamma_max_deg - sr.mechanics.gamma_min_deg - dtrue;
      t.stripe_gamma_min_error_deg = sr.mechanics.gamma_min_deg - gmin;
    }
    t.gamma_min_deg = m.gamma_min_deg;
    t.gamma_max_deg = m.gamma_max_deg;
    t.delta_error_deg = (m.gamma_max_deg - m.gamma_min_deg) - dtrue;
    t.delta_sigma_deg = mechanics.delta_sigma_deg;
    t.gamma_min_error_deg = m.gamma_min_deg - gmin;
    return true;
  }

  // The survey's points: its own pairing, the room's mechanics; before temporal calibration
  // (nearest-timestamp pairing, sec. 3.3.2) and with known timing errors.
  void score_points() {
    LaserCalibration cal;
    cal.timing = timing_calibration(survey_timing);
    cal.mechanics = mechanics.mechanics;
    const Trajectory* traj = survey_opt.trajectory ? &*survey_opt.trajectory : nullptr;
    const auto t0 = std::chrono::steady_clock::now();
    PointSummary ps;
    const cloud::PointCloud after = generate_points(survey.log, cal, {}, traj, &ps);
    const double gen = seconds_since(t0);
    t.points_per_second = gen > 0 ? static_cast<double>(ps.points) / gen : 0;
    const PointErrorStats ea = point_errors(after, survey);
    t.calibrated_rms_m = ea.rms_m;
    t.range_noise_rms_m = ea.range_noise_rms_m;
    t.points_5_10m = ea.points;

    const int naive = nearest_timestamp_pairing(survey.log);
    LaserCalibration before = cal;
    before.timing->pairing_offset_scans = naive;
    const double tau_err = (naive - survey.truth.pairing_offset_scans) / survey.truth.mirror_hz;
    const cloud::PointCloud bc = generate_points(survey.log, before, {}, traj);
    const PointErrorStats eb = point_errors(bc, survey, {}, tau_err, &survey_opt.nodder);
    t.uncalibrated_pairing = naive;
    t.uncalibrated_timing_error_s = tau_err;
    t.uncalibrated_rms_m = eb.rms_m;
    t.uncalibrated_predicted_rms_m = eb.predicted_rms_m;
    t.uncalibrated_predicted_axis_rms_m = eb.predicted_axis_rms_m;

    for (double dt : e.timing_errors_s) {
      PointOptions po;
      po.time_shift_s = dt;
      const cloud::PointCloud sc = generate_points(survey.log, cal, po, traj);
      const PointErrorStats es = point_errors(sc, survey, {}, dt, &survey_opt.nodder);
      t.timing_error_table.push_back({dt, es.rms_m, es.predicted_rms_m, es.predicted_axis_rms_m});
    }
  }

  /// False when the trial failed (a calibration failed); `t` says how far it came.
  bool run() {
    simulate();
    const bool room_ok = timing(room, t.calibration_capture, room_timing);
    const bool survey_ok = timing(survey, t.survey_capture, survey_timing);
    if (!room_ok || !survey_ok || !calibrate_room_mechanics()) return false;
    score_points();
    return true;
  }
};

// The summary's samples, gathered from the trials in trial order.
struct SummaryBuilder {
  std::vector<double> err_root, err_ts, err_area, err_delta, err_gmin, sig_delta, ratio, unc_ratio,
      unc_ratio_axis, sim_s, mech_s, pts_rate, timing_survey_s, err_delta_stripe, err_gmin_stripe;
  std::size_t pairing_ok = 0, root_ok = 0, ts_ok = 0, delta_ok = 0, ratio_ok = 0;
  std::vector<std::vector<double>> table_rms, table_pred, table_axis;
  CalibrationSummary s;

  void add_timing(const TimingTrial& j) {
    ++s.timing_calibrations;
    if (!j.ok) return;
    pairing_ok += j.pairing_correct;
    err_root.push_back(std::abs(j.offset_error_s));
    err_ts.push_back(std::abs(j.offset_timestamps_error_s));
    err_area.push_back(std::abs(j.offset_area_root_error_s));
    root_ok += std::abs(j.offset_error_s) <= 0.0005;
    ts_ok += std::abs(j.offset_timestamps_error_s) <= 0.0005;
  }

  void add_points(const CalibrationTrial& t) {
    pts_rate.push_back(t.points_per_second);
    ratio.push_back(t.range_noise_rms_m > 0 ? t.calibrated_rms_m / t.range_noise_rms_m : NAN);
    ratio_ok += ratio.back() <= 1.5;
    if (t.uncalibrated_timing_error_s != 0 && t.uncalibrated_predicted_rms_m > 0) {
      unc_ratio.push_back(t.uncalibrated_rms_m / t.uncalibrated_predicted_rms_m);
      unc_ratio_axis.push_back(t.uncalibrated_rms_m / t.uncalibrated_predicted_axis_rms_m);
    }
    for (std::size_t k = 0; k < t.timing_error_table.size(); ++k) {
      table_rms[k].push_back(t.timing_error_table[k].rms_m);
      table_pred[k].push_back(t.timing_error_table[k].predicted_rms_m);
      table_axis[k].push_back(t.timing_error_table[k].predicted_axis_rms_m);
    }
  }

  void add(const CalibrationTrial& t) {
    add_timing(t.calibration_capture);
    add_timing(t.survey_capture);
    sim_s.push_back(t.simulation_seconds);
    if (t.survey_capture.ok) timing_survey_s.push_back(t.survey_capture.seconds);
    if (t.mechanics_ran) mech_s.push_back(t.mechanics_seconds);
    if (!t.mechanics_ok) {
      ++s.failures;
      return;
    }
    if (t.stripe_delta_error_deg) {
      err_delta_stripe.push_back(std::abs(*t.stripe_delta_error_deg));
      err_gmin_stripe.push_back(std::abs(*t.stripe_gamma_min_error_deg));
    }
    err_delta.push_back(std::abs(t.delta_error_deg));
    err_gmin.push_back(std::abs(t.gamma_min_error_deg));
    sig_delta.push_back(t.delta_sigma_deg);
    delta_ok += std::abs(t.delta_error_deg) <= 0.05;
    add_points(t);
  }

  CalibrationSummary finish(const CalibrationEvaluationOptions& e) {
    const double runs = static_cast<double>(s.timing_calibrations), n = e.trials;
    s.pairing_correct_fraction = runs > 0 ? double(pairing_ok) / runs : NAN;
    s.offset_within_0_5ms_fraction = runs > 0 ? double(root_ok) / runs : NAN;
    s.offset_timestamps_within_0_5ms_fraction = runs > 0 ? double(ts_ok) / runs : NAN;
    s.offset_abs_error_s = stats(err_root);
    s.offset_timestamps_abs_error_s = stats(err_ts);
    s.offset_area_root_abs_error_s = stats(err_area);
    s.delta_within_0_05deg_fraction = delta_ok / n;
    s.delta_abs_error_deg = stats(err_delta);
    s.delta_sigma_deg = stats(sig_delta);
    s.stripe_delta_abs_error_deg = stats(err_delta_stripe);
    s.stripe_gamma_min_abs_error_deg = stats(err_gmin_stripe);
    s.gamma_min_abs_error_deg = stats(err_gmin);
    s.rms_ratio_within_1_5_fraction = ratio_ok / n;
    s.rms_ratio_calibrated_to_range_noise = stats(ratio);
    s.uncalibrated_measured_to_predicted = stats(unc_ratio);
    s.uncalibrated_measured_to_predicted_axis = stats(unc_ratio_axis);
    for (std::size_t k = 0; k < e.timing_errors_s.size(); ++k)
      s.timing_error_table_5_10m.push_back(
          {e.timing_errors_s[k], rms(table_rms[k]), rms(table_pred[k]), rms(table_axis[k])});
    s.mean_simulation_seconds = mean(sim_s);
    s.mean_timing_calibration_survey_seconds = mean(timing_survey_s);
    s.mean_mechanical_calibration_seconds = mean(mech_s);
    s.points_per_second_median = percentile(pts_rate, 0.5);
    return s;
  }
};

json stats_json(const SampleStats& s) {
  return {{"median", s.median}, {"p95", s.p95}, {"max", s.max}};
}

json row_json(const TimingErrorRow& r) {
  return {{"timing_error_s", r.timing_error_s},
          {"rms_m", r.rms_m},
          {"predicted_rms_m", r.predicted_rms_m},
          {"predicted_axis_rms_m", r.predicted_axis_rms_m}};
}

json timing_json(const TimingTrial& j) {
  json o = {
      {"true_offset_s", j.true_offset_s}, {"true_pairing", j.true_pairing}, {"seconds", j.seconds}};
  if (!j.ok) {
    o["error"] = j.error;
    return o;
  }
  o["pairing"] = j.pairing;
  o["pairing_correct"] = j.pairing_correct;
  o["offset_error_s"] = j.offset_error_s;
  o["offset_timestamps_error_s"] = j.offset_timestamps_error_s;
  o["offset_area_root_error_s"] = j.offset_area_root_error_s;
  o["area_margin"] = j.area_margin;
  return o;
}

json trial_json(const CalibrationTrial& t) {
  json j = {{"seed", t.seed},
            {"true_gamma_min_deg", t.true_gamma_min_deg},
            {"true_gamma_max_deg", t.true_gamma_max_deg},
            {"calibration_capture", timing_json(t.calibration_capture)},
            {"survey_capture", timing_json(t.survey_capture)}};
  if (!t.error.empty()) j["error"] = t.error;
  if (!t.mechanics_ok) return j;
  if (t.stripe_delta_error_deg) {
    j["stripe_delta_error_deg"] = *t.stripe_delta_error_deg;
    j["stripe_gamma_min_error_deg"] = *t.stripe_gamma_min_error_deg;
  }
  j["gamma_min_deg"] = t.gamma_min_deg;
  j["gamma_max_deg"] = t.gamma_max_deg;
  j["delta_error_deg"] = t.delta_error_deg;
  j["delta_sigma_deg"] = t.delta_sigma_deg;
  j["gamma_min_error_deg"] = t.gamma_min_error_deg;
  j["calibrated_rms_m"] = t.calibrated_rms_m;
  j["range_noise_rms_m"] = t.range_noise_rms_m;
  j["points_5_10m"] = t.points_5_10m;
  j["uncalibrated_pairing"] = t.uncalibrated_pairing;
  j["uncalibrated_timing_error_s"] = t.uncalibrated_timing_error_s;
  j["uncalibrated_rms_m"] = t.uncalibrated_rms_m;
  j["uncalibrated_predicted_rms_m"] = t.uncalibrated_predicted_rms_m;
  j["uncalibrated_predicted_axis_rms_m"] = t.uncalibrated_predicted_axis_rms_m;
  json table = json::array();
  for (const auto& r : t.timing_error_table) table.push_back(row_json(r));
  j["timing_error_table"] = table;
  return j;
}

}  // namespace

std::string CalibrationEvaluationOptions::validate() const {
  if (trials < 1) return "trials must be >= 1";
  if (!(seconds > 0)) return "seconds must be > 0";
  if (!(calibration_seconds > 0)) return "calibration_seconds must be > 0";
  if (!(max_offset_s >= 0)) return "max_offset_s must be >= 0";
  if (!(jitter_min_s >= 0 && jitter_min_s <= jitter_max_s))
    return "jitter_min_s must be >= 0 and <= jitter_max_s";
  return "";
}

CalibrationEvaluation evaluate_calibration(const CalibrationEvaluationOptions& e,
                                           common::LogSink* log) {
  if (const std::string m = e.validate(); !m.empty())
    throw std::invalid_argument("laser evaluation: " + m);
  CalibrationEvaluation out;
  out.options = e;
  const std::size_t total = static_cast<std::size_t>(e.trials);
  for (std::size_t i = 0; i < total; ++i) {
    TrialRun run(e, e.seed + static_cast<std::uint64_t>(i));
    const bool ok = run.run();
    out.trials.push_back(std::move(run.t));
    if (ok) common::progress(log, "laser evaluate", i + 1, total);
  }
  SummaryBuilder b;
  b.table_rms.resize(e.timing_errors_s.size());
  b.table_pred.resize(e.timing_errors_s.size());
  b.table_axis.resize(e.timing_errors_s.size());
  for (const auto& t : out.trials) b.add(t);
  out.summary = b.finish(e);
  return out;
}

std::string evaluation_json(const CalibrationEvaluation& ev) {
  const CalibrationEvaluationOptions& e = ev.options;
  const CalibrationSummary& s = ev.summary;
  json table = json::array();
  for (const auto& r : s.timing_error_table_5_10m) table.push_back(row_json(r));
  const json summary = {
      {"trials", e.trials},
      {"failures", s.failures},
      {"scene", e.scene},
      {"seconds", e.seconds},
      {"calibration_scene", e.calibration_scene},
      {"calibration_seconds", e.calibration_seconds},
      {"max_offset_s", e.max_offset_s},
      {"jitter_mean_range_s", {e.jitter_min_s, e.jitter_max_s}},
      {"pairing_correct_fraction", s.pairing_correct_fraction},
      {"offset_within_0_5ms_fraction", s.offset_within_0_5ms_fraction},
      {"offset_timestamps_within_0_5ms_fraction", s.offset_timestamps_within_0_5ms_fraction},
      {"offset_abs_error_s", stats_json(s.offset_abs_error_s)},
      {"offset_timestamps_abs_error_s", stats_json(s.offset_timestamps_abs_error_s)},
      {"offset_area_root_abs_error_s", stats_json(s.offset_area_root_abs_error_s)},
      {"timing_calibrations", s.timing_calibrations},
      {"delta_within_0_05deg_fraction", s.delta_within_0_05deg_fraction},
      {"delta_abs_error_deg", stats_json(s.delta_abs_error_deg)},
      {"delta_sigma_deg", stats_json(s.delta_sigma_deg)},
      {"stripe_delta_abs_error_deg", stats_json(s.stripe_delta_abs_error_deg)},
      {"stripe_gamma_min_abs_error_deg", stats_json(s.stripe_gamma_min_abs_error_deg)},
      {"gamma_min_abs_error_deg", stats_json(s.gamma_min_abs_error_deg)},
      {"rms_ratio_within_1_5_fraction", s.rms_ratio_within_1_5_fraction},
      {"rms_ratio_calibrated_to_range_noise", stats_json(s.rms_ratio_calibrated_to_range_noise)},
      {"uncalibrated_measured_to_predicted", stats_json(s.uncalibrated_measured_to_predicted)},
      {"uncalibrated_measured_to_predicted_axis",
       stats_json(s.uncalibrated_measured_to_predicted_axis)},
      {"timing_error_table_5_10m", table},
      {"mean_seconds",
       {{"simulation", s.mean_simulation_seconds},
        {"timing_calibration_survey", s.mean_timing_calibration_survey_seconds},
        {"mechanical_calibration", s.mean_mechanical_calibration_seconds}}},
      {"points_per_second_median", s.points_per_second_median}};
  json trials = json::array();
  for (const auto& t : ev.trials) trials.push_back(trial_json(t));
  return json{{"summary", summary}, {"trials", trials}}.dump(2);
}

std::string evaluation_report(const CalibrationEvaluation& ev) {
  const CalibrationEvaluationOptions& e = ev.options;
  const CalibrationSummary& s = ev.summary;
  std::string o;
  o += fmt::format(
      "{} trials, each a {:.0f} s '{}' capture (mechanics) and a {:.0f} s '{}' capture (points); "
      "offsets within +-{:.0f} ms, mean jitter {:.0f}-{:.0f} ms; {} failures\n",
      e.trials, e.calibration_seconds, e.calibration_scene, e.seconds, e.scene,
      e.max_offset_s * 1e3, e.jitter_min_s * 1e3, e.jitter_max_s * 1e3, s.failures);
  o += fmt::format("temporal calibration, {} captures:\n", s.timing_calibrations);
  o += fmt::format("  pairing correct                        {:6.1f} %\n",
                   100.0 * s.pairing_correct_fraction);
  o += fmt::format(
      "  continuous offset within 0.5 ms        {:6.1f} %  |error| median {:.3f} ms, p95 {:.3f}, "
      "max {:.3f}\n",
      100.0 * s.offset_within_0_5ms_fraction, s.offset_abs_error_s.median * 1e3,
      s.offset_abs_error_s.p95 * 1e3, s.offset_abs_error_s.max * 1e3);
  o += fmt::format(
      "  time axes alone within 0.5 ms          {:6.1f} %  |error| median {:.3f} ms, p95 {:.3f}, "
      "max {:.3f}\n",
      100.0 * s.offset_timestamps_within_0_5ms_fraction,
      s.offset_timestamps_abs_error_s.median * 1e3, s.offset_timestamps_abs_error_s.p95 * 1e3,
      s.offset_timestamps_abs_error_s.max * 1e3);
  o += fmt::format(
      "  (area root, biased by corner cutting:  |error| median {:.3f} ms, p95 {:.3f})\n",
      s.offset_area_root_abs_error_s.median * 1e3, s.offset_area_root_abs_error_s.p95 * 1e3);
  o += "mechanical calibration:\n";
  o += fmt::format(
      "  Delta within 0.05 deg                  {:6.1f} %  |error| median {:.4f} deg, p95 "
      "{:.4f}, max {:.4f} (fit's own sigma median {:.4f})\n",
      100.0 * s.delta_within_0_05deg_fraction, s.delta_abs_error_deg.median,
      s.delta_abs_error_deg.p95, s.delta_abs_error_deg.max, s.delta_sigma_deg.median);
  o += fmt::format(
      "  |gamma_min error|                                median {:.4f} deg, p95 {:.4f}\n",
      s.gamma_min_abs_error_deg.median, s.gamma_min_abs_error_deg.p95);
  o += fmt::format(
      "  (the thesis's stripe method on the same captures: |Delta error| median {:.3f} deg, "
      "p95 {:.3f}; |gamma_min error| median {:.3f})\n",
      s.stripe_delta_abs_error_deg.median, s.stripe_delta_abs_error_deg.p95,
      s.stripe_gamma_min_abs_error_deg.median);
  o += "points at 5-10 m after calibration:\n";
  o += fmt::format(
      "  RMS error / range-noise-only RMS <= 1.5 {:6.1f} %  median {:.3f}, p95 {:.3f}, max "
      "{:.3f}\n",
      100.0 * s.rms_ratio_within_1_5_fraction, s.rms_ratio_calibrated_to_range_noise.median,
      s.rms_ratio_calibrated_to_range_noise.p95, s.rms_ratio_calibrated_to_range_noise.max);
  o += fmt::format(
      "  before (nearest-timestamp pairing): measured / predicted RMS median {:.3f} (thesis's r), "
      "{:.3f} (r sin(theta))\n",
      s.uncalibrated_measured_to_predicted.median,
      s.uncalibrated_measured_to_predicted_axis.median);
  o += "  timing error | RMS error 5-10 m | thesis r sin(tau dgamma/dt) | r sin(theta) in place of "
       "r\n";
  for (const auto& r : s.timing_error_table_5_10m)
    o += fmt::format("  {:>9.0f} ms | {:>13.1f} mm | {:>24.1f} mm | {:>20.1f} mm\n",
                     r.timing_error_s * 1e3, r.rms_m * 1e3, r.predicted_rms_m * 1e3,
                     r.predicted_axis_rms_m * 1e3);
  o += fmt::format(
      "time: simulation {:.3f} s per trial, temporal calibration {:.4f} s per {:.0f} s capture, "
      "mechanical {:.3f} s per {:.0f} s capture; points {:.1f} M/s\n",
      s.mean_simulation_seconds, s.mean_timing_calibration_survey_seconds, e.seconds,
      s.mean_mechanical_calibration_seconds, e.calibration_seconds,
      s.points_per_second_median * 1e-6);
  return o;
}

}  // namespace chronoscan::laser
