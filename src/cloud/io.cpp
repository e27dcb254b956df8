// Format detection, dispatch, the writers' file handling and the helpers shared by the
// format readers (scalar types, number parsing and printing, line splitting).
#include "chronoscan/cloud/io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/text.hpp"
#include "io_internal.hpp"

namespace chronoscan::cloud {
namespace io_detail {

void fail(std::string_view source, const std::string& where, const std::string& what) {
  std::string m(source);
  m += ": ";
  if (!where.empty()) m += where + ": ";
  m += what;
  throw CloudIoError(m);
}

std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::kChar:
    case ScalarType::kUchar:
      return 1;
    case ScalarType::kShort:
    case ScalarType::kUshort:
      return 2;
    case ScalarType::kInt:
    case ScalarType::kUint:
    case ScalarType::kFloat:
      return 4;
    case ScalarType::kDouble:
      return 8;
  }
  return 8;
}

const char* scalar_name(ScalarType t) {
  static const char* names[] = {"char", "uchar", "short", "ushort",
                                "int",  "uint",  "float", "double"};
  return names[static_cast<int>(t)];
}

bool parse_scalar_type(std::string_view name, ScalarType* out) {
  struct Entry {
    const char* name;
    ScalarType type;
  };
  static const Entry table[] = {
      {"char", ScalarType::kChar},     {"int8", ScalarType::kChar},
      {"uchar", ScalarType::kUchar},   {"uint8", ScalarType::kUchar},
      {"short", ScalarType::kShort},   {"int16", ScalarType::kShort},
      {"ushort", ScalarType::kUshort}, {"uint16", ScalarType::kUshort},
      {"int", ScalarType::kInt},       {"int32", ScalarType::kInt},
      {"uint", ScalarType::kUint},     {"uint32", ScalarType::kUint},
      {"float", ScalarType::kFloat},   {"float32", ScalarType::kFloat},
      {"double", ScalarType::kDouble}, {"float64", ScalarType::kDouble},
  };
  for (const auto& e : table) {
    if (name == e.name) {
      *out = e.type;
      return true;
    }
  }
  return false;
}

bool is_integer(ScalarType t) { return t != ScalarType::kFloat && t != ScalarType::kDouble; }

namespace {
std::uint64_t load_bits(const unsigned char* p, std::size_t n, bool big_endian) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = big_endian ? i : n - 1 - i;
    v = (v << 8) | p[k];
  }
  return v;
}
void store_bits(std::string* out, std::uint64_t v, std::size_t n, bool big_endian) {
  char b[8];
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = big_endian ? n - 1 - i : i;
    b[k] = static_cast<char>(v & 0xff);
    v >>= 8;
  }
  out->append(b, n);
}
template <class T>
bool integral_in_range(double v) {
  return std::isfinite(v) && v == std::floor(v) &&
         v >= static_cast<double>(std::numeric_limits<T>::min()) &&
         v <= static_cast<double>(std::numeric_limits<T>::max());
}
}  // namespace

double load_scalar(const unsigned char* p, ScalarType t, bool big_endian) {
  const std::uint64_t bits = load_bits(p, scalar_size(t), big_endian);
  switch (t) {
    case ScalarType::kChar:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(bits));
    case ScalarType::kUchar:
      return static_cast<std::uint8_t>(bits);
    case ScalarType::kShort:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(bits));
    case ScalarType::kUshort:
      return static_cast<std::uint16_t>(bits);
    case ScalarType::kInt:
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(bits));
    case ScalarType::kUint:
      return static_cast<std::uint32_t>(bits);
    case ScalarType::kFloat: {
      const auto b32 = static_cast<std::uint32_t>(bits);
      float f;
      std::memcpy(&f, &b32, 4);
      return f;
    }
    case ScalarType::kDouble: {
      double d;
      std::memcpy(&d, &bits, 8);
      return d;
    }
  }
  return 0;
}

void store_scalar(std::string* out, double v, ScalarType t, bool big_endian) {
  std::uint64_t bits = 0;
  if (t == ScalarType::kFloat) {
    const float f = static_cast<float>(v);
    std::uint32_t b32;
    std::memcpy(&b32, &f, 4);
    bits = b32;
  } else if (t == ScalarType::kDouble) {
    std::memcpy(&bits, &v, 8);
  } else {
    bits = static_cast<std::uint64_t>(static_cast<std::int64_t>(v));
  }
  store_bits(out, bits, scalar_size(t), big_endian);
}

bool fits(double v, ScalarType t) {
  switch (t) {
    case ScalarType::kChar:
      return integral_in_range<std::int8_t>(v);
    case ScalarType::kUchar:
      return integral_in_range<std::uint8_t>(v);
    case ScalarType::kShort:
      return integral_in_range<std::int16_t>(v);
    case ScalarType::kUshort:
      return integral_in_range<std::uint16_t>(v);
    case ScalarType::kInt:
      return integral_in_range<std::int32_t>(v);
    case ScalarType::kUint:
      return integral_in_range<std::uint32_t>(v);
    case ScalarType::kFloat:
      return !std::isfinite(v) || std::fabs(v) <= std::numeric_limits<float>::max();
    case ScalarType::kDouble:
      return true;
  }
  return false;
}

bool parse_int64(std::string_view s, std::int64_t* out) {
  return common::parse_integer(s, out) == common::NumberStatus::kOk;
}

bool parse_double(std::string_view s, double* out) {
  // Out-of-range values are not usable numbers; inf and nan are left to the caller.
  const common::NumberStatus status = common::parse_real(s, out);
  return status == common::NumberStatus::kOk || status == common::NumberStatus::kNotFinite;
}

bool parse_typed(std::string_view s, ScalarType t, double* out) {
  if (is_integer(t)) {
    std::int64_t i;
    if (!parse_int64(s, &i)) return false;
    *out = static_cast<double>(i);
    return fits(*out, t);
  }
  if (!parse_double(s, out)) return false;
  if (t == ScalarType::kFloat) {
    if (!fits(*out, t)) return false;
    *out = static_cast<float>(*out);
  }
  return true;
}

void append_number(std::string* out, double v, ScalarType t) {
  char buf[64];
  std::to_chars_result r;
  if (is_integer(t)) {
    r = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v));
  } else if (t == ScalarType::kFloat) {
    r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
  } else {
    r = std::to_chars(buf, buf + sizeof buf, v);
  }
  out->append(buf, r.ptr);
}

bool LineReader::next(std::string_view* line) {
  if (pos_ >= data_.size()) return false;
  const std::size_t end = data_.find('\n', pos_);
  const std::size_t stop = end == std::string_view::npos ? data_.size() : end;
  std::string_view l = data_.substr(pos_, stop - pos_);
  if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  pos_ = end == std::string_view::npos ? data_.size() : end + 1;
  line_ = next_line_++;
  *line = l;
  return true;
}

void split_ws(std::string_view line, std::vector<std::string_view>* tokens,
              std::size_t max_tokens) {
  tokens->clear();
  std::size_t i = 0;
  const auto ws = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' || c == '\n';
  };
  while (i < line.size()) {
    while (i < line.size() && ws(line[i])) ++i;
    if (i >= line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && !ws(line[i])) ++i;
    tokens->push_back(line.substr(start, i - start));
    if (tokens->size() > max_tokens) return;
  }
}

void check_cloud_for_write(const PointCloud& cloud, std::string_view dest) {
  if (auto m = cloud.validate(); !m.empty()) fail(dest, "", "cannot write: " + m);
  for (std::size_t i = 0; i < cloud.extra.size(); ++i) {
    const auto& e = cloud.extra[i];
    ScalarType t;
    if (e.name.empty() || std::any_of(e.name.begin(), e.name.end(), [](char c) {
          return static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f;
        }))
      fail(dest, "",
           "cannot write: extra property " + quote(e.name) +
               " has an empty name or one with "
               "spaces or control characters");
    if (!parse_scalar_type(e.type, &t))
      fail(dest, "",
           "cannot write: extra property " + quote(e.name) + " has unknown type " + quote(e.type));
    for (std::size_t j = 0; j < i; ++j)
      if (cloud.extra[j].name == e.name)
        fail(dest, "", "cannot write: extra property " + quote(e.name) + " appears twice");
    for (std::size_t k = 0; k < e.values.size(); ++k)
      if (!fits(e.values[k], t)) {
        std::string v;
        append_number(&v, e.values[k]);
        fail(dest, "",
             "cannot write: extra property " + quote(e.name) + " point " + std::to_string(k) +
                 ": value " + v + " does not fit " + e.type);
      }
  }
}

void add_fan(const std::vector<std::uint32_t>& poly, std::vector<std::array<std::uint32_t, 3>>* out,
             std::size_t* dropped) {
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
    const std::array<std::uint32_t, 3> t{poly[0], poly[i], poly[i + 1]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++*dropped;
      continue;
    }
    out->push_back(t);
  }
}

}  // namespace io_detail

using namespace io_detail;

namespace {

std::string lower_extension(std::string_view path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash)) return {};
  std::string ext(path.substr(dot + 1));
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string magic_format(std::string_view bytes) {
  LineReader lines(bytes.substr(0, std::min<std::size_t>(bytes.size(), 4096)));
  std::string_view line;
  std::vector<std::string_view> tok;
  bool first = true;
  while (lines.next(&line)) {
    split_ws(line, &tok, 1);
    if (first && tok.size() == 1 && tok[0] == "ply") return "ply";
    first = false;
    if (tok.empty()) continue;
    if (tok[0][0] == '#') continue;
    if (tok[0] == "VERSION" || tok[0] == "FIELDS") return "pcd";
    // OFF keyword, optionally followed by the counts on the same line.
    if (tok[0] == "OFF" || tok[0] == "COFF" || tok[0] == "NOFF" || tok[0] == "CNOFF" ||
        tok[0] == "NCOFF")
      return "off";
    return {};
  }
  return {};
}

std::string read_whole(const std::string& path) {
  try {
    return common::read_file(path);
  } catch (const CloudIoError&) {
    throw;
  } catch (const std::exception& e) {
    throw CloudIoError(path + ": cannot read: " + e.what());
  }
}

void write_bytes(const std::string& path, const std::string& bytes) {
  try {
    common::write_file_atomically(path, bytes);
  } catch (const std::exception& e) {
    throw CloudIoError(path + ": cannot write: " + e.what());
  }
}

}  // namespace

std::string detect_cloud_format(std::string_view path, std::string_view bytes) {
  if (auto m = magic_format(bytes); !m.empty()) return m;
  const std::string ext = lower_extension(path);
  for (const char* f : {"xyz", "pwn", "ply", "pcd", "off"})
    if (ext == f) return ext;
  fail(path, "",
       "unknown point cloud format (no PLY/PCD/OFF magic, extension " +
           (ext.empty() ? std::string("missing") : quote(ext)) +
           "; known: .ply .pcd .xyz .pwn .off)");
}

PointCloud parse_point_cloud(std::string_view bytes, std::string_view format,
                             std::string_view source_name, ReadStats* stats) {
  ReadStats local;
  ReadStats* s = stats ? stats : &local;
  *s = ReadStats{};
  s->format = std::string(format);
  if (format == "ply") return parse_ply_cloud(bytes, source_name, s);
  if (format == "pcd") return parse_pcd(bytes, source_name, s);
  if (format == "xyz") return parse_xyz(bytes, source_name, false, s);
  if (format == "pwn") return parse_xyz(bytes, source_name, true, s);
  if (format == "off") return parse_off_cloud(bytes, source_name, s);
  fail(source_name, "", "unknown point cloud format " + quote(format));
}

TriangleMesh parse_mesh(std::string_view bytes, std::string_view format,
                        std::string_view source_name, ReadStats* stats) {
  ReadStats local;
  ReadStats* s = stats ? stats : &local;
  *s = ReadStats{};
  s->format = std::string(format);
  if (format == "ply") return parse_ply_mesh(bytes, source_name, s);
  if (format == "off") return parse_off_mesh(bytes, source_name, s);
  fail(source_name, "", "unknown mesh format " + quote(format) + " (known: ply, off)");
}

PointCloud read_point_cloud(const std::string& path) { return read_point_cloud(path, nullptr); }

PointCloud read_point_cloud(const std::string& path, ReadStats* stats) {
  const std::string bytes = read_whole(path);
  return parse_point_cloud(bytes, detect_cloud_format(path, bytes), path, stats);
}

TriangleMesh read_mesh(const std::string& path) { return read_mesh(path, nullptr); }

TriangleMesh read_mesh(const std::string& path, ReadStats* stats) {
  const std::string bytes = read_whole(path);
  const std::string format = detect_cloud_format(path, bytes);
  if (format != "ply" && format != "off")
    fail(path, "", "format " + format + " holds no mesh (meshes: .ply, .off)");
  return parse_mesh(bytes, format, path, stats);
}

std::string encode_ply(const PointCloud& cloud, PlyEncoding encoding) {
  return encode_ply_cloud(cloud, encoding, "encode_ply");
}

std::string encode_mesh_ply(const TriangleMesh& mesh, PlyEncoding encoding) {
  return encode_ply_mesh(mesh, encoding, "encode_mesh_ply");
}

std::string encode_point_cloud(const PointCloud& cloud, std::string_view format) {
  if (format == "ply") return encode_ply_cloud(cloud, PlyEncoding::kBinaryLittleEndian, "encode");
  if (format == "pcd") return encode_pcd_binary(cloud, "encode");
  if (format == "xyz") return encode_xyz(cloud, false, "encode");
  if (format == "pwn") return encode_xyz(cloud, true, "encode");
  fail("encode", "",
       "cannot write point cloud format " + quote(format) + " (known: ply, pcd, xyz, pwn)");
}

void write_ply(const std::string& path, const PointCloud& cloud, PlyEncoding encoding) {
  write_bytes(path, encode_ply_cloud(cloud, encoding, path));
}

void write_mesh_ply(const std::string& path, const TriangleMesh& mesh, PlyEncoding encoding) {
  write_bytes(path, encode_ply_mesh(mesh, encoding, path));
}

void write_point_cloud(const std::string& path, const PointCloud& cloud) {
  const std::string ext = lower_extension(path);
  std::string bytes;
  if (ext == "ply") {
    bytes = encode_ply_cloud(cloud, PlyEncoding::kBinaryLittleEndian, path);
  } else if (ext == "pcd") {
    bytes = encode_pcd_binary(cloud, path);
  } else if (ext == "xyz" || ext == "pwn") {
    bytes = encode_xyz(cloud, ext == "pwn", path);
  } else {
    fail(path, "", "cannot choose a format from the extension (known: .ply .pcd .xyz .pwn)");
  }
  write_bytes(path, bytes);
}

}  // namespace chronoscan::cloud
