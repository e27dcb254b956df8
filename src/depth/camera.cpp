#include "chronoscan/depth/camera.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace chronoscan::depth {

std::string PinholeCamera::validate() const {
  if (!(std::isfinite(fx) && fx > 0 && std::isfinite(fy) && fy > 0))
    return "focal lengths must be finite and > 0";
  if (!(std::isfinite(cx) && std::isfinite(cy))) return "principal point must be finite";
  return {};
}

PinholeCamera parse_intrinsics(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (auto h = line.find('#'); h != std::string::npos) line.erase(h);
    // Middlebury calib.txt: cam0=[f 0 cx; 0 f cy; 0 0 1]
    if (auto eq = line.find('='); eq != std::string::npos) {
      const std::string key = line.substr(0, eq);
      if (key.find("cam0") == std::string::npos) continue;
      line = line.substr(eq + 1);
      for (char& c : line)
        if (c == '[' || c == ']' || c == ';') c = ' ';
      std::istringstream v(line);
      std::vector<double> m;
      double d;
      while (v >> d) m.push_back(d);
      if (m.size() != 9)
        throw std::runtime_error(name + ":" + std::to_string(lineno) +
                                 ": cam0 must be a 3x3 matrix");
      PinholeCamera c{m[0], m[4], m[2], m[5]};
      if (auto msg = c.validate(); !msg.empty())
        throw std::runtime_error(name + ":" + std::to_string(lineno) + ": " + msg);
      return c;
    }
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream v(line);
    std::vector<double> m;
    double d;
    while (v >> d) m.push_back(d);
    if (m.empty()) {
      if (line.find_first_not_of(" \t\r") != std::string::npos)
        throw std::runtime_error(name + ":" + std::to_string(lineno) +
                                 ": expected \"fx fy cx cy\"");
      continue;
    }
    if (m.size() != 4 || !v.eof())
      throw std::runtime_error(name + ":" + std::to_string(lineno) +
                               ": expected four numbers \"fx fy cx cy\"");
    PinholeCamera c{m[0], m[1], m[2], m[3]};
    if (auto msg = c.validate(); !msg.empty())
      throw std::runtime_error(name + ":" + std::to_string(lineno) + ": " + msg);
    return c;
  }
  throw std::runtime_error(name + ": no intrinsics found");
}

PinholeCamera read_intrinsics(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::ostringstream s;
  s << f.rdbuf();
  return parse_intrinsics(s.str(), path);
}

}  // namespace chronoscan::depth
