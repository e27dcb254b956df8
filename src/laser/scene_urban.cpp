// The urban built-in scenes of the moving-platform experiments (thesis sec. 4.1, fig. 4.1):
// "town", a square the platform drives around in, and "canyon", a corridor with one wall
// direction only.
#include <cmath>

#include "scene_build.hpp"

namespace chronoscan::laser::detail {
namespace {

constexpr double kKerb = 0.12;  ///< height of the pavement above the road, m
constexpr double kRoad = 13;    ///< the road (z = 0) is |x|, |y| <= this, m

// The ground: the road at z = 0 (an infinite plane, hidden under the pavements), the raised
// pavements and the kerb faces between them.
void add_ground(Scene& s) {
  const double far = 32, k = kKerb, r = kRoad;
  s.planes.push_back(plane(Vec3(0, 0, 1), 0));
  s.rectangles.push_back(rect(-far, r, k, far, far, k));    // north pavement
  s.rectangles.push_back(rect(-far, -far, k, far, -r, k));  // south
  s.rectangles.push_back(rect(r, -r, k, far, r, k));        // east
  s.rectangles.push_back(rect(-far, -r, k, -r, r, k));      // west
  s.rectangles.push_back(rect(r, -r, 0, r, r, k));          // kerb faces
  s.rectangles.push_back(rect(-r, -r, 0, -r, r, k));
  s.rectangles.push_back(rect(-r, r, 0, r, r, k));
  s.rectangles.push_back(rect(-r, -r, 0, r, -r, k));
}

// North (facing -y) and east (facing -x): an entrance recess, a step back, a facade at 30
// degrees to the y axis.
void add_north_east(Scene& s) {
  const double k = kKerb;
  s.rectangles.push_back(rect(-19, 18, k, -8, 18, 12));       // N1
  s.rectangles.push_back(rect(-8, 21, k, -4, 21, 10));        // entrance: back,
  s.rectangles.push_back(rect(-8, 18, k, -8, 21, 10));        // sides,
  s.rectangles.push_back(rect(-4, 18, k, -4, 21, 10));        //
  s.rectangles.push_back(rect(-8, 18, 4, -8 + 4, 18, 12));    // lintel
  s.rectangles.push_back(rect(-8, 18, 4, -4, 21, 4));         // ceiling
  s.rectangles.push_back(rect(-4, 18, k, 10, 18, 15));        // N2, the tallest
  s.rectangles.push_back(rect(10, 18, k, 10, 20.5, 15));      // N2's side (faces +x)
  s.rectangles.push_back(rect(10, 20.5, k, 21, 20.5, 9));     // N3, set back
  s.rectangles.push_back(rect(18, -12, k, 18, 5, 11));        // E1
  const double e2_y = 5 + 3 * std::tan(60 * kSceneDegToRad);  // E2 at 30 deg to the y axis
  s.rectangles.push_back(wall(18, 5, 21, e2_y, k, 10));
  s.rectangles.push_back(rect(21, e2_y, k, 21, 20.5, 8));  // E3
  // A loading ramp up to a door in E1 (15 degrees), with its sides.
  const double top = k + 0.8;
  s.rectangles.push_back(Rectangle{Vec3(14.5, -8, k), Vec3(3, 0, 0.8), Vec3(0, 2, 0)});
  s.rectangles.push_back(rect(17.5, -8, top, 18, -6, top));
  for (double y : {-8.0, -6.0})
    s.polygons.push_back(
        polygon({Vec3(14.5, y, k), Vec3(17.5, y, top), Vec3(18, y, top), Vec3(18, y, k)}));
}

// South (facing +y) and west (facing +x): a 45-degree corner, a low building with a pitched
// roof, a recessed passage, a 60-degree corner and an entrance under an awning.
void add_south_west(Scene& s) {
  const double k = kKerb;
  s.rectangles.push_back(wall(18, -12, 14, -16, k, 11));  // SE corner, 45 deg
  s.rectangles.push_back(rect(6, -16, k, 14, -16, 4));    // S1: eaves at 4 m,
  s.rectangles.push_back(Rectangle{Vec3(6, -16, 4), Vec3(8, 0, 0), Vec3(0, -3, 2.2)});  // roof
  s.polygons.push_back(polygon(
      {Vec3(6, -16, k), Vec3(6, -16, 4), Vec3(6, -19, 6.2), Vec3(6, -19, k)}));  // gable end
  s.rectangles.push_back(rect(-3, -19, k, 6, -19, 10));                          // S2, recessed
  s.rectangles.push_back(rect(-3, -19, k, -3, -17, 10));        // its side (faces +x)
  s.rectangles.push_back(rect(-16, -17, k, -3, -17, 10));       // S3
  const double sw_y = -17 + 3 * std::tan(60 * kSceneDegToRad);  // SW corner, 60 deg to x
  s.rectangles.push_back(wall(-16, -17, -19, sw_y, k, 12));
  s.rectangles.push_back(rect(-19, sw_y, k, -19, -2, 14));    // W1
  s.rectangles.push_back(rect(-22.5, -2, k, -22.5, 3, 14));   // entrance: back,
  s.rectangles.push_back(rect(-22.5, -2, k, -19, -2, 14));    // sides,
  s.rectangles.push_back(rect(-22.5, 3, k, -19, 3, 14));      //
  s.rectangles.push_back(rect(-19, -2, 4.5, -19, 3, 14));     // lintel
  s.rectangles.push_back(rect(-22.5, -2, 4.5, -19, 3, 4.5));  // ceiling
  s.rectangles.push_back(rect(-19, 3, k, -19, 18, 9));        // W2
  // An awning over the entrance, sloping down into the square at about 22 degrees.
  s.rectangles.push_back(Rectangle{Vec3(-19, -2, 4.2), Vec3(0, 5, 0), Vec3(1.5, 0, -0.6)});
}

// On the pavements: lamp posts and bollards, parked cars and a van, a kiosk with a pitched
// roof, a solar panel at 40 degrees and a billboard leaning at 65 degrees.
void add_street_furniture(Scene& s) {
  const double k = kKerb;
  for (const auto& [x, y] : {std::pair{13.8, -9.0},
                             {13.8, 0.5},
                             {13.8, 9.0},
                             {-13.8, -7.0},
                             {-13.8, 8.0},
                             {-5.0, 13.8},
                             {5.0, 13.8},
                             {-4.0, -13.8},
                             {9.0, -13.8}})
    s.cylinders.push_back(Cylinder{x, y, 0.09, k, k + 5});
  for (const auto& [x, y] : {std::pair{13.6, 13.6}, {-13.6, -13.6}, {13.6, -13.6}})
    s.cylinders.push_back(Cylinder{x, y, 0.1, k, k + 0.9});
  const Vec3 car(0.9, 2.1, 0.75);
  s.boxes.push_back(Box{Vec3(15.5, 3.0, k + 0.75), car, 0});
  s.boxes.push_back(Box{Vec3(15.6, -2.0, k + 0.75), car, 3});
  s.boxes.push_back(Box{Vec3(-15.5, -6.0, k + 0.75), car, -2});
  s.boxes.push_back(Box{Vec3(2.0, 15.8, k + 0.75), car, 90});
  s.boxes.push_back(Box{Vec3(1.5, -15.8, k + 0.75), car, 88});
  s.boxes.push_back(Box{Vec3(-15.8, 12.5, k + 1.1), Vec3(1.0, 2.6, 1.1), 0});  // van
  // The kiosk, its ridge along x at y = 15.5 (roof pitch 30 degrees).
  const double eave = k + 2.6, ridge = eave + 1.2 * std::tan(30 * kSceneDegToRad);
  s.boxes.push_back(Box{Vec3(-9, 15.5, k + 1.3), Vec3(1.3, 1.0, 1.3), 0});
  s.rectangles.push_back(
      Rectangle{Vec3(-10.5, 14.3, eave), Vec3(3, 0, 0), Vec3(0, 1.2, ridge - eave)});
  s.rectangles.push_back(
      Rectangle{Vec3(-10.5, 16.7, eave), Vec3(3, 0, 0), Vec3(0, -1.2, ridge - eave)});
  for (double x : {-10.5, -7.5})
    s.polygons.push_back(polygon({Vec3(x, 14.3, eave), Vec3(x, 15.5, ridge), Vec3(x, 16.7, eave)}));
  const double c40 = std::cos(40 * kSceneDegToRad), s40 = std::sin(40 * kSceneDegToRad);
  s.rectangles.push_back(
      Rectangle{Vec3(-15.5, 6, k + 0.5), Vec3(0, 3, 0), Vec3(-1.5 * c40, 0, 1.5 * s40)});
  s.cylinders.push_back(Cylinder{-16.2, 7.5, 0.05, k, k + 1.2});  // its post
  const double c65 = std::cos(65 * kSceneDegToRad), s65 = std::sin(65 * kSceneDegToRad);
  s.rectangles.push_back(
      Rectangle{Vec3(-10, -14.5, k + 0.3), Vec3(3, 0, 0), Vec3(0, -1.8 * c65, 1.8 * s65)});
}

}  // namespace

// An urban square (sec. 4.1, fig. 4.1): facades on all four sides 16-22 m from the centre
// with recesses, entrances, different heights and corners at 30-60 degrees to the axes;
// kerbs; poles, cars, a kiosk; and non-vertical clutter (a ramp, an awning, roofs, a solar
// panel, a leaning billboard). Nothing but the road stands within |x|, |y| < 13 m, where
// the simulated platform drives (platform.hpp's arena, 10 m by default).
Scene town_scene() {
  Scene s;
  s.name = "town";
  add_ground(s);
  add_north_east(s);
  add_south_west(s);
  add_street_furniture(s);
  return s;
}

// A straight corridor along y: the ground and two walls at x = +-6 m in sections of
// different heights, 45 m long either way from the origin (30 s at 1 m/s in +-y with room to
// spare), open at the ends. Its only vertical surfaces face +-x: driving along y, a tilt
// about the y axis (pitch) shows in them, one about the x axis (roll) does not -- the case
// where sec. 4.1.1's alpha makes one angle unobservable.
Scene canyon_scene() {
  Scene s;
  s.name = "canyon";
  s.planes.push_back(plane(Vec3(0, 0, 1), 0));
  s.rectangles.push_back(rect(-6, -45, 0, -6, -10, 12));
  s.rectangles.push_back(rect(-6, -10, 0, -6, 15, 8));
  s.rectangles.push_back(rect(-6, 15, 0, -6, 45, 14));
  s.rectangles.push_back(rect(6, -45, 0, 6, 0, 9));
  s.rectangles.push_back(rect(6, 0, 0, 6, 45, 13));
  return s;
}

}  // namespace chronoscan::laser::detail
