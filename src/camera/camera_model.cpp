// OpenCV's pinhole + radial/tangential distortion model (see camera_model.hpp), and its
// inverse by Newton's method on the analytic 2x2 Jacobian.
#include "chronoscan/camera/camera_model.hpp"

#include <cmath>
#include <limits>

namespace chronoscan::camera {

namespace {

std::string check_finite(double v, const char* field) {
  if (!std::isfinite(v)) return std::string("CameraModel.") + field + " must be finite";
  return {};
}

/// The distortion at (x, y) and its Jacobian d(x_d, y_d)/d(x, y).
struct DistortionAt {
  Vec2 xy_d;
  Eigen::Matrix2d J;
};

DistortionAt distort_with_jacobian(const Distortion& d, const Vec2& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double g = d.k1 + r2 * (2 * d.k2 + 3 * d.k3 * r2);  // d radial / d r^2
  DistortionAt out;
  out.xy_d = {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
              y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
  const double off = 2 * x * y * g + 2 * d.p1 * x + 2 * d.p2 * y;      // symmetric
  out.J << radial + 2 * x * x * g + 2 * d.p1 * y + 6 * d.p2 * x, off,  //
      off, radial + 2 * y * y * g + 6 * d.p1 * y + 2 * d.p2 * x;
  return out;
}

constexpr int kMaxNewtonIterations = 40;
constexpr int kMaxHalvings = 30;
constexpr double kTolerance = 1e-15;  ///< on the residual, normalised units

/// Newton's method with step halving on |distort(x) - target|: the iterate never gets
/// worse, so extreme coefficients (a non-invertible Jacobian, a polynomial that folds back)
/// end at the best point found rather than diverging.
struct NewtonInverse {
  const Distortion& d;
  Vec2 target;
  Vec2 x;
  double residual = 0;

  double residual_at(const Vec2& p) const { return (distort_normalized(d, p) - target).norm(); }

  /// One damped step; false when no step improves the residual.
  bool step() {
    const DistortionAt at = distort_with_jacobian(d, x);
    const double det = at.J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-300) return false;
    const Vec2 delta = at.J.inverse() * (target - at.xy_d);
    double scale = 1;
    for (int h = 0; h < kMaxHalvings; ++h, scale *= 0.5) {
      const Vec2 candidate = x + scale * delta;
      const double r = residual_at(candidate);
      if (r < residual) {
        x = candidate;
        residual = r;
        return true;
      }
    }
    return false;
  }

  Vec2 solve() {
    residual = residual_at(x);
    for (int i = 0; i < kMaxNewtonIterations && residual > kTolerance; ++i)
      if (!step()) break;
    return x;
  }
};

/// OpenCV's fixed-point starting guess x = (x_d - tangential(x)) / radial(x), a few rounds:
/// close to the answer for moderate distortion, and on the branch nearest the centre.
Vec2 fixed_point_guess(const Distortion& d, const Vec2& xy_d) {
  Vec2 x = xy_d;
  for (int i = 0; i < 5; ++i) {
    const double r2 = x.squaredNorm();
    const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    const Vec2 tangential(2 * d.p1 * x.x() * x.y() + d.p2 * (r2 + 2 * x.x() * x.x()),
                          d.p1 * (r2 + 2 * x.y() * x.y()) + 2 * d.p2 * x.x() * x.y());
    const Vec2 next = (xy_d - tangential) / radial;
    if (!(radial > 0.05) || !next.allFinite()) break;  // the guess would run away
    x = next;
  }
  return x;
}

Vec2 to_normalized(const CameraModel& c, const Vec2& pixel) {
  return {(pixel.x() - c.cx) / c.fx, (pixel.y() - c.cy) / c.fy};
}

Vec2 to_pixel(const CameraModel& c, const Vec2& xy) {
  return {c.fx * xy.x() + c.cx, c.fy * xy.y() + c.cy};
}

}  // namespace

std::string CameraModel::validate() const {
  if (width <= 0) return "CameraModel.width must be > 0";
  if (height <= 0) return "CameraModel.height must be > 0";
  if (!(std::isfinite(fx) && fx > 0)) return "CameraModel.fx must be finite and > 0";
  if (!(std::isfinite(fy) && fy > 0)) return "CameraModel.fy must be finite and > 0";
  for (const auto& [v, field] : {std::pair{cx, "cx"},
                                 {cy, "cy"},
                                 {dist.k1, "dist.k1"},
                                 {dist.k2, "dist.k2"},
                                 {dist.p1, "dist.p1"},
                                 {dist.p2, "dist.p2"},
                                 {dist.k3, "dist.k3"}})
    if (auto m = check_finite(v, field); !m.empty()) return m;
  return {};
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Vec2 distort_normalized(const Distortion& d, const Vec2& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

Vec2 undistort_normalized(const Distortion& d, const Vec2& xy_distorted) {
  if (!xy_distorted.allFinite()) return Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
  if (d.is_zero()) return xy_distorted;
  // Start from the better of the fixed-point guess and x_d itself: the result is then never
  // further from the answer (in residual) than x_d.
  NewtonInverse newton{d, xy_distorted, fixed_point_guess(d, xy_distorted)};
  if (newton.residual_at(xy_distorted) < newton.residual_at(newton.x)) newton.x = xy_distorted;
  return newton.solve();
}

std::optional<Vec2> project(const CameraModel& camera, const Vec3& p_camera) {
  if (!(p_camera.z() > 0)) return std::nullopt;
  const Vec2 xy(p_camera.x() / p_camera.z(), p_camera.y() / p_camera.z());
  return to_pixel(camera, distort_normalized(camera.dist, xy));
}

std::optional<Vec2> project_rectified(const CameraModel& camera, const Vec3& p_camera) {
  if (!(p_camera.z() > 0)) return std::nullopt;
  return to_pixel(camera, Vec2(p_camera.x() / p_camera.z(), p_camera.y() / p_camera.z()));
}

Vec2 rectify_pixel(const CameraModel& camera, const Vec2& pixel) {
  return to_pixel(camera, undistort_normalized(camera.dist, to_normalized(camera, pixel)));
}

Vec2 distort_pixel(const CameraModel& camera, const Vec2& rectified_pixel) {
  return to_pixel(camera, distort_normalized(camera.dist, to_normalized(camera, rectified_pixel)));
}

Vec3 pixel_ray(const CameraModel& camera, const Vec2& pixel) {
  const Vec2 xy = undistort_normalized(camera.dist, to_normalized(camera, pixel));
  return Vec3(xy.x(), xy.y(), 1.0).normalized();
}

bool in_image(const CameraModel& camera, const Vec2& pixel) {
  return pixel.x() >= -0.5 && pixel.x() < camera.width - 0.5 && pixel.y() >= -0.5 &&
         pixel.y() < camera.height - 0.5;
}

}  // namespace chronoscan::camera
