// Session directories (session.hpp): reading DIR/session.json and the camera and target files
// it names, every error naming the file and the field; and writing session.json.
#include "chronoscan/calib/session.hpp"

#include <set>
#include <stdexcept>

#include "calib_file_json.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/nodder.hpp"

namespace chronoscan::calib {

using detail::Json;

namespace {

std::string join(const std::string& dir, const std::string& file) {
  if (dir.empty() || (!file.empty() && file.front() == '/')) return file;
  return dir.back() == '/' ? dir + file : dir + "/" + file;
}

// The reader of one session.json: every error is "<file>: <field>: <what>".
struct SessionReader {
  detail::JsonFileReader r;
  std::string dir;

  void only_keys(const Json& obj, const std::string& prefix,
                 const std::set<std::string>& known) const {
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!known.count(it.key())) r.fail(prefix + it.key(), "unknown key");
  }

  std::string path(const Json& obj, const std::string& prefix, const char* key) const {
    const std::string s = r.string(r.member(obj, prefix, key), prefix + key);
    if (s.empty()) r.fail(prefix + key, "empty path");
    return s;
  }

  CropBox crop(const Json& v, const std::string& field) const {
    const Eigen::Matrix<double, 6, 1> c = r.vector<6>(v, field);
    CropBox box{c.head<3>(), c.tail<3>()};
    if (!(box.min.array() < box.max.array()).all())
      r.fail(field, "expected [xmin, ymin, zmin, xmax, ymax, zmax] with min < max");
    return box;
  }

  ChessboardSpec board(const Json& v) const {
    if (!v.is_object()) r.fail("board", "expected an object {\"cols\", \"rows\", \"square_m\"}");
    only_keys(v, "board.", {"cols", "rows", "square_m", "margin_squares"});
    ChessboardSpec b;
    b.cols = static_cast<int>(r.integer(r.member(v, "board.", "cols"), "board.cols", 2, 1000));
    b.rows = static_cast<int>(r.integer(r.member(v, "board.", "rows"), "board.rows", 2, 1000));
    b.square_m = r.number(r.member(v, "board.", "square_m"), "board.square_m");
    if (const Json* m = r.optional_member(v, "margin_squares"))
      b.margin_squares = r.number(*m, "board.margin_squares");
    if (const std::string m = b.validate(); !m.empty()) r.fail("board", m);
    return b;
  }

  SessionPose pose(const Json& v, std::size_t i) const {
    const std::string p = "poses[" + std::to_string(i) + "].";
    if (!v.is_object()) r.fail(p.substr(0, p.size() - 1), "expected an object");
    only_keys(v, p,
              {"laser", "image", "crop", "seeds", "board_laser", "board_image", "board_crop"});
    SessionPose s;
    s.laser = path(v, p, "laser");
    s.image = path(v, p, "image");
    s.crop = crop(r.member(v, p, "crop"), p + "crop");
    if (r.optional_member(v, "seeds")) s.seeds = path(v, p, "seeds");
    const bool bl = r.optional_member(v, "board_laser"), bi = r.optional_member(v, "board_image"),
               bc = r.optional_member(v, "board_crop");
    if (bl || bi || bc) {
      if (!bl) r.fail(p + "board_laser", "missing (board_image and board_crop need it)");
      if (!bi) r.fail(p + "board_image", "missing (board_laser and board_crop need it)");
      if (!bc) r.fail(p + "board_crop", "missing (board_laser and board_image need it)");
      s.board_laser = path(v, p, "board_laser");
      s.board_image = path(v, p, "board_image");
      s.board_crop = crop(r.member(v, p, "board_crop"), p + "board_crop");
    }
    return s;
  }

  camera::CameraModel camera(const std::string& file) const {
    try {
      return camera::read_camera_yaml(join(dir, file));
    } catch (const camera::CameraYamlError& e) {
      throw CalibFileError(e.what());
    } catch (const std::runtime_error& e) {
      r.fail("camera", e.what());
    }
  }

  Session read(std::string_view text) const {
    Json doc;
    try {
      doc = Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
      r.fail("", std::string("invalid JSON: ") + e.what());
    }
    if (!doc.is_object()) r.fail("", "expected a JSON object at the top level");
    only_keys(
        doc, "",
        {"format", "version", "camera", "target", "board", "initial_T_camera_laser", "poses"});
    Session s;
    s.dir = dir;
    s.camera = camera(path(doc, "", "camera"));
    s.target = read_target_model(join(dir, path(doc, "", "target")));
    if (const Json* b = r.optional_member(doc, "board")) s.board = board(*b);
    s.initial_T_camera_laser =
        r.transform(r.member(doc, "", "initial_T_camera_laser"), "initial_T_camera_laser");
    const Json& poses = r.member(doc, "", "poses");
    if (!poses.is_array() || poses.empty()) r.fail("poses", "expected a non-empty list of poses");
    for (std::size_t i = 0; i < poses.size(); ++i) s.poses.push_back(pose(poses[i], i));
    return s;
  }
};

Json crop_json(const CropBox& c) {
  return Json::array({c.min.x(), c.min.y(), c.min.z(), c.max.x(), c.max.y(), c.max.z()});
}

}  // namespace

Isometry3 to_isometry(const PoseXyzRpy& pose) {
  return laser::pose_from_xyz_rpy(pose.xyz_m, pose.rpy_deg);
}

PoseXyzRpy to_xyz_rpy(const Isometry3& T) {
  return {T.translation(), laser::rpy_deg_from_rotation(T.linear())};
}

Session read_session(const std::string& dir) {
  const std::string name = join(dir, "session.json");
  std::string text;
  try {
    text = common::read_file(name);
  } catch (const std::runtime_error& e) {
    throw CalibFileError(e.what());
  }
  return SessionReader{detail::JsonFileReader(name), dir}.read(text);
}

std::string format_session_json(const Session& s) {
  const PoseXyzRpy guess = to_xyz_rpy(s.initial_T_camera_laser);
  Json poses = Json::array();
  for (const SessionPose& p : s.poses) {
    Json j = {{"laser", p.laser}, {"image", p.image}, {"crop", crop_json(p.crop)}};
    if (p.seeds) j["seeds"] = *p.seeds;
    if (p.board_laser && p.board_image && p.board_crop) {
      j["board_laser"] = *p.board_laser;
      j["board_image"] = *p.board_image;
      j["board_crop"] = crop_json(*p.board_crop);
    }
    poses.push_back(j);
  }
  const Json doc = {{"camera", "camera.yaml"},
                    {"target", "target.json"},
                    {"board",
                     {{"cols", s.board.cols},
                      {"rows", s.board.rows},
                      {"square_m", s.board.square_m},
                      {"margin_squares", s.board.margin_squares}}},
                    {"initial_T_camera_laser",
                     {{"xyz_m", detail::vector_json(guess.xyz_m)},
                      {"rpy_deg", detail::vector_json(guess.rpy_deg)}}},
                    {"poses", poses}};
  return detail::dump_json(doc);
}

}  // namespace chronoscan::calib
