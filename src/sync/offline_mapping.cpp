#include "chronoscan/sync/offline_mapping.hpp"

#include <algorithm>
#include <limits>

#include "chronoscan/sync/maxsep.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/reference_frame.hpp"

namespace chronoscan::sync {

std::string OfflineMappingOptions::validate() const {
  if (auto m = detector.validate(); !m.empty()) return "detector: " + m;
  if (!(bound_confidence > 0 && bound_confidence < 1)) return "bound_confidence must lie in (0, 1)";
  return {};
}

namespace {

using Points = ReferenceFrame::Points;

constexpr double kNoSeparation = -std::numeric_limits<double>::infinity();

// sep[k] = separation of points[from .. from + k] (inclusive), for k = 0 .. count - 1.
std::vector<double> prefix_separations(const std::vector<Points>& pts, std::size_t from,
                                       std::size_t count) {
  std::vector<double> sep(count, kNoSeparation);
  MaxSepSolver s;
  for (std::size_t k = 0; k < count; ++k) {
    s.add_lower(pts[from + k].lower);
    s.add_upper(pts[from + k].upper);
    if (s.has_solution()) sep[k] = s.solution().separation();
  }
  return sep;
}

// sep[k] = separation of points[from + k .. from + count - 1], built right to left on
// time-negated points (the LP is unchanged by t -> -t with alpha -> -alpha).
std::vector<double> suffix_separations(const std::vector<Points>& pts, std::size_t from,
                                       std::size_t count) {
  std::vector<double> sep(count, kNoSeparation);
  MaxSepSolver s;
  for (std::size_t k = count; k-- > 0;) {
    const Points& p = pts[from + k];
    s.add_lower({-p.lower.t, p.lower.v});
    s.add_upper({-p.upper.t, p.upper.v});
    if (s.has_solution()) sep[k] = s.solution().separation();
  }
  return sep;
}

// The split of [a, b] at c (left [a, c), right [c, b]) for c in [lo, hi] whose worse
// side is most consistent: a wrongly placed change point squeezes the side that holds
// points of the other regime.
std::size_t best_split(const std::vector<Points>& pts, std::size_t a, std::size_t b, std::size_t lo,
                       std::size_t hi) {
  const std::size_t n = b - a + 1;
  const auto left = prefix_separations(pts, a, n);
  const auto right = suffix_separations(pts, a, n);
  std::size_t best = hi;
  double best_score = kNoSeparation;
  for (std::size_t c = hi + 1; c-- > lo;) {  // latest first: ties keep the later split
    if (c <= a || c > b) continue;
    const double score = std::min(left[c - 1 - a], right[c - a]);
    if (score > best_score) {
      best_score = score;
      best = c;
    }
  }
  return best;
}

bool consistent(const std::vector<Points>& pts, std::size_t a, std::size_t b) {
  MaxSepSolver s;
  for (std::size_t i = a; i <= b; ++i) {
    s.add_lower(pts[i].lower);
    s.add_upper(pts[i].upper);
  }
  return s.has_solution() && !s.solution().intersecting();
}

// Splits [a, b] until every piece is consistent with one line (or too short to split).
void split_inconsistent(const std::vector<Points>& pts, std::size_t a, std::size_t b,
                        std::vector<std::size_t>* starts, int depth) {
  if (b - a + 1 < 4 || depth > 40 || consistent(pts, a, b)) return;
  const std::size_t c = best_split(pts, a, b, a + 2, b - 1);
  starts->push_back(c);
  split_inconsistent(pts, a, c - 1, starts, depth + 1);
  split_inconsistent(pts, c, b, starts, depth + 1);
}

}  // namespace

OfflineMapping OfflineMapping::fit(const std::vector<Exchange>& exchanges,
                                   const OfflineMappingOptions& options) {
  if (auto m = options.validate(); !m.empty())
    throw std::invalid_argument("OfflineMappingOptions: " + m);
  OfflineMapping out;
  // Usable exchanges and their points in one frame.
  std::vector<Exchange> xs;
  std::vector<Points> pts;
  ReferenceFrame frame;
  DelayStatistics delays;
  for (const Exchange& e : exchanges) {
    if (!validate(e).empty()) continue;
    const auto p = frame.locate(e);
    if (!p) continue;
    xs.push_back(e);
    pts.push_back(*p);
    delays.add(e);
  }
  if (xs.empty()) return out;

  // 1. Upsets, found causally by TICSync+. A reset is detected by the exchange that
  //    shows it; a skew change or small reset happened somewhere in the detecting
  //    window, so the split is placed where both sides fit a line best.
  struct Cut {
    std::size_t at;
    SyncEvent event;
    std::size_t window;  // the change lies within this many exchanges before `at`
  };
  std::vector<Cut> cuts;
  {
    TicSyncPlus live(options.detector);
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const UpdateResult r = live.update(xs[i]);
      if (r.event != SyncEvent::kReset && r.event != SyncEvent::kSkewChange &&
          r.event != SyncEvent::kSmallReset) {
        continue;
      }
      const int k = live.stats().last_detector;
      const std::size_t window =
          k <= 0 ? 1 : options.detector.min_window << static_cast<std::size_t>(k - 1);
      cuts.push_back({i, r.event, window});
    }
  }
  std::vector<std::size_t> starts = {0};
  std::vector<SyncEvent> causes = {SyncEvent::kNone};
  for (std::size_t c = 0; c < cuts.size(); ++c) {
    const std::size_t prev = starts.back();
    const std::size_t next_end = c + 1 < cuts.size() ? cuts[c + 1].at - 1 : xs.size() - 1;
    const std::size_t d = cuts[c].at;
    std::size_t at = d;
    if (cuts[c].event != SyncEvent::kReset && d > prev + 2 && next_end > d) {
      const std::size_t lo = std::max(prev + 2, d > cuts[c].window ? d - cuts[c].window : 0);
      at = best_split(pts, prev, next_end, lo, d);
    }
    if (at <= prev) continue;
    starts.push_back(at);
    causes.push_back(cuts[c].event);
  }
  // 2. Anything still inconsistent with one line (an upset the causal pass missed) is
  //    split further.
  {
    std::vector<std::size_t> extra;
    for (std::size_t s = 0; s < starts.size(); ++s) {
      const std::size_t end = s + 1 < starts.size() ? starts[s + 1] - 1 : xs.size() - 1;
      split_inconsistent(pts, starts[s], end, &extra, 0);
    }
    for (std::size_t e : extra) {
      starts.push_back(e);
      causes.push_back(SyncEvent::kReset);
    }
    std::vector<std::size_t> order(starts.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto x, auto y) { return starts[x] < starts[y]; });
    std::vector<std::size_t> s2;
    std::vector<SyncEvent> c2;
    for (auto i : order) s2.push_back(starts[i]), c2.push_back(causes[i]);
    starts.swap(s2);
    causes.swap(c2);
  }
  // 3. One MaxSep fit per segment, on all of its data.
  for (std::size_t s = 0; s < starts.size(); ++s) {
    MappingSegment seg;
    seg.first = starts[s];
    seg.last = s + 1 < starts.size() ? starts[s + 1] - 1 : xs.size() - 1;
    seg.started_by = causes[s];
    seg.from = xs[seg.first].client_send;
    seg.to = xs[seg.last].client_recv;
    MaxSepWindow w;
    for (std::size_t i = seg.first; i <= seg.last; ++i) w.add(pts[i]);
    if (w.solver.has_solution() && !w.solver.solution().intersecting()) {
      seg.fitted = true;
      seg.model = midline_model(frame, w.solver.solution());
      seg.bound = window_error_bound(w, frame, delays, options.bound_confidence);
    }
    out.segments_.push_back(seg);
  }
  return out;
}

const MappingSegment* OfflineMapping::segment_for(ClientTime c) const {
  const MappingSegment* best = nullptr;
  std::int64_t best_distance = std::numeric_limits<std::int64_t>::max();
  for (const MappingSegment& s : segments_) {
    if (!s.fitted) continue;
    std::int64_t d = 0;
    if (c < s.from) d = (s.from - c).count();
    if (c > s.to) d = (c - s.to).count();
    if (d < best_distance || (d == best_distance && d == 0)) {  // inside: the later one
      best = &s;
      best_distance = d;
    }
  }
  return best;
}

std::optional<BoundedTime<ServerTime>> OfflineMapping::to_server(ClientTime c) const {
  const MappingSegment* s = segment_for(c);
  if (!s) return std::nullopt;
  const ServerTime t = s->model.to_server(c);
  return BoundedTime<ServerTime>{t, s->bound.at(t)};
}

}  // namespace chronoscan::sync
