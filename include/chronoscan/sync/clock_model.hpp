// The linear clock mapping an estimator has learnt, and the confidence bound on it.
#pragma once

#include <cstdint>

#include "chronoscan/sync/time.hpp"

namespace chronoscan::sync {

/// tau(s) = C_c - C_s as a line in server time s (Eqs. 6.11-6.13, 6.21), anchored at an
/// exact server reading so that nanosecond resolution survives any absolute epoch:
///   tau(s) = anchor_offset + anchor_offset_frac + skew * (s - anchor)      [ns]
/// skew is alpha = m - 1 (dimensionless; 1e-6 is one PPM: the client gains 1 us/s).
struct ClockModel {
  ServerTime anchor;              ///< server reading the line is anchored at
  Duration anchor_offset{0};      ///< integer part of tau(anchor)
  double anchor_offset_frac = 0;  ///< remaining part of tau(anchor), ns (any sign)
  double skew = 0;                ///< alpha, dimensionless

  /// tau(s) - anchor_offset, in ns (small, exact enough in a double).
  double offset_residual_ns(ServerTime s) const {
    return anchor_offset_frac + skew * static_cast<double>((s - anchor).count());
  }
  /// tau(s) rounded to the nearest nanosecond.
  Duration offset_at(ServerTime s) const;
  /// tau(s) in seconds (loses sub-microsecond resolution for epoch-sized offsets).
  double offset_seconds_at(ServerTime s) const;

  /// Client reading at the instant the server clock reads s: C_c = s + tau(s).
  ClientTime to_client(ServerTime s) const;
  /// Server reading at the instant the client clock reads c: inverse of to_client,
  /// Eq. (6.20) in anchored form. Exact to rounding (< 1 ns over days).
  ServerTime to_server(ClientTime c) const;
  /// As to_server, with the fractional nanosecond kept: server ns - anchor ns.
  double to_server_relative_ns(ClientTime c) const;
};

/// A confidence bound on the offset error of an estimate (sec. 7.5.2, Eq. 7.62):
///   |tau_hat(s) - tau(s)| <= offset_ns + slope * max(|s - from|, |s - to|)
///                            + wander * max(0, s - to)
/// with probability `confidence`, where [from, to] is the data window behind the
/// estimate. The last term is not the thesis's: TICSync's bound assumes the skew stays
/// constant, so beyond the data (holdover) it adds an allowance for the frequency to
/// wander by up to `wander` (dimensionless, 1e-6 = 1 PPM) since the last exchange, as
/// NTP's dispersion grows by PHI per second (RFC 5905 sec. 11.2). Estimators leave it 0;
/// the client daemon sets it. `available` is false until the estimator can say anything.
struct ErrorBound {
  bool available = false;
  double confidence = 0;  ///< e.g. 0.95
  double offset_ns = 0;   ///< error at the data window, ns
  double slope = 0;       ///< bound on |skew error|, dimensionless
  ServerTime from;        ///< first server reading in the window
  ServerTime to;          ///< last server reading in the window
  double wander = 0;      ///< allowed frequency change beyond `to`, dimensionless

  /// The bound at server time s, in ns (infinity when not available).
  double at(ServerTime s) const;
};

}  // namespace chronoscan::sync
