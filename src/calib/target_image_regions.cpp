// The coloured regions of the target in a rectified image (thesis sec. 4.2.4): the front
// plane's colour and the back board's colour, as connected components (OpenCV) of the pixels
// within colour_tolerance of the model colours, chosen by the user's seeds or by the default
// detector (the largest front region that a back region encloses); the front region's outline
// and the back region's hole around it (the base) reduced to rough quadrilaterals.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "target_image_internal.hpp"

namespace chronoscan::calib::detail {
namespace {

std::string rgb_text(const Rgb& c) {
  return "(" + std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) + ")";
}

cv::Mat colour_mask(const depth::Image& im, const Rgb& rgb, double tolerance) {
  cv::Mat mask(im.height, im.width, CV_8U);
  const double tol_sq = tolerance * tolerance;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      double d_sq = 0;
      for (int c = 0; c < 3; ++c) d_sq += std::pow(im.at(x, y, c) - rgb[c], 2);
      mask.at<std::uint8_t>(y, x) = d_sq <= tol_sq ? 255 : 0;
    }
  return mask;
}

/// The 8-connected components of a mask (label 0 is the rest).
struct Components {
  cv::Mat labels, stats, centroids;
  int count = 0;

  explicit Components(const cv::Mat& mask) {
    count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  }
  std::size_t area(int id) const {
    return static_cast<std::size_t>(stats.at<int>(id, cv::CC_STAT_AREA));
  }
  Vec2 centroid(int id) const { return {centroids.at<double>(id, 0), centroids.at<double>(id, 1)}; }
  cv::Rect box(int id) const {
    return {stats.at<int>(id, cv::CC_STAT_LEFT), stats.at<int>(id, cv::CC_STAT_TOP),
            stats.at<int>(id, cv::CC_STAT_WIDTH), stats.at<int>(id, cv::CC_STAT_HEIGHT)};
  }
  /// Labels by decreasing area, those of at least `min_px` only.
  std::vector<int> by_area(std::size_t min_px) const {
    std::vector<int> ids;
    for (int id = 1; id < count; ++id)
      if (area(id) >= min_px) ids.push_back(id);
    std::stable_sort(ids.begin(), ids.end(), [&](int a, int b) { return area(a) > area(b); });
    return ids;
  }
  /// The component at the seed pixel, else the nearest within 3 px; 0 when none.
  int at(const Vec2& seed) const {
    const int sx = static_cast<int>(std::lround(seed.x()));
    const int sy = static_cast<int>(std::lround(seed.y()));
    int best = 0, best_d2 = 1 << 30;
    for (int y = std::max(0, sy - 3); y <= std::min(labels.rows - 1, sy + 3); ++y)
      for (int x = std::max(0, sx - 3); x <= std::min(labels.cols - 1, sx + 3); ++x) {
        const int id = labels.at<int>(y, x), d2 = (x - sx) * (x - sx) + (y - sy) * (y - sy);
        if (id > 0 && d2 < best_d2) best = id, best_d2 = d2;
      }
    return best;
  }
};

/// The outer contour and the holes of one component.
struct Outline {
  std::vector<cv::Point> outer;
  std::vector<std::vector<cv::Point>> holes;
};

Outline outline(const Components& comps, int id) {
  const cv::Rect box = comps.box(id);
  cv::Mat mask;
  cv::copyMakeBorder(comps.labels(box) == id, mask, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE,
                   box.tl() - cv::Point(1, 1));
  Outline out;
  double outer_area = -1;
  for (std::size_t i = 0; i < contours.size(); ++i) {
    if (hierarchy[i][3] >= 0) {
      out.holes.push_back(contours[i]);
    } else if (const double a = cv::contourArea(contours[i]); a > outer_area) {
      outer_area = a;
      out.outer = contours[i];
    }
  }
  return out;
}

/// Four rough corners of a closed contour: its convex hull simplified (approxPolyDP) with a
/// growing tolerance until at most 4 vertices remain; a problem text when it is no
/// quadrilateral (3 corners, or a shape that does not fill its quadrilateral).
std::optional<Quad> rough_quad(const std::vector<cv::Point>& contour, double min_side_px,
                               const std::string& what, std::string* problem) {
  const cv::Size2f box = cv::minAreaRect(contour).size;
  if (std::min(box.width, box.height) < min_side_px) {
    *problem = what + " is too thin (" +
               std::to_string(static_cast<int>(std::lround(std::min(box.width, box.height)))) +
               " px across): the target is seen edge-on or too far away";
    return std::nullopt;
  }
  std::vector<cv::Point> hull, poly;
  cv::convexHull(contour, hull);
  const double perimeter = cv::arcLength(hull, true);
  for (double eps = 1.0; eps < 0.15 * perimeter; eps *= 1.2) {
    cv::approxPolyDP(hull, poly, eps, true);
    if (poly.size() <= 4) break;
  }
  if (poly.size() != 4) {
    *problem = what + " is not a quadrilateral (" + std::to_string(poly.size()) + " corners)";
    return std::nullopt;
  }
  const double fill = cv::contourArea(contour) / std::max(cv::contourArea(poly), 1.0);
  if (fill < 0.85 || fill > 1.15) {
    *problem = what + " is not a quadrilateral (it fills " +
               std::to_string(static_cast<int>(std::lround(100 * fill))) + "% of one)";
    return std::nullopt;
  }
  Quad quad;
  double shortest = HUGE_VAL;
  for (int i = 0; i < 4; ++i) {
    quad[i] = Vec2(poly[i].x, poly[i].y);
    shortest = std::min(shortest, cv::norm(poly[i] - poly[(i + 1) % 4]));
  }
  if (shortest < min_side_px) {
    *problem = what + " is too thin (a side of " +
               std::to_string(static_cast<int>(std::lround(shortest))) +
               " px): the target is seen edge-on or too far away";
    return std::nullopt;
  }
  return quad;
}

/// The state of find_target_regions: both colours' components and the choice made.
struct RegionSearch {
  const TargetModel& model;
  const TargetImageOptions& options;
  Components front, back;
  TargetRegions result;

  RegionSearch(const depth::Image& im, const TargetModel& m, const TargetImageOptions& o)
      : model(m),
        options(o),
        front(colour_mask(im, m.front_rgb, o.colour_tolerance)),
        back(colour_mask(im, m.back_rgb, o.colour_tolerance)) {}

  std::string front_name() const { return "front colour " + rgb_text(model.front_rgb); }
  std::string back_name() const { return "back colour " + rgb_text(model.back_rgb); }
  double min_side_px() const { return 4 * options.edge_band_px + 6; }

  /// The hole of back component `id` around the front region's centroid, if any.
  const std::vector<cv::Point>* hole_around(const Outline& o, const Vec2& c) const {
    for (const std::vector<cv::Point>& hole : o.holes)
      if (cv::pointPolygonTest(hole, cv::Point2f(c.x(), c.y()), false) > 0) return &hole;
    return nullptr;
  }

  bool touches_border(const cv::Rect& box) const {
    return box.x == 0 || box.y == 0 || box.br().x == front.labels.cols ||
           box.br().y == front.labels.rows;
  }

  bool fail(const std::string& message) {
    result.ok = false;
    result.message = message;
    return false;
  }

  /// Front component `f` with back component `b` (or, b = 0, any back one around it).
  bool try_pair(int f, int b) {
    if (front.area(f) < options.min_region_px)
      return fail("the front region has " + std::to_string(front.area(f)) +
                  " px (< min_region_px " + std::to_string(options.min_region_px) +
                  "): the target is seen edge-on or too far away");
    const cv::Rect fbox = front.box(f);
    if (touches_border(fbox))
      return fail("the front region touches the image border: corners are outside the image");
    std::string problem;
    const std::optional<Quad> fq =
        rough_quad(outline(front, f).outer, min_side_px(), "the front region", &problem);
    if (!fq) return fail(problem);
    std::vector<int> candidates{b};
    if (b == 0) {
      candidates.clear();
      for (int id : back.by_area(options.min_region_px))
        if ((back.box(id) & fbox) == fbox) candidates.push_back(id);
    }
    const Vec2 c = front.centroid(f);
    bool open_at_border = false;
    for (int id : candidates) {
      const Outline o = outline(back, id);
      const std::vector<cv::Point>* hole = hole_around(o, c);
      open_at_border = open_at_border || (!hole && touches_border(back.box(id)));
      if (!hole) continue;
      const std::optional<Quad> bq =
          rough_quad(*hole, min_side_px(), "the back region's hole (the base)", &problem);
      if (!bq) return fail(problem);
      result = {true, "", *fq, *bq, c, front.area(f), back.area(id)};
      return true;
    }
    if (open_at_border)
      return fail("the region of the " + back_name() +
                  " around the front region is open at the image border: corners are outside "
                  "the image");
    return fail(b == 0 ? "no region of the " + back_name() + " around the front region"
                       : "the back region at the seed has no hole around the front region");
  }

  bool seeded(const RegionSeeds& seeds, int width, int height) {
    for (const auto& [p, name] : {std::pair{seeds.front, "front"}, {seeds.back, "back"}})
      if (!(p.x() >= -0.5 && p.x() < width - 0.5 && p.y() >= -0.5 && p.y() < height - 0.5))
        return fail(std::string(name) + " seed " + pixel_text(p) + " is outside the image");
    const int f = front.at(seeds.front);
    if (f == 0)
      return fail("no region of the " + front_name() + " at the front seed " +
                  pixel_text(seeds.front));
    const int b = back.at(seeds.back);
    if (b == 0)
      return fail("no region of the " + back_name() + " at the back seed " +
                  pixel_text(seeds.back));
    return try_pair(f, b);
  }

  bool detect() {
    if (front.count <= 1) return fail("no region of the " + front_name());
    const std::vector<int> ids = front.by_area(options.min_region_px);
    if (ids.empty()) return try_pair(front.by_area(0).front(), 0);  // names the size
    // The largest front region that works; when none does, why the largest does not.
    TargetRegions first;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (try_pair(ids[i], 0)) return true;
      if (i == 0) first = result;
    }
    result = first;
    return false;
  }
};

}  // namespace

TargetRegions find_target_regions(const depth::Image& rectified, const TargetModel& model,
                                  const std::optional<RegionSeeds>& seeds,
                                  const TargetImageOptions& options) {
  RegionSearch search(rectified, model, options);
  if (seeds)
    search.seeded(*seeds, rectified.width, rectified.height);
  else
    search.detect();
  return search.result;
}

}  // namespace chronoscan::calib::detail
