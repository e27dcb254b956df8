// Incremental convex hulls of time-ordered points, Algorithm 2 (sec. 8.0.1), with exact
// integer predicates.
//
// Points are (t, v) pairs of integer nanoseconds relative to an estimator's reference
// reading. Coordinates must satisfy |t|, |v| < 2^61 (73 years); differences then fit in
// 62 bits and every orientation test is an exact 128-bit computation, so the hull never
// depends on rounding. Collinear middle points are removed: the hull is strictly convex.
//
// The "lower" hull supports lines from below (used for the upper-bound offsets D: the
// upper line of maximum separation lies under them); the "upper" hull supports lines
// from above (the lower-bound offsets Q).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace chronoscan::sync {

using int128 = __int128;

/// Largest coordinate magnitude accepted by hulls and the estimators built on them.
inline constexpr std::int64_t kMaxHullCoordinate = std::int64_t{1} << 61;

/// A hull point: t is a server-clock reading and v an offset, both in integer ns
/// relative to the owning estimator's reference.
struct HullPoint {
  std::int64_t t = 0;
  std::int64_t v = 0;
  friend constexpr bool operator==(HullPoint a, HullPoint b) { return a.t == b.t && a.v == b.v; }
};

/// An exact slope dv/dt between two hull points (den > 0), or +-infinity (den == 0,
/// num = +-1) for the unbounded side of a hull end vertex.
struct Slope {
  std::int64_t num = 0;
  std::int64_t den = 1;

  static constexpr Slope between(HullPoint a, HullPoint b) { return Slope{b.v - a.v, b.t - a.t}; }
  static constexpr Slope plus_infinity() { return Slope{1, 0}; }
  static constexpr Slope minus_infinity() { return Slope{-1, 0}; }
  constexpr bool finite() const { return den != 0; }
  double value() const;

  /// Exact three-way comparison.
  friend constexpr int compare(Slope a, Slope b) {
    if (!a.finite() || !b.finite()) {
      const int ra = a.finite() ? 0 : (a.num > 0 ? 1 : -1);
      const int rb = b.finite() ? 0 : (b.num > 0 ? 1 : -1);
      return ra < rb ? -1 : (ra > rb ? 1 : 0);
    }
    const int128 l = static_cast<int128>(a.num) * b.den;
    const int128 r = static_cast<int128>(b.num) * a.den;
    return l < r ? -1 : (l > r ? 1 : 0);
  }
  friend constexpr bool operator<(Slope a, Slope b) { return compare(a, b) < 0; }
  friend constexpr bool operator<=(Slope a, Slope b) { return compare(a, b) <= 0; }
  friend constexpr bool operator>(Slope a, Slope b) { return compare(a, b) > 0; }
  friend constexpr bool operator>=(Slope a, Slope b) { return compare(a, b) >= 0; }
  friend constexpr bool operator==(Slope a, Slope b) { return compare(a, b) == 0; }
};

inline double Slope::value() const {
  if (!finite()) return num > 0 ? 1.0 / 0.0 : -1.0 / 0.0;
  return static_cast<double>(num) / static_cast<double>(den);
}

/// Sign of the cross product (b - a) x (c - a): > 0 when c lies strictly above the
/// line through a and b (a.t < b.t), < 0 strictly below, 0 on it.
constexpr int orientation(HullPoint a, HullPoint b, HullPoint c) {
  const int128 lhs = static_cast<int128>(b.t - a.t) * (c.v - a.v);
  const int128 rhs = static_cast<int128>(b.v - a.v) * (c.t - a.t);
  return lhs > rhs ? 1 : (lhs < rhs ? -1 : 0);
}

/// Sign of v - line(t) for the line through `anchor` with exact slope `s`: > 0 when
/// (t, v) lies strictly above the line.
constexpr int side_of_line(HullPoint anchor, Slope s, HullPoint p) {
  const int128 lhs = static_cast<int128>(p.v - anchor.v) * s.den;
  const int128 rhs = static_cast<int128>(s.num) * (p.t - anchor.t);
  return lhs > rhs ? 1 : (lhs < rhs ? -1 : 0);
}

enum class HullSide {
  kLower,  ///< convex from below: supports the upper-bound (D) measurements
  kUpper,  ///< concave from above: supports the lower-bound (Q) measurements
};

/// Result of IncrementalHull::push.
enum class HullPush {
  kAdded,       ///< the point is now a vertex (the last one, for push)
  kDominated,   ///< inside the hull (not tighter than it at its time): ignored
  kOutOfOrder,  ///< push only: earlier than the last vertex, hull unchanged
};

/// Algorithm 2 (LOWER-CONVEX-HULL), run one point at a time: O(1) amortised per push,
/// and no allocation once the vector's capacity covers the hull (hulls of packet-delay
/// data stay small, sec. 7.1.2).
template <HullSide Side>
class IncrementalHull {
 public:
  IncrementalHull() = default;
  explicit IncrementalHull(std::size_t capacity) { vertices_.reserve(capacity); }

  /// Appends a point with t >= the last vertex's t. Returns how the hull changed;
  /// `popped` (if given) receives the number of vertices removed.
  HullPush push(HullPoint p, std::size_t* popped = nullptr) {
    std::size_t removed = 0;
    if (!vertices_.empty()) {
      const HullPoint last = vertices_.back();
      if (p.t < last.t) return HullPush::kOutOfOrder;
      if (p.t == last.t) {
        if (!tighter(p.v, last.v)) {
          if (popped) *popped = 0;
          return HullPush::kDominated;
        }
        vertices_.pop_back();
        ++removed;
      }
    }
    // Pop while the new point is not strictly on the hull's outer side of the line
    // through the last two vertices (removes collinear middles too).
    while (vertices_.size() >= 2) {
      const HullPoint b = vertices_[vertices_.size() - 1];
      const HullPoint a = vertices_[vertices_.size() - 2];
      const int o = orientation(a, b, p);
      const bool keep = Side == HullSide::kLower ? o > 0 : o < 0;
      if (keep) break;
      vertices_.pop_back();
      ++removed;
    }
    vertices_.push_back(p);
    if (popped) *popped = removed;
    return HullPush::kAdded;
  }

  /// Adds a point at any time: push() when it is the latest, otherwise an O(h) insertion
  /// (late or reordered measurements). Returns kAdded if it became a vertex.
  HullPush insert(HullPoint p) {
    if (vertices_.empty() || p.t >= vertices_.back().t) return push(p);
    std::size_t i = 0;
    while (vertices_[i].t < p.t) ++i;  // first vertex at or after p.t (exists)
    if (vertices_[i].t == p.t) {
      if (!tighter(p.v, vertices_[i].v)) return HullPush::kDominated;
      vertices_.erase(vertices_.begin() + static_cast<std::ptrdiff_t>(i));
    } else if (i > 0) {
      const int o = orientation(vertices_[i - 1], vertices_[i], p);
      const bool outside = Side == HullSide::kLower ? o < 0 : o > 0;
      if (!outside) return HullPush::kDominated;
    }
    vertices_.insert(vertices_.begin() + static_cast<std::ptrdiff_t>(i), p);
    // Restore strict convexity on both sides of the new vertex.
    while (i >= 2 && !convex(vertices_[i - 2], vertices_[i - 1], vertices_[i])) {
      vertices_.erase(vertices_.begin() + static_cast<std::ptrdiff_t>(i - 1));
      --i;
    }
    while (i + 2 < vertices_.size() && !convex(vertices_[i], vertices_[i + 1], vertices_[i + 2])) {
      vertices_.erase(vertices_.begin() + static_cast<std::ptrdiff_t>(i + 1));
    }
    return HullPush::kAdded;
  }

  void clear() { vertices_.clear(); }  // keeps capacity
  void reserve(std::size_t n) { vertices_.reserve(n); }
  std::size_t size() const { return vertices_.size(); }
  bool empty() const { return vertices_.empty(); }
  const HullPoint& operator[](std::size_t i) const { return vertices_[i]; }
  const HullPoint& front() const { return vertices_.front(); }
  const HullPoint& back() const { return vertices_.back(); }
  const std::vector<HullPoint>& vertices() const { return vertices_; }

  /// Slope of the segment from vertex i to vertex i + 1.
  Slope segment_slope(std::size_t i) const {
    return Slope::between(vertices_[i], vertices_[i + 1]);
  }

  /// Hull value at time t (first vertex's t <= t <= last vertex's t), by linear
  /// interpolation; `hint` is any vertex index, updated to the segment start used.
  long double value_at(std::int64_t t, std::size_t* hint = nullptr) const;

 private:
  static constexpr bool convex(HullPoint a, HullPoint b, HullPoint c) {
    const int o = orientation(a, b, c);
    return Side == HullSide::kLower ? o > 0 : o < 0;
  }
  static constexpr bool tighter(std::int64_t v_new, std::int64_t v_old) {
    return Side == HullSide::kLower ? v_new < v_old : v_new > v_old;
  }
  std::vector<HullPoint> vertices_;
};

template <HullSide Side>
long double IncrementalHull<Side>::value_at(std::int64_t t, std::size_t* hint) const {
  if (vertices_.empty() || t < vertices_.front().t || t > vertices_.back().t) {
    throw std::invalid_argument("IncrementalHull::value_at: time outside the hull");
  }
  std::size_t i = hint ? *hint : 0;
  if (i >= vertices_.size()) i = vertices_.size() - 1;
  while (i > 0 && vertices_[i].t > t) --i;
  while (i + 1 < vertices_.size() && vertices_[i + 1].t <= t) ++i;
  if (hint) *hint = i;
  const HullPoint a = vertices_[i];
  if (a.t == t || i + 1 == vertices_.size()) return static_cast<long double>(a.v);
  const HullPoint b = vertices_[i + 1];
  return static_cast<long double>(a.v) + static_cast<long double>(b.v - a.v) *
                                             static_cast<long double>(t - a.t) /
                                             static_cast<long double>(b.t - a.t);
}

using LowerHull = IncrementalHull<HullSide::kLower>;
using UpperHull = IncrementalHull<HullSide::kUpper>;

}  // namespace chronoscan::sync
