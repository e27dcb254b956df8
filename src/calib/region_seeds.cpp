// The region seeds file of `chronoscan calib target-image` (thesis sec. 4.2.4: "the user is
// asked to roughly locate the differently shaded parts of the target in the image"): two
// lines "front U V" and "back U V", pixel positions in the rectified image, '#' comments.
#include <array>
#include <cstdio>
#include <string>
#include <string_view>

#include "chronoscan/calib/target_image.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/text.hpp"

namespace chronoscan::calib {
namespace {

class SeedsParser {
 public:
  explicit SeedsParser(const std::string& name) : name_(name) {}

  RegionSeeds run(std::string_view text) {
    std::size_t pos = 0;
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
      ++line_;
      parse_line(text.substr(pos, end - pos));
      pos = end + 1;
    }
    if (!have_[0]) fail_file("no 'front U V' line");
    if (!have_[1]) fail_file("no 'back U V' line");
    return seeds_;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw CalibFileError(name_ + ":" + std::to_string(line_) + ": " + what);
  }
  [[noreturn]] void fail_file(const std::string& what) const {
    throw CalibFileError(name_ + ": " + what);
  }

  void parse_line(std::string_view line) {
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    const std::vector<std::string_view> tok = common::split_ws(line);
    if (tok.empty()) return;
    int which = -1;
    if (tok[0] == "front") which = 0;
    if (tok[0] == "back") which = 1;
    if (which < 0) fail("unknown keyword " + common::quote(tok[0]) + " (expected front or back)");
    const std::string key(tok[0]);
    if (tok.size() != 3)
      fail(key + " expects 2 numbers (U V), found " + std::to_string(tok.size() - 1));
    if (have_[which]) fail(key + " given twice");
    Vec2 p;
    for (int i = 0; i < 2; ++i) {
      double v = 0;
      const common::NumberStatus status = common::parse_real(tok[1 + i], &v);
      if (status == common::NumberStatus::kNotFinite)
        fail(key + ": " + common::quote(tok[1 + i]) + " is not finite");
      if (status == common::NumberStatus::kOutOfRange)
        fail(key + ": " + common::quote(tok[1 + i]) + " is out of range");
      if (status != common::NumberStatus::kOk)
        fail(key + ": " + common::quote(tok[1 + i]) + " is not a number");
      p[i] = v;
    }
    (which == 0 ? seeds_.front : seeds_.back) = p;
    have_[which] = true;
  }

  const std::string& name_;
  std::size_t line_ = 0;
  std::array<bool, 2> have_{false, false};
  RegionSeeds seeds_;
};

}  // namespace

RegionSeeds parse_region_seeds(std::string_view text, const std::string& name) {
  return SeedsParser(name).run(text);
}

RegionSeeds read_region_seeds(const std::string& path) {
  return parse_region_seeds(common::read_file_as<CalibFileError>(path), path);
}

std::string format_region_seeds(const RegionSeeds& seeds) {
  return "front " + common::round_trip(seeds.front.x()) + " " +
         common::round_trip(seeds.front.y()) + "\nback " + common::round_trip(seeds.back.x()) +
         " " + common::round_trip(seeds.back.y()) + "\n";
}

}  // namespace chronoscan::calib
