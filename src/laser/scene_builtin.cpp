// The built-in scenes of the nodding-laser chapter (thesis ch. 3): the calibration room of
// fig. 3.4 and a street; the urban scenes of sec. 4.1 are in scene_urban.cpp.
#include <cmath>
#include <string>
#include <vector>

#include "scene_build.hpp"

namespace chronoscan::laser {
namespace detail {

constexpr double kDegToRad = kSceneDegToRad;

// Fig. 3.4: a flat floor, a flat wall ahead (leaning 3 degrees: it need not be perpendicular
// to the floor, sec. 3.3.1) and a ceiling. The vertical stripe straight ahead (x ~ 0) sees only
// those three; the furniture and the pillar stand to the sides.
Scene room_scene() {
  Scene s;
  s.name = "room";
  const double lean = 3 * kDegToRad;
  s.planes.push_back(plane(Vec3(0, 0, 1), 0));    // floor
  s.planes.push_back(plane(Vec3(0, 0, 1), 3.2));  // ceiling
  // Front wall through y = 3 at floor level, its top leaning away: y = 3 + z tan(3 deg). A
  // near wall spans most of the nod (-11 to +41 degrees from the axis), which is what makes
  // the mechanical calibration sensitive to Delta (docs/laser.md).
  s.planes.push_back(plane(Vec3(0, std::cos(lean), -std::sin(lean)), 3 * std::cos(lean)));
  s.planes.push_back(plane(Vec3(1, 0, 0), 3.5));   // right wall
  s.planes.push_back(plane(Vec3(1, 0, 0), -3.5));  // left wall
  s.planes.push_back(plane(Vec3(0, 1, 0), -3));    // back wall
  // A tall cabinet against the right wall, a crate turned on the floor near the left wall.
  s.boxes.push_back(Box{Vec3(3.2, 1.5, 1.0), Vec3(0.3, 0.5, 1.0), 0});
  s.boxes.push_back(Box{Vec3(-2.6, 2.0, 0.4), Vec3(0.4, 0.3, 0.4), 25});
  // A pillar off to the side, out of the beams within 40 degrees of straight ahead that the
  // mechanical calibration uses (mechanical_calibration.hpp).
  s.cylinders.push_back(Cylinder{-2.8, 1.0, 0.2, 0, 3.2});
  return s;
}

// A straight street along +y: road, kerbs and pavements, building fronts with a recess and
// an alley, parked cars, lamp posts and a wall closing the far end.
Scene street_scene() {
  Scene s;
  s.name = "street";
  const double y0 = -20, y1 = 60, kerb = 0.12;
  s.rectangles.push_back(rect(-4, y0, 0, 4, y1, 0));         // road
  s.rectangles.push_back(rect(4, y0, kerb, 7, y1, kerb));    // right pavement
  s.rectangles.push_back(rect(-7, y0, kerb, -4, y1, kerb));  // left pavement
  s.rectangles.push_back(rect(4, y0, 0, 4, y1, kerb));       // right kerb face
  s.rectangles.push_back(rect(-4, y0, 0, -4, y1, kerb));     // left kerb face
  // Right side: fronts of different heights, a recessed entrance for y in [18, 24].
  s.rectangles.push_back(rect(7, y0, kerb, 7, 6, 9));
  s.rectangles.push_back(rect(7, 6, kerb, 7, 18, 12));
  s.rectangles.push_back(rect(11, 18, kerb, 11, 24, 12));  // recess back
  s.rectangles.push_back(rect(7, 18, kerb, 11, 18, 12));   // recess sides
  s.rectangles.push_back(rect(7, 24, kerb, 11, 24, 12));
  s.rectangles.push_back(rect(7, 18, kerb, 11, 24, kerb));  // recess floor
  s.rectangles.push_back(rect(7, 24, kerb, 7, 42, 10.5));
  s.rectangles.push_back(rect(7, 42, kerb, 7, y1, 8));
  // Left side: an alley for y in [30, 34] opening onto a yard with a wall at x = -25.
  s.rectangles.push_back(rect(-7, y0, kerb, -7, 10, 11));
  s.rectangles.push_back(rect(-7, 10, kerb, -7, 30, 7.5));
  s.rectangles.push_back(rect(-7, 34, kerb, -7, y1, 12));
  s.rectangles.push_back(rect(-25, 30, kerb, -7, 34, kerb));  // alley ground
  s.rectangles.push_back(rect(-25, 30, kerb, -7, 30, 7.5));   // alley sides
  s.rectangles.push_back(rect(-25, 34, kerb, -7, 34, 12));
  s.rectangles.push_back(rect(-25, 30, kerb, -25, 34, 6));  // yard wall
  s.rectangles.push_back(rect(-7, y1, 0, 7, y1, 15));       // far end
  // Parked cars (4.2 x 1.8 x 1.5 m) by the kerbs.
  const Vec3 car(0.9, 2.1, 0.75);
  s.boxes.push_back(Box{Vec3(3.0, 8, 0.75), car, 0});
  s.boxes.push_back(Box{Vec3(3.0, 13.5, 0.75), car, 2});
  s.boxes.push_back(Box{Vec3(-3.0, 17, 0.75), car, -3});
  s.boxes.push_back(Box{Vec3(3.0, 31, 0.75), car, 0});
  s.boxes.push_back(Box{Vec3(-3.0, 44, 0.75), car, 4});
  // Lamp posts on the pavements.
  for (double y : {0.0, 15.0, 30.0, 45.0}) {
    s.cylinders.push_back(Cylinder{4.6, y, 0.08, kerb, kerb + 5});
    s.cylinders.push_back(Cylinder{-4.6, y + 7.5, 0.08, kerb, kerb + 5});
  }
  return s;
}

}  // namespace detail

Scene builtin_scene(std::string_view name) {
  if (name == "room") return detail::room_scene();
  if (name == "street") return detail::street_scene();
  if (name == "town") return detail::town_scene();
  if (name == "canyon") return detail::canyon_scene();
  std::string known;
  for (const std::string& n : builtin_scene_names()) known += (known.empty() ? "" : ", ") + n;
  throw SceneError("unknown built-in scene '" + std::string(name) + "' (known: " + known + ")");
}

std::vector<std::string> builtin_scene_names() { return {"room", "street", "town", "canyon"}; }

}  // namespace chronoscan::laser
