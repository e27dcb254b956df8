// Roll and pitch from the prior that near-vertical planes are vertical (thesis sec. 4.1.1,
// eqs. 4.3-4.7): for one sub-cloud, the rotation R(roll, pitch) that makes the near-vertical
// planes' normals horizontal, weighted by area, with the regulariser w that keeps an angle
// the planes cannot observe near zero. Roll is about the vehicle's x axis (right), pitch
// about y (forward), R = Ry(pitch) Rx(roll), as in trajectory files; R maps the sub-cloud's
// (level-assumed) frame to the level frame.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::laser {

struct Tilt {
  double roll_rad = 0;   ///< about x (right)
  double pitch_rad = 0;  ///< about y (forward)
};

/// Ry(pitch) Rx(roll).
Eigen::Matrix3d tilt_rotation(const Tilt& tilt);

struct PlaneNormal {
  Vec3 normal{1, 0, 0};  ///< unit
  double area_m2 = 1;    ///< A_j, > 0
};

/// Eq. (4.7): alpha = (2/pi) atan(sum A|n.y| / sum A|n.x|) (0.5 when both sums are 0).
double regulariser_alpha(const std::vector<PlaneNormal>& planes);

/// Eq. (4.4) with eq. (4.6)'s regulariser scaled by `lambda` (the thesis: lambda = 1):
/// sum A (R n . z)^2 / sum A + lambda ((1 - alpha) roll^2 + alpha pitch^2).
double verticality_cost(const std::vector<PlaneNormal>& planes, const Tilt& tilt, double alpha,
                        double lambda);

struct VerticalityOptions {
  double near_vertical_deg = 20;  ///< planes within this of vertical take part
  /// Weight of w (eq. 4.6); the thesis's cost is lambda = 1, which shrinks every observable
  /// angle towards 0 by I / (I + lambda (1 - alpha)) (I = that angle's information below):
  /// about 0.5 for planes in mixed directions. 0.01 shrinks by 1-3 % and still holds an
  /// unobservable angle within ~0.1 degrees of 0 (measured, issue 16).
  double lambda = 0.01;
  double outlier_deg = 4;         ///< after a first fit, planes still this far from vertical
                                  ///< are dropped and the fit repeated (0 = never)
  double min_information = 0.02;  ///< an axis is observable if sum A n_perp^2 / sum A >= this
                                  ///< (n_perp: the normal's component along the other axis)
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

struct VerticalityResult {
  Tilt tilt;           ///< the estimate (zero when nothing could be fitted)
  double alpha = 0.5;  ///< eq. (4.7) over the planes used
  double cost = 0;     ///< eq. (4.4) at the estimate
  std::size_t planes_used = 0;
  std::size_t planes_rejected = 0;  ///< near vertical but dropped as outliers
  double roll_information = 0;      ///< sum A n_y^2 / sum A: how well roll is observed
  double pitch_information = 0;     ///< sum A n_x^2 / sum A
  bool roll_observable = false;     ///< roll_information >= min_information
  bool pitch_observable = false;
  std::size_t iterations = 0;  ///< Nelder-Mead's
};

/// Nelder-Mead from (0, 0) on eq. (4.4), eq. (4.5). `planes` may include non-vertical ones
/// (they are filtered), and unusable ones (zero or non-finite normal, area not > 0), which
/// are skipped. Outlier rejection drops the plane furthest from vertical while it is beyond
/// outlier_deg, refitting after each, at most half of the near-vertical planes;
/// `iterations` sums the fits. Throws std::invalid_argument for bad options.
VerticalityResult estimate_tilt(const std::vector<PlaneNormal>& planes,
                                const VerticalityOptions& options = {});

}  // namespace chronoscan::laser
