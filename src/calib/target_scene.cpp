// The calibration target as faces of a laser::Scene (thesis fig. 4.10).
#include "chronoscan/calib/target_scene.hpp"

#include <stdexcept>

namespace chronoscan::calib {

void add_target_to_laser_scene(laser::Scene& scene, const TargetModel& model,
                               const Isometry3& T_world_target) {
  const std::string problem = model.validate();
  if (!problem.empty()) throw std::invalid_argument(problem);
  const auto faces = target_faces(model);
  auto add = [&](const std::array<Vec3, 4>& quad) {
    laser::Polygon p;
    for (const Vec3& v : quad) p.vertices.push_back(T_world_target * v);
    scene.polygons.push_back(std::move(p));
  };
  for (const auto& face : faces) add(face);
  // The board's back face and its rim, kBoardThicknessM behind its front face.
  const auto& front = faces[static_cast<int>(TargetPlane::kBack)];
  std::array<Vec3, 4> back;
  for (int i = 0; i < 4; ++i) back[i] = front[i] - kBoardThicknessM * Vec3::UnitZ();
  add(back);
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    add({front[i], front[j], back[j], back[i]});
  }
}

}  // namespace chronoscan::calib
