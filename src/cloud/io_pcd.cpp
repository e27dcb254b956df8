// PCD reader and writer, from the PCD file format description (Point Cloud Library
// documentation, "The PCD (Point Cloud Data) file format", v0.7):
//
//   VERSION 0.7          FIELDS x y z rgb      SIZE 4 4 4 4     TYPE F F F U
//   COUNT 1 1 1 1        WIDTH 640             HEIGHT 480       VIEWPOINT 0 0 0 1 0 0 0
//   POINTS 307200        DATA ascii|binary|binary_compressed
//
// '#' lines are comments. TYPE is I (signed), U (unsigned) or F (float); SIZE is bytes per
// value; COUNT values per field. HEIGHT > 1 means an organized (image-like) cloud whose
// invalid points are NaN. ascii: one point per line. binary: packed little-endian records in
// FIELDS order. binary_compressed: uint32 compressed size, uint32 uncompressed size, then an
// LZF stream that expands to the fields one after another (all points' x, then all y, ...).
// rgb / rgba hold 8-bit colours packed as 0x(AA)RRGGBB in the 4 bytes of a float or uint.
//
// LZF (Marc Lehmann's format, as described in liblzf's lzf.h / LZF specification): a
// sequence of chunks, each starting with a control byte c:
//   c < 32:       a literal run of c + 1 bytes follows;
//   c >= 32:      a back reference: length L = c >> 5 (if L == 7, add the next byte), offset
//                 ((c & 31) << 8) + next byte; copy L + 2 bytes from (output end - offset - 1),
//                 byte by byte (the source may overlap the bytes being written).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "io_internal.hpp"

namespace chronoscan::cloud::io_detail {

std::string lzf_decompress(std::string_view in, std::size_t expected, std::string_view src,
                           std::size_t base) {
  std::string out(expected, '\0');
  char* o = out.data();
  std::size_t op = 0, ip = 0;
  const auto where = [&](std::size_t at) { return "byte " + std::to_string(base + at); };
  const auto overflow = [&](std::size_t at) {
    fail(src, where(at),
         "LZF data expands past the declared " + std::to_string(expected) + " bytes");
  };
  while (ip < in.size()) {
    const std::size_t chunk = ip;
    const auto c = static_cast<unsigned char>(in[ip++]);
    if (c < 32) {
      const std::size_t len = std::size_t{c} + 1;
      if (len > in.size() - ip) fail(src, where(chunk), "LZF literal run past the end of the data");
      if (len > expected - op) overflow(chunk);
      std::memcpy(o + op, in.data() + ip, len);
      op += len;
      ip += len;
      continue;
    }
    std::size_t len = c >> 5;
    if (len == 7) {
      if (ip >= in.size()) fail(src, where(chunk), "LZF back reference cut off");
      len += static_cast<unsigned char>(in[ip++]);
    }
    if (ip >= in.size()) fail(src, where(chunk), "LZF back reference cut off");
    const std::size_t offset =
        (std::size_t{c & 31u} << 8) + static_cast<unsigned char>(in[ip++]) + 1;
    len += 2;
    if (offset > op)
      fail(src, where(chunk),
           "LZF back reference to " + std::to_string(offset) + " bytes back, only " +
               std::to_string(op) + " written");
    if (len > expected - op) overflow(chunk);
    // Byte by byte: the source may overlap the bytes being written (offset < len).
    for (std::size_t from = op - offset, end = op + len; op < end;) o[op++] = o[from++];
  }
  if (op != expected)
    fail(src, where(in.size()),
         "LZF data expands to " + std::to_string(op) + " bytes, " + std::to_string(expected) +
             " declared");
  return out;
}

namespace {

struct Field {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
  std::size_t offset = 0;  ///< byte offset in a packed record
  std::size_t column = 0;  ///< first value column
};

enum Slot { kX, kY, kZ, kNx, kNy, kNz, kRgb, kVx, kVy, kVz, kT, kSlots, kExtra, kPad };

Slot slot_for(std::string_view name, char type, std::size_t size, std::size_t count) {
  if (name == "_") return kPad;
  if (count != 1) return kExtra;
  static const std::pair<const char*, Slot> table[] = {
      {"x", kX},         {"y", kY},     {"z", kZ},     {"normal_x", kNx}, {"normal_y", kNy},
      {"normal_z", kNz}, {"vp_x", kVx}, {"vp_y", kVy}, {"vp_z", kVz}};
  for (const auto& [n, s] : table)
    if (name == n) return s;
  if ((name == "rgb" || name == "rgba") && size == 4) return kRgb;
  if (name == "t" && type == 'F') return kT;
  return kExtra;
}

/// PLY type name for an extra field (8-byte integers become double: PLY has none).
ScalarType field_scalar(const Field& f) {
  if (f.type == 'F') return f.size == 4 ? ScalarType::kFloat : ScalarType::kDouble;
  const bool s = f.type == 'I';
  switch (f.size) {
    case 1:
      return s ? ScalarType::kChar : ScalarType::kUchar;
    case 2:
      return s ? ScalarType::kShort : ScalarType::kUshort;
    case 4:
      return s ? ScalarType::kInt : ScalarType::kUint;
    default:
      return ScalarType::kDouble;
  }
}

struct Header {
  std::vector<Field> fields;
  std::size_t record = 0;  ///< bytes per point
  std::size_t columns = 0;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data;
  std::size_t body = 0;
  std::size_t body_line = 0;
};

constexpr std::uint64_t kMaxPoints = std::numeric_limits<std::uint32_t>::max();

Header parse_header(std::string_view bytes, std::string_view src) {
  Header h;
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  const auto where = [&] { return "line " + std::to_string(lines.line_number()); };
  bool have_width = false, have_points = false, have_size = false, have_type = false;
  const auto count_value = [&](std::string_view s, const char* what) {
    std::int64_t v;
    if (!parse_int64(s, &v) || v < 0)
      fail(src, where(), std::string("bad ") + what + " " + quote(s));
    if (static_cast<std::uint64_t>(v) > kMaxPoints)
      fail(src, where(),
           std::string(what) + " " + std::string(s) + " exceeds the limit of " +
               std::to_string(kMaxPoints));
    return static_cast<std::uint64_t>(v);
  };
  std::vector<std::string> f_names, f_sizes, f_types, f_counts;
  while (true) {
    if (!lines.next(&line)) fail(src, where(), "the PCD header has no DATA line");
    split_ws(line, &tok);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string_view kw = tok[0];
    const auto rest = [&] {
      std::vector<std::string> v;
      for (std::size_t i = 1; i < tok.size(); ++i) v.emplace_back(tok[i]);
      return v;
    };
    if (kw == "VERSION") continue;
    if (kw == "FIELDS" || kw == "COLUMNS") {
      f_names = rest();
    } else if (kw == "SIZE") {
      f_sizes = rest();
      have_size = true;
    } else if (kw == "TYPE") {
      f_types = rest();
      have_type = true;
    } else if (kw == "COUNT") {
      f_counts = rest();
    } else if (kw == "WIDTH") {
      if (tok.size() != 2) fail(src, where(), "WIDTH needs one value");
      h.width = count_value(tok[1], "WIDTH");
      have_width = true;
    } else if (kw == "HEIGHT") {
      if (tok.size() != 2) fail(src, where(), "HEIGHT needs one value");
      h.height = count_value(tok[1], "HEIGHT");
    } else if (kw == "POINTS") {
      if (tok.size() != 2) fail(src, where(), "POINTS needs one value");
      h.points = count_value(tok[1], "POINTS");
      have_points = true;
    } else if (kw == "VIEWPOINT") {
      if (tok.size() != 8) fail(src, where(), "VIEWPOINT needs 7 values");
      for (std::size_t i = 1; i < 8; ++i) {
        double v;
        if (!parse_double(tok[i], &v) || !std::isfinite(v))
          fail(src, where(), "bad VIEWPOINT value " + quote(tok[i]));
      }
    } else if (kw == "DATA") {
      if (tok.size() != 2) fail(src, where(), "DATA needs one value");
      if (tok[1] != "ascii" && tok[1] != "binary" && tok[1] != "binary_compressed")
        fail(src, where(), "unknown PCD DATA encoding " + quote(tok[1]));
      h.data = std::string(tok[1]);
      break;
    } else {
      fail(src, where(), "unknown PCD header keyword " + quote(kw));
    }
  }
  const std::string data_where = where();
  h.body = lines.offset();
  h.body_line = lines.line_number() + 1;
  if (f_names.empty()) fail(src, data_where, "the PCD header has no FIELDS");
  if (!have_size || !have_type) fail(src, data_where, "the PCD header needs SIZE and TYPE");
  if (f_counts.empty()) f_counts.assign(f_names.size(), "1");
  if (f_sizes.size() != f_names.size() || f_types.size() != f_names.size() ||
      f_counts.size() != f_names.size())
    fail(src, data_where,
         "FIELDS, SIZE, TYPE and COUNT have different lengths (" + std::to_string(f_names.size()) +
             ", " + std::to_string(f_sizes.size()) + ", " + std::to_string(f_types.size()) + ", " +
             std::to_string(f_counts.size()) + ")");
  if (!have_width) fail(src, data_where, "the PCD header has no WIDTH");
  if (h.height == 0 && h.width != 0) fail(src, data_where, "HEIGHT is 0");
  if (h.height != 0 && h.width > kMaxPoints / h.height)
    fail(src, data_where, "WIDTH x HEIGHT exceeds the limit of " + std::to_string(kMaxPoints));
  if (!have_points) h.points = h.width * h.height;
  if (h.points != h.width * h.height)
    fail(src, data_where,
         "POINTS " + std::to_string(h.points) + " differs from WIDTH x HEIGHT " +
             std::to_string(h.width * h.height));
  for (std::size_t i = 0; i < f_names.size(); ++i) {
    Field f;
    f.name = f_names[i];
    std::int64_t v;
    if (!parse_int64(f_sizes[i], &v) || (v != 1 && v != 2 && v != 4 && v != 8))
      fail(src, data_where, "field " + f.name + ": bad SIZE " + quote(f_sizes[i]));
    f.size = static_cast<std::size_t>(v);
    if (f_types[i].size() != 1 ||
        std::string_view("IUF").find(f_types[i][0]) == std::string_view::npos)
      fail(src, data_where, "field " + f.name + ": bad TYPE " + quote(f_types[i]));
    f.type = f_types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      fail(src, data_where, "field " + f.name + ": TYPE F needs SIZE 4 or 8");
    if (!parse_int64(f_counts[i], &v) || v < 1 || v > 65536)
      fail(src, data_where, "field " + f.name + ": bad COUNT " + quote(f_counts[i]));
    f.count = static_cast<std::size_t>(v);
    for (const auto& g : h.fields)
      if (g.name == f.name && f.name != "_")
        fail(src, data_where, "field " + f.name + " appears twice");
    f.offset = h.record;
    f.column = h.columns;
    h.record += f.size * f.count;
    h.columns += f.count;
    if (h.record > (1u << 24)) fail(src, data_where, "PCD records larger than 16 MiB");
    h.fields.push_back(f);
  }
  return h;
}

double load_field(const unsigned char* p, const Field& f) {
  if (f.size == 8 && f.type != 'F') {
    std::uint64_t bits = 0;
    for (int i = 7; i >= 0; --i) bits = (bits << 8) | p[i];
    return f.type == 'I' ? static_cast<double>(static_cast<std::int64_t>(bits))
                         : static_cast<double>(bits);
  }
  return load_scalar(p, field_scalar(f), false);
}

std::uint32_t load_u32(const unsigned char* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}

// The body's values, one column per field component, decoded from any of the encodings.
struct PcdBody {
  const Header& h;
  std::string_view src;
  std::size_t n = h.points;
  std::vector<bool> is_rgb;
  std::vector<std::vector<double>> cols;

  PcdBody(const Header& header, std::string_view source)
      : h(header), src(source), is_rgb(h.fields.size()), cols(h.columns) {
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      const auto& f = h.fields[i];
      is_rgb[i] = slot_for(f.name, f.type, f.size, f.count) == kRgb;
    }
  }

  // Decodes point-major (stride = record) or field-major (stride = value size) layouts.
  void decode(const unsigned char* base, bool field_major) {
    for (auto& c : cols) c.resize(n);
    for (std::size_t fi = 0; fi < h.fields.size(); ++fi) {
      const auto& f = h.fields[fi];
      for (std::size_t k = 0; k < f.count; ++k) {
        auto& col = cols[f.column + k];
        const unsigned char* p =
            field_major ? base + f.offset * n + k * f.size : base + f.offset + k * f.size;
        const std::size_t stride = field_major ? f.size * f.count : h.record;
        for (std::size_t i = 0; i < n; ++i, p += stride)
          col[i] = is_rgb[fi] ? static_cast<double>(load_u32(p)) : load_field(p, f);
      }
    }
  }

  void read_ascii(std::string_view body) {
    // At least two bytes per value: do not trust POINTS beyond what the data can hold.
    const std::size_t cap =
        std::min<std::size_t>(n, body.size() / (2 * std::max<std::size_t>(h.columns, 1)) + 1);
    for (auto& c : cols) c.reserve(cap);
    LineReader lines(body, h.body_line);
    std::string_view line;
    std::vector<std::string_view> tok;
    std::size_t got = 0;
    while (lines.next(&line)) {
      split_ws(line, &tok, h.columns);
      if (tok.empty() || tok[0][0] == '#') continue;
      const std::string where = "line " + std::to_string(lines.line_number());
      if (got == n) fail(src, where, "more points than the " + std::to_string(n) + " declared");
      if (tok.size() != h.columns)
        fail(src, where,
             "expected " + std::to_string(h.columns) + " values, found " +
                 (tok.size() > h.columns ? "more" : std::to_string(tok.size())));
      for (std::size_t fi = 0; fi < h.fields.size(); ++fi) {
        const auto& f = h.fields[fi];
        for (std::size_t k = 0; k < f.count; ++k) {
          const std::string_view s = tok[f.column + k];
          double v = 0;
          bool ok;
          if (is_rgb[fi] && f.type == 'F') {
            // Packed colour written as the float with the colour's bits.
            ok = parse_double(s, &v);
            if (ok) {
              const float fl = static_cast<float>(v);
              std::uint32_t bits;
              std::memcpy(&bits, &fl, 4);
              v = bits;
            }
          } else if (f.type == 'F') {
            ok = parse_typed(s, f.size == 4 ? ScalarType::kFloat : ScalarType::kDouble, &v);
          } else if (f.size == 8) {
            std::int64_t iv;
            ok = parse_int64(s, &iv) && (f.type == 'I' || iv >= 0);
            v = static_cast<double>(iv);
          } else {
            ok = parse_typed(s, field_scalar(f), &v);
          }
          if (!ok)
            fail(src, where,
                 "field " + f.name + (f.count > 1 ? "[" + std::to_string(k) + "]" : "") +
                     ": bad value " + quote(s));
          cols[f.column + k].push_back(v);
        }
      }
      ++got;
    }
    if (got != n)
      fail(src, "line " + std::to_string(lines.line_number()),
           "found " + std::to_string(got) + " points, " + std::to_string(n) + " declared");
  }

  void read_binary(std::string_view body) {
    if (h.record != 0 && n > body.size() / h.record)
      fail(src, "byte " + std::to_string(h.body),
           "truncated: " + std::to_string(n) + " points of " + std::to_string(h.record) +
               " bytes need " + std::to_string(n * h.record) + " bytes, " +
               std::to_string(body.size()) + " present");
    decode(reinterpret_cast<const unsigned char*>(body.data()), false);
  }

  void read_compressed(std::string_view body) {
    if (body.size() < 8)
      fail(src, "byte " + std::to_string(h.body),
           "truncated: binary_compressed needs 8 size bytes");
    const auto* b = reinterpret_cast<const unsigned char*>(body.data());
    const std::size_t csize = load_u32(b), usize = load_u32(b + 4);
    const std::size_t need = n * h.record;
    if (csize > body.size() - 8)
      fail(src, "byte " + std::to_string(h.body),
           "truncated: compressed size " + std::to_string(csize) + ", " +
               std::to_string(body.size() - 8) + " bytes present");
    if (usize != need)
      fail(src, "byte " + std::to_string(h.body + 4),
           "uncompressed size " + std::to_string(usize) + " differs from " + std::to_string(n) +
               " points x " + std::to_string(h.record) + " bytes");
    // One LZF byte expands to at most 88 (a 3-byte reference copies at most 264 bytes).
    if (usize / 88 > csize)
      fail(src, "byte " + std::to_string(h.body),
           "uncompressed size " + std::to_string(usize) + " is impossible for " +
               std::to_string(csize) + " LZF bytes");
    const std::string raw = lzf_decompress(body.substr(8, csize), usize, src, h.body + 8);
    decode(reinterpret_cast<const unsigned char*>(raw.data()), true);
  }

  // Assembles the cloud, dropping points with a non-finite position.
  PointCloud assemble(ReadStats* stats) {
    std::array<int, kSlots> slot;
    slot.fill(-1);
    std::vector<bool> used(h.columns);
    for (const auto& f : h.fields) {
      const Slot s = slot_for(f.name, f.type, f.size, f.count);
      if (s < kSlots && slot[s] < 0) slot[s] = static_cast<int>(f.column);
    }
    if (slot[kX] < 0 || slot[kY] < 0 || slot[kZ] < 0)
      fail(src, "", "the PCD file has no x, y and z fields");
    const auto group = [&](Slot a, Slot b, Slot c) {
      if (slot[a] >= 0 && slot[b] >= 0 && slot[c] >= 0) return true;
      slot[a] = slot[b] = slot[c] = -1;
      return false;
    };
    group(kX, kY, kZ);
    const bool normals = group(kNx, kNy, kNz), viewpoints = group(kVx, kVy, kVz);
    for (int s : slot)
      if (s >= 0) used[s] = true;
    std::vector<std::size_t> keep;
    keep.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isfinite(cols[slot[kX]][i]) && std::isfinite(cols[slot[kY]][i]) &&
          std::isfinite(cols[slot[kZ]][i]))
        keep.push_back(i);
    }
    stats->nan_points_dropped = n - keep.size();
    PointCloud cloud;
    const auto vec3 = [&](int a, int b, int c) {
      std::vector<Vec3> v(keep.size());
      for (std::size_t j = 0; j < keep.size(); ++j)
        v[j] = Vec3(cols[a][keep[j]], cols[b][keep[j]], cols[c][keep[j]]);
      return v;
    };
    cloud.points = vec3(slot[kX], slot[kY], slot[kZ]);
    if (normals) cloud.normals = vec3(slot[kNx], slot[kNy], slot[kNz]);
    if (viewpoints) cloud.viewpoints = vec3(slot[kVx], slot[kVy], slot[kVz]);
    const auto pick = [&](std::size_t c) {
      std::vector<double> v(keep.size());
      for (std::size_t j = 0; j < keep.size(); ++j) v[j] = cols[c][keep[j]];
      return v;
    };
    if (slot[kT] >= 0) cloud.times = pick(slot[kT]);
    if (slot[kRgb] >= 0) {
      cloud.colors.resize(keep.size());
      for (std::size_t j = 0; j < keep.size(); ++j) {
        const auto bits = static_cast<std::uint32_t>(cols[slot[kRgb]][keep[j]]);
        cloud.colors[j] = {static_cast<std::uint8_t>(bits >> 16),
                           static_cast<std::uint8_t>(bits >> 8), static_cast<std::uint8_t>(bits)};
      }
    }
    for (const auto& f : h.fields) {
      const Slot s = slot_for(f.name, f.type, f.size, f.count);
      if (s == kPad) continue;
      for (std::size_t k = 0; k < f.count; ++k) {
        const std::size_t c = f.column + k;
        if (used[c]) continue;
        std::string name = f.count > 1 ? f.name + "_" + std::to_string(k) : f.name;
        if (s == kRgb) {
          // A second rgb/rgba field: keep its packed bits.
          cloud.extra.push_back({std::move(name), "uint", pick(c)});
          continue;
        }
        cloud.extra.push_back({std::move(name), scalar_name(field_scalar(f)), pick(c)});
      }
    }
    return cloud;
  }
};

}  // namespace

PointCloud parse_pcd(std::string_view bytes, std::string_view src, ReadStats* stats) {
  const Header h = parse_header(bytes, src);
  stats->encoding = h.data;
  stats->declared_points = h.points;
  PcdBody body(h, src);
  const std::string_view data = bytes.substr(h.body);
  if (h.data == "ascii") {
    body.read_ascii(data);
  } else if (h.data == "binary") {
    body.read_binary(data);
  } else {
    body.read_compressed(data);
  }
  return body.assemble(stats);
}

std::string encode_pcd_binary(const PointCloud& cloud, std::string_view dest) {
  check_cloud_for_write(cloud, dest);
  struct Out {
    std::string name;
    ScalarType type;
    char pcd_type;
  };
  std::vector<Out> fields;
  const auto add3 = [&](bool present, const char* a, const char* b, const char* c) {
    if (!present) return;
    for (const char* n : {a, b, c}) fields.push_back({n, ScalarType::kDouble, 'F'});
  };
  add3(true, "x", "y", "z");
  add3(cloud.has_normals(), "normal_x", "normal_y", "normal_z");
  if (cloud.has_colors()) fields.push_back({"rgba", ScalarType::kUint, 'U'});
  add3(cloud.has_viewpoints(), "vp_x", "vp_y", "vp_z");
  if (cloud.has_times()) fields.push_back({"t", ScalarType::kDouble, 'F'});
  const std::size_t fixed = fields.size();
  for (const auto& e : cloud.extra) {
    ScalarType t;
    parse_scalar_type(e.type, &t);  // checked by check_cloud_for_write
    const char pt = t == ScalarType::kFloat || t == ScalarType::kDouble ? 'F'
                    : (t == ScalarType::kChar || t == ScalarType::kShort || t == ScalarType::kInt)
                        ? 'I'
                        : 'U';
    const Slot s = slot_for(e.name, pt, scalar_size(t), 1);
    if (s != kExtra)
      fail(dest, "",
           "cannot write: extra property " + quote(e.name) + " of type " + e.type +
               " would be read back as a standard PCD field");
    for (std::size_t i = 0; i < fixed; ++i)
      if (fields[i].name == e.name)
        fail(dest, "", "cannot write: extra property " + quote(e.name) + " clashes with a field");
    fields.push_back({e.name, t, pt});
  }
  std::string out =
      "# .PCD v0.7 - Point Cloud Data file format (written by chronoscan)\nVERSION 0.7\nFIELDS";
  for (const auto& f : fields) out += " " + f.name;
  out += "\nSIZE";
  for (const auto& f : fields) out += " " + std::to_string(scalar_size(f.type));
  out += "\nTYPE";
  for (const auto& f : fields) out += std::string(" ") + f.pcd_type;
  out += "\nCOUNT";
  for (std::size_t i = 0; i < fields.size(); ++i) out += " 1";
  out += "\nWIDTH " + std::to_string(cloud.size()) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(cloud.size()) +
         "\nDATA binary\n";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) store_scalar(&out, cloud.points[i][k], ScalarType::kDouble, false);
    if (cloud.has_normals())
      for (int k = 0; k < 3; ++k)
        store_scalar(&out, cloud.normals[i][k], ScalarType::kDouble, false);
    if (cloud.has_colors()) {
      const auto& c = cloud.colors[i];
      const std::uint32_t bits =
          0xff000000u | std::uint32_t{c[0]} << 16 | std::uint32_t{c[1]} << 8 | c[2];
      store_scalar(&out, bits, ScalarType::kUint, false);
    }
    if (cloud.has_viewpoints())
      for (int k = 0; k < 3; ++k)
        store_scalar(&out, cloud.viewpoints[i][k], ScalarType::kDouble, false);
    if (cloud.has_times()) store_scalar(&out, cloud.times[i], ScalarType::kDouble, false);
    for (std::size_t e = 0; e < cloud.extra.size(); ++e)
      store_scalar(&out, cloud.extra[e].values[i], fields[fixed + e].type, false);
  }
  return out;
}

}  // namespace chronoscan::cloud::io_detail
