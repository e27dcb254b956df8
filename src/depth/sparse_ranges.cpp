#include "chronoscan/depth/sparse_ranges.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace chronoscan::depth {

MeasuredNodes snap_to_pixels(const std::vector<RangeMeasurement>& m, int width, int height,
                             SnapSummary* summary) {
  SnapSummary s;
  MeasuredNodes out;
  out.width = width;
  out.height = height;
  // pixel -> (sum of c * r, sum of c, count)
  std::map<std::uint32_t, std::array<double, 3>> acc;
  for (const auto& x : m) {
    if (!(std::isfinite(x.range) && x.range > 0) ||
        !(std::isfinite(x.confidence) && x.confidence > 0 && x.confidence <= 1) ||
        !std::isfinite(x.u) || !std::isfinite(x.v)) {
      ++s.invalid;
      continue;
    }
    const double px = std::round(x.u), py = std::round(x.v);
    if (px < 0 || py < 0 || px >= width || py >= height) {
      ++s.outside;
      continue;
    }
    const auto key = static_cast<std::uint32_t>(py * width + px);
    auto [it, fresh] = acc.try_emplace(key, std::array<double, 3>{0, 0, 0});
    if (!fresh) ++s.merged;
    it->second[0] += x.confidence * x.range;
    it->second[1] += x.confidence;
    it->second[2] += 1;
    ++s.used;
  }
  for (const auto& [pixel, a] : acc) {
    out.pixel.push_back(pixel);
    out.range.push_back(a[0] / a[1]);
    out.confidence.push_back(a[1] / a[2]);
  }
  if (summary) *summary = s;
  return out;
}

MeasuredNodes measured_from_range_image(const Image& sparse) {
  if (sparse.channels != 1 && !sparse.empty())
    throw std::invalid_argument("measured_from_range_image: the range image has " +
                                std::to_string(sparse.channels) + " channels");
  MeasuredNodes out;
  out.width = sparse.width;
  out.height = sparse.height;
  for (std::size_t i = 0; i < sparse.pixels(); ++i) {
    if (!known_range(sparse.data[i])) continue;
    out.pixel.push_back(static_cast<std::uint32_t>(i));
    out.range.push_back(sparse.data[i]);
    out.confidence.push_back(1.0);
  }
  return out;
}

std::vector<RangeMeasurement> parse_range_csv(std::string_view text, const std::string& name) {
  std::vector<RangeMeasurement> out;
  std::size_t pos = 0;
  int lineno = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++lineno;
    if (auto h = line.find('#'); h != std::string_view::npos) line = line.substr(0, h);
    // Fields separated by commas and/or whitespace.
    std::vector<double> f;
    std::size_t i = 0;
    bool letters = false, bad = false;
    while (i < line.size()) {
      while (i < line.size() &&
             (line[i] == ',' || std::isspace(static_cast<unsigned char>(line[i]))))
        ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && line[j] != ',' &&
             !std::isspace(static_cast<unsigned char>(line[j])))
        ++j;
      const std::string_view tok = line.substr(i, j - i);
      double v = 0;
      const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (r.ec != std::errc() || r.ptr != tok.data() + tok.size()) {
        if (std::isalpha(static_cast<unsigned char>(tok[0])) && f.empty()) letters = true;
        bad = true;
        break;
      }
      f.push_back(v);
      i = j;
    }
    if (f.empty() && !bad) continue;                             // blank or comment
    if (bad && letters && out.empty() && lineno == 1) continue;  // header
    if (bad || (f.size() != 3 && f.size() != 4))
      throw std::runtime_error(name + ":" + std::to_string(lineno) +
                               ": expected \"u,v,range[,confidence]\"");
    RangeMeasurement m;
    m.u = f[0];
    m.v = f[1];
    m.range = f[2];
    if (f.size() == 4) m.confidence = f[3];
    out.push_back(m);
    if (end == text.size()) break;
  }
  return out;
}

std::vector<RangeMeasurement> read_range_csv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::ostringstream s;
  s << f.rdbuf();
  const std::string text = s.str();
  return parse_range_csv(text, path);
}

MeasuredNodes sample_measurements(const Image& truth, double density, std::uint64_t seed) {
  if (truth.channels != 1 && !truth.empty())
    throw std::invalid_argument("sample_measurements: truth must be one channel");
  if (!(density > 0 && density <= 1))
    throw std::invalid_argument("sample_measurements: density must be in (0, 1]");
  std::vector<std::uint32_t> known;
  for (std::size_t i = 0; i < truth.pixels(); ++i)
    if (known_range(truth.data[i])) known.push_back(static_cast<std::uint32_t>(i));
  const auto want = std::min<std::size_t>(
      known.size(), static_cast<std::size_t>(std::llround(density * truth.pixels())));
  // Partial Fisher-Yates with our own generator, so that the draw is the same everywhere.
  std::mt19937_64 rng(seed);
  for (std::size_t k = 0; k < want; ++k) {
    const std::size_t j = k + static_cast<std::size_t>(rng() % (known.size() - k));
    std::swap(known[k], known[j]);
  }
  known.resize(want);
  std::sort(known.begin(), known.end());
  MeasuredNodes out;
  out.width = truth.width;
  out.height = truth.height;
  out.pixel = known;
  for (auto p : known) {
    out.range.push_back(truth.data[p]);
    out.confidence.push_back(1.0);
  }
  return out;
}

Image to_range_image(const MeasuredNodes& nodes) {
  Image r = unknown_range(nodes.width, nodes.height);
  for (std::size_t k = 0; k < nodes.size(); ++k)
    r.data[nodes.pixel[k]] = static_cast<float>(nodes.range[k]);
  return r;
}

}  // namespace chronoscan::depth
