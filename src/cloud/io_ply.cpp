// PLY reader and writer, from the PLY format description (Greg Turk, "The PLY Polygon File
// Format", 1994; the same text ships with the original ply library as ply.txt):
//
//   ply
//   format ascii|binary_little_endian|binary_big_endian 1.0
//   comment ... / obj_info ...
//   element <name> <count>
//   property <type> <name>
//   property list <count type> <item type> <name>
//   end_header
//
// followed by the elements in header order, each record holding its properties in order.
// ASCII bodies are whitespace-separated numbers (records usually one per line, but only the
// token order matters); binary bodies are packed values without padding.
#include <algorithm>
#include <cmath>
#include <limits>

#include "io_internal.hpp"

namespace chronoscan::cloud::io_detail {
namespace {

enum class Format { kAscii, kLittle, kBig };

struct Property {
  std::string name;
  ScalarType type = ScalarType::kDouble;
  bool list = false;
  ScalarType count_type = ScalarType::kUchar;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
  std::size_t line = 0;
};

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  std::size_t body = 0;       ///< byte offset of the first body byte
  std::size_t body_line = 0;  ///< line number of the first body line
};

constexpr std::uint64_t kMaxCount = std::numeric_limits<std::uint32_t>::max();

Header parse_header(std::string_view bytes, std::string_view src) {
  Header h;
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  const auto where = [&] { return "line " + std::to_string(lines.line_number()); };
  if (!lines.next(&line) || (split_ws(line, &tok), tok.size() != 1 || tok[0] != "ply"))
    fail(src, "line 1", "not a PLY file (the first line is not 'ply')");
  bool have_format = false;
  while (true) {
    if (!lines.next(&line))
      fail(src, where(),
           "the PLY header has no end_header line (" + std::to_string(lines.line_number()) +
               " lines read)");
    split_ws(line, &tok);
    if (tok.empty()) continue;
    const std::string_view kw = tok[0];
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") {
      if (tok.size() != 1) fail(src, where(), "unexpected text after end_header");
      break;
    }
    if (kw == "format") {
      if (have_format) fail(src, where(), "a second format line");
      if (tok.size() != 3) fail(src, where(), "format line needs an encoding and a version");
      if (tok[1] == "ascii") {
        h.format = Format::kAscii;
      } else if (tok[1] == "binary_little_endian") {
        h.format = Format::kLittle;
      } else if (tok[1] == "binary_big_endian") {
        h.format = Format::kBig;
      } else {
        fail(src, where(), "unknown PLY encoding " + quote(tok[1]));
      }
      if (tok[2] != "1.0" && tok[2] != "1")
        fail(src, where(), "unsupported PLY version " + quote(tok[2]));
      have_format = true;
      continue;
    }
    if (kw == "element") {
      if (tok.size() != 3) fail(src, where(), "element line needs a name and a count");
      std::int64_t n;
      if (!parse_int64(tok[2], &n) || n < 0)
        fail(src, where(), "bad element count " + quote(tok[2]));
      if (static_cast<std::uint64_t>(n) > kMaxCount)
        fail(src, where(),
             "element " + std::string(tok[1]) + " declares " + std::string(tok[2]) +
                 " records (limit " + std::to_string(kMaxCount) + ")");
      for (const auto& e : h.elements)
        if (e.name == tok[1]) fail(src, where(), "element " + quote(tok[1]) + " appears twice");
      h.elements.push_back(
          {std::string(tok[1]), static_cast<std::uint64_t>(n), {}, lines.line_number()});
      continue;
    }
    if (kw == "property") {
      if (h.elements.empty()) fail(src, where(), "property before any element");
      Property p;
      std::string_view name;
      if (tok.size() >= 2 && tok[1] == "list") {
        if (tok.size() != 5)
          fail(src, where(), "list property needs count type, item type and name");
        if (!parse_scalar_type(tok[2], &p.count_type) || !is_integer(p.count_type))
          fail(src, where(), "bad list count type " + quote(tok[2]));
        if (!parse_scalar_type(tok[3], &p.type))
          fail(src, where(), "bad list item type " + quote(tok[3]));
        p.list = true;
        name = tok[4];
      } else {
        if (tok.size() != 3) fail(src, where(), "property line needs a type and a name");
        if (!parse_scalar_type(tok[1], &p.type))
          fail(src, where(), "unknown property type " + quote(tok[1]));
        name = tok[2];
      }
      p.name = std::string(name);
      auto& el = h.elements.back();
      for (const auto& q : el.props)
        if (q.name == p.name)
          fail(src, where(), "property " + quote(name) + " appears twice in element " + el.name);
      el.props.push_back(p);
      continue;
    }
    fail(src, where(), "unknown PLY header keyword " + quote(kw));
  }
  if (!have_format) fail(src, where(), "the PLY header has no format line");
  h.body = lines.offset();
  h.body_line = lines.line_number() + 1;
  return h;
}

/// Reads the body value by value, tracking where it is for messages.
class Body {
 public:
  Body(std::string_view bytes, const Header& h, std::string_view src)
      : data_(bytes), pos_(h.body), line_(h.body_line), format_(h.format), src_(src) {}

  bool ascii() const { return format_ == Format::kAscii; }
  std::size_t remaining() const { return data_.size() - pos_; }

  // Context for messages.
  void at(const Element* el, std::uint64_t record, const Property* prop) {
    el_ = el;
    record_ = record;
    prop_ = prop;
  }

  [[noreturn]] void error(const std::string& what) const {
    std::string where = ascii() ? "line " + std::to_string(line_) : "byte " + std::to_string(pos_);
    if (el_) {
      where += ", element " + el_->name + " " + std::to_string(record_);
      if (prop_) where += " property " + prop_->name;
    }
    fail(src_, where, what);
  }

  double scalar(ScalarType t) {
    if (ascii()) {
      const std::string_view s = token();
      double v;
      if (!parse_typed(s, t, &v))
        error("bad " + std::string(scalar_name(t)) + " value " + quote(s));
      return v;
    }
    const std::size_t n = scalar_size(t);
    if (remaining() < n)
      error("truncated: " + std::to_string(n) + " bytes needed, " + std::to_string(remaining()) +
            " left");
    const double v = load_scalar(reinterpret_cast<const unsigned char*>(data_.data() + pos_), t,
                                 format_ == Format::kBig);
    pos_ += n;
    return v;
  }

  /// A list length, checked against the data left.
  std::uint64_t list_count(const Property& p) {
    const double c = scalar(p.count_type);
    if (c < 0) error("negative list length " + std::to_string(static_cast<long long>(c)));
    const auto n = static_cast<std::uint64_t>(c);
    const std::size_t item = ascii() ? 1 : scalar_size(p.type);
    if (n > remaining() / item)
      error("list length " + std::to_string(n) + " exceeds the " + std::to_string(remaining()) +
            " bytes left");
    return n;
  }

  void skip_bytes(std::size_t n) { pos_ += n; }

  /// Throws unless only whitespace (or, for binary bodies, nothing) is left.
  void expect_end() {
    el_ = nullptr;
    if (ascii()) {
      skip_space();
      if (pos_ < data_.size()) error("unexpected data after the last element");
      return;
    }
    for (std::size_t i = pos_; i < data_.size(); ++i) {
      const char c = data_[i];
      if (c != '\n' && c != '\r' && c != ' ' && c != '\0' && c != '\t') {
        pos_ = i;
        error("unexpected data after the last element (" + std::to_string(data_.size() - i) +
              " bytes)");
      }
    }
  }

 private:
  void skip_space() {
    while (pos_ < data_.size()) {
      const char c = data_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (c != ' ' && c != '\t' && c != '\r' && c != '\v' && c != '\f') {
        break;
      }
      ++pos_;
    }
  }
  std::string_view token() {
    skip_space();
    if (pos_ >= data_.size()) error("unexpected end of data");
    const std::size_t start = pos_;
    while (pos_ < data_.size()) {
      const char c = data_[pos_];
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f') break;
      ++pos_;
    }
    return data_.substr(start, pos_ - start);
  }

  std::string_view data_;
  std::size_t pos_;
  std::size_t line_;
  Format format_;
  std::string_view src_;
  const Element* el_ = nullptr;
  std::uint64_t record_ = 0;
  const Property* prop_ = nullptr;
};

/// Fails unless `el` can fit in what is left of the body: every record needs at least one
/// byte (ascii: one token) per property, binary records their fixed part.
void check_fits(Body& body, const Element& el) {
  std::size_t min_record = 0;
  for (const auto& p : el.props)
    min_record += body.ascii() ? 1 : (p.list ? scalar_size(p.count_type) : scalar_size(p.type));
  if (min_record == 0) return;
  if (el.count > body.remaining() / min_record) {
    body.at(&el, 0, nullptr);
    body.error("element " + el.name + " declares " + std::to_string(el.count) +
               " records of at least " + std::to_string(min_record) +
               (body.ascii() ? " values" : " bytes") + " but only " +
               std::to_string(body.remaining()) + " bytes follow the header");
  }
}

void skip_element(Body& body, const Element& el) {
  check_fits(body, el);
  if (el.props.empty()) return;
  const bool fixed =
      std::none_of(el.props.begin(), el.props.end(), [](const Property& p) { return p.list; });
  if (fixed && !body.ascii()) {
    std::size_t size = 0;
    for (const auto& p : el.props) size += scalar_size(p.type);
    body.skip_bytes(el.count * size);  // checked by check_fits
    return;
  }
  for (std::uint64_t r = 0; r < el.count; ++r) {
    for (const auto& p : el.props) {
      body.at(&el, r, &p);
      if (!p.list) {
        body.scalar(p.type);
        continue;
      }
      const std::uint64_t n = body.list_count(p);
      for (std::uint64_t k = 0; k < n; ++k) body.scalar(p.type);
    }
  }
}

/// The vertex element as one column of doubles per scalar property (lists are skipped).
std::vector<std::vector<double>> read_columns(Body& body, const Element& el) {
  check_fits(body, el);
  std::vector<std::vector<double>> cols(el.props.size());
  for (std::size_t i = 0; i < el.props.size(); ++i)
    if (!el.props[i].list) cols[i].resize(el.count);
  for (std::uint64_t r = 0; r < el.count; ++r) {
    for (std::size_t i = 0; i < el.props.size(); ++i) {
      const auto& p = el.props[i];
      body.at(&el, r, &p);
      if (!p.list) {
        cols[i][r] = body.scalar(p.type);
        continue;
      }
      const std::uint64_t n = body.list_count(p);
      for (std::uint64_t k = 0; k < n; ++k) body.scalar(p.type);
    }
  }
  return cols;
}

enum Slot { kX, kY, kZ, kNx, kNy, kNz, kRed, kGreen, kBlue, kVx, kVy, kVz, kT, kSlots, kExtra };

/// Where the reader puts a scalar vertex property (kExtra: into PointCloud::extra).
Slot slot_for(std::string_view name, ScalarType t) {
  static const std::pair<const char*, Slot> any_type[] = {{"x", kX},   {"y", kY},   {"z", kZ},
                                                          {"nx", kNx}, {"ny", kNy}, {"nz", kNz},
                                                          {"vx", kVx}, {"vy", kVy}, {"vz", kVz}};
  for (const auto& [n, s] : any_type)
    if (name == n) return s;
  if (t == ScalarType::kUchar) {
    if (name == "red" || name == "r" || name == "diffuse_red") return kRed;
    if (name == "green" || name == "g" || name == "diffuse_green") return kGreen;
    if (name == "blue" || name == "b" || name == "diffuse_blue") return kBlue;
  }
  if (name == "t" && !is_integer(t)) return kT;
  return kExtra;
}

struct VertexMap {
  std::array<int, kSlots> col;  ///< column of each slot, or -1
  bool normals = false, colors = false, viewpoints = false, times = false;
};

VertexMap map_vertex(const Element& el, std::string_view src) {
  VertexMap m;
  m.col.fill(-1);
  for (std::size_t i = 0; i < el.props.size(); ++i) {
    const auto& p = el.props[i];
    if (p.list) continue;
    const Slot s = slot_for(p.name, p.type);
    if (s != kExtra && m.col[s] < 0) m.col[s] = static_cast<int>(i);
  }
  if (m.col[kX] < 0 || m.col[kY] < 0 || m.col[kZ] < 0)
    fail(src, "line " + std::to_string(el.line), "element vertex has no scalar x, y and z");
  const auto all = [&](Slot a, Slot b, Slot c) {
    return m.col[a] >= 0 && m.col[b] >= 0 && m.col[c] >= 0;
  };
  m.normals = all(kNx, kNy, kNz);
  m.colors = all(kRed, kGreen, kBlue);
  m.viewpoints = all(kVx, kVy, kVz);
  m.times = m.col[kT] >= 0;
  // Members of an incomplete group are carried as extra properties.
  if (!m.normals) m.col[kNx] = m.col[kNy] = m.col[kNz] = -1;
  if (!m.colors) m.col[kRed] = m.col[kGreen] = m.col[kBlue] = -1;
  if (!m.viewpoints) m.col[kVx] = m.col[kVy] = m.col[kVz] = -1;
  return m;
}

std::vector<Vec3> gather3(const std::vector<std::vector<double>>& cols, int a, int b, int c) {
  const std::size_t n = cols[a].size();
  std::vector<Vec3> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = Vec3(cols[a][i], cols[b][i], cols[c][i]);
  return out;
}

void check_finite(const std::vector<Vec3>& pts, std::string_view src) {
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!pts[i].allFinite())
      fail(src, "element vertex " + std::to_string(i), "position is not finite");
}

const char* format_name(Format f) {
  return f == Format::kAscii    ? "ascii"
         : f == Format::kLittle ? "binary_little_endian"
                                : "binary_big_endian";
}

}  // namespace

PointCloud parse_ply_cloud(std::string_view bytes, std::string_view src, ReadStats* stats) {
  const Header h = parse_header(bytes, src);
  stats->encoding = format_name(h.format);
  Body body(bytes, h, src);
  PointCloud cloud;
  bool have_vertex = false;
  for (const auto& el : h.elements) {
    if (el.name != "vertex") {
      skip_element(body, el);
      continue;
    }
    have_vertex = true;
    const VertexMap m = map_vertex(el, src);
    auto cols = read_columns(body, el);
    stats->declared_points = el.count;
    cloud.points = gather3(cols, m.col[kX], m.col[kY], m.col[kZ]);
    check_finite(cloud.points, src);
    if (m.normals) cloud.normals = gather3(cols, m.col[kNx], m.col[kNy], m.col[kNz]);
    if (m.viewpoints) cloud.viewpoints = gather3(cols, m.col[kVx], m.col[kVy], m.col[kVz]);
    if (m.times) cloud.times = cols[m.col[kT]];
    if (m.colors) {
      cloud.colors.resize(el.count);
      for (std::size_t i = 0; i < el.count; ++i)
        cloud.colors[i] = {static_cast<std::uint8_t>(cols[m.col[kRed]][i]),
                           static_cast<std::uint8_t>(cols[m.col[kGreen]][i]),
                           static_cast<std::uint8_t>(cols[m.col[kBlue]][i])};
    }
    for (std::size_t i = 0; i < el.props.size(); ++i) {
      const auto& p = el.props[i];
      if (p.list || std::find(m.col.begin(), m.col.end(), static_cast<int>(i)) != m.col.end())
        continue;
      cloud.extra.push_back({p.name, scalar_name(p.type), std::move(cols[i])});
    }
  }
  if (!have_vertex) fail(src, "", "the PLY file has no vertex element");
  body.expect_end();
  return cloud;
}

TriangleMesh parse_ply_mesh(std::string_view bytes, std::string_view src, ReadStats* stats) {
  const Header h = parse_header(bytes, src);
  stats->encoding = format_name(h.format);
  Body body(bytes, h, src);
  TriangleMesh mesh;
  bool have_vertex = false, have_face = false;
  std::vector<std::uint32_t> poly;
  std::vector<std::uint32_t> flat;    // all polygon indices
  std::vector<std::uint64_t> starts;  // start of each polygon in flat
  for (const auto& el : h.elements) {
    if (el.name == "vertex") {
      have_vertex = true;
      const VertexMap m = map_vertex(el, src);
      const auto cols = read_columns(body, el);
      stats->declared_points = el.count;
      mesh.vertices = gather3(cols, m.col[kX], m.col[kY], m.col[kZ]);
      check_finite(mesh.vertices, src);
      if (m.normals) mesh.vertex_normals = gather3(cols, m.col[kNx], m.col[kNy], m.col[kNz]);
      continue;
    }
    if (el.name != "face") {
      skip_element(body, el);
      continue;
    }
    have_face = true;
    int index_prop = -1;
    for (std::size_t i = 0; i < el.props.size(); ++i)
      if (el.props[i].list &&
          (el.props[i].name == "vertex_indices" || el.props[i].name == "vertex_index"))
        index_prop = static_cast<int>(i);
    if (index_prop < 0)
      fail(src, "line " + std::to_string(el.line), "element face has no vertex_indices list");
    if (!is_integer(el.props[index_prop].type))
      fail(src, "line " + std::to_string(el.line), "face vertex indices must have an integer type");
    check_fits(body, el);
    starts.reserve(el.count + 1);
    for (std::uint64_t r = 0; r < el.count; ++r) {
      for (std::size_t i = 0; i < el.props.size(); ++i) {
        const auto& p = el.props[i];
        body.at(&el, r, &p);
        if (!p.list) {
          body.scalar(p.type);
          continue;
        }
        const std::uint64_t n = body.list_count(p);
        if (static_cast<int>(i) != index_prop) {
          for (std::uint64_t k = 0; k < n; ++k) body.scalar(p.type);
          continue;
        }
        if (n < 3) body.error("a face needs at least 3 vertices, has " + std::to_string(n));
        starts.push_back(flat.size());
        for (std::uint64_t k = 0; k < n; ++k) {
          const double v = body.scalar(p.type);
          if (v < 0 || v > static_cast<double>(kMaxCount))
            body.error("vertex index " + std::to_string(static_cast<long long>(v)) +
                       " out of range");
          flat.push_back(static_cast<std::uint32_t>(v));
        }
      }
    }
  }
  if (!have_vertex) fail(src, "", "the PLY file has no vertex element");
  if (!have_face) fail(src, "", "the PLY file has no face element (not a mesh)");
  body.expect_end();
  starts.push_back(flat.size());
  const std::size_t nv = mesh.vertices.size();
  mesh.triangles.reserve(flat.size());
  for (std::size_t f = 0; f + 1 < starts.size(); ++f) {
    poly.assign(flat.begin() + starts[f], flat.begin() + starts[f + 1]);
    for (auto v : poly)
      if (v >= nv)
        fail(src, "element face " + std::to_string(f),
             "vertex index " + std::to_string(v) + " out of range (" + std::to_string(nv) +
                 " vertices)");
    add_fan(poly, &mesh.triangles, &stats->degenerate_faces_dropped);
  }
  return mesh;
}

namespace {

struct Column {
  std::string name;
  ScalarType type;
  const std::vector<double>* values;  // or null: taken from get()
  int vec_index = -1;                 // component of a Vec3 attribute
  const std::vector<Vec3>* vec = nullptr;
  int color_index = -1;
};

void begin_header(std::string* out, PlyEncoding enc) {
  *out += "ply\nformat ";
  *out += enc == PlyEncoding::kAscii                ? "ascii"
          : enc == PlyEncoding::kBinaryLittleEndian ? "binary_little_endian"
                                                    : "binary_big_endian";
  *out += " 1.0\ncomment written by chronoscan\n";
}

void put(std::string* out, double v, ScalarType t, PlyEncoding enc, bool first) {
  if (enc == PlyEncoding::kAscii) {
    if (!first) *out += ' ';
    append_number(out, v, t);
  } else {
    store_scalar(out, v, t, enc == PlyEncoding::kBinaryBigEndian);
  }
}

}  // namespace

std::string encode_ply_cloud(const PointCloud& cloud, PlyEncoding enc, std::string_view dest) {
  check_cloud_for_write(cloud, dest);
  std::vector<Column> cols;
  const auto add_vec = [&](const std::vector<Vec3>& v, const char* a, const char* b,
                           const char* c) {
    if (v.empty()) return;
    int k = 0;
    for (const char* n : {a, b, c}) cols.push_back({n, ScalarType::kDouble, nullptr, k++, &v, -1});
  };
  add_vec(cloud.points, "x", "y", "z");
  add_vec(cloud.normals, "nx", "ny", "nz");
  if (cloud.has_colors()) {
    int k = 0;
    for (const char* n : {"red", "green", "blue"})
      cols.push_back({n, ScalarType::kUchar, nullptr, -1, nullptr, k++});
  }
  add_vec(cloud.viewpoints, "vx", "vy", "vz");
  if (cloud.has_times()) cols.push_back({"t", ScalarType::kDouble, &cloud.times, -1, nullptr, -1});
  const std::size_t fixed = cols.size();
  for (const auto& e : cloud.extra) {
    ScalarType t;
    parse_scalar_type(e.type, &t);  // checked by check_cloud_for_write
    if (slot_for(e.name, t) != kExtra)
      fail(dest, "",
           "cannot write: extra property " + quote(e.name) + " of type " + e.type +
               " would be read back as a standard attribute");
    for (std::size_t i = 0; i < fixed; ++i)
      if (cols[i].name == e.name)
        fail(dest, "",
             "cannot write: extra property " + quote(e.name) + " clashes with an attribute");
    cols.push_back({e.name, t, &e.values, -1, nullptr, -1});
  }

  std::string out;
  begin_header(&out, enc);
  out += "element vertex " + std::to_string(cloud.size()) + "\n";
  for (const auto& c : cols)
    out += "property " + std::string(scalar_name(c.type)) + " " + c.name + "\n";
  out += "end_header\n";
  std::size_t record = 0;
  for (const auto& c : cols) record += scalar_size(c.type);
  out.reserve(out.size() + cloud.size() * (enc == PlyEncoding::kAscii ? 3 * record : record));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    bool first = true;
    for (const auto& c : cols) {
      double v;
      if (c.vec) {
        v = (*c.vec)[i][c.vec_index];
      } else if (c.color_index >= 0) {
        v = cloud.colors[i][c.color_index];
      } else {
        v = (*c.values)[i];
      }
      put(&out, v, c.type, enc, first);
      first = false;
    }
    if (enc == PlyEncoding::kAscii) out += '\n';
  }
  return out;
}

std::string encode_ply_mesh(const TriangleMesh& mesh, PlyEncoding enc, std::string_view dest) {
  const std::size_t nv = mesh.vertices.size();
  if (!mesh.vertex_normals.empty() && mesh.vertex_normals.size() != nv)
    fail(dest, "",
         "cannot write: vertex_normals has " + std::to_string(mesh.vertex_normals.size()) +
             " entries for " + std::to_string(nv) + " vertices");
  if (nv > kMaxCount) fail(dest, "", "cannot write: too many vertices");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (auto v : mesh.triangles[t])
      if (v >= nv)
        fail(dest, "",
             "cannot write: triangle " + std::to_string(t) + " refers to vertex " +
                 std::to_string(v) + " of " + std::to_string(nv));
  const ScalarType index_type =
      nv > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()) ? ScalarType::kUint
                                                                              : ScalarType::kInt;
  std::string out;
  begin_header(&out, enc);
  out += "element vertex " + std::to_string(nv) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  if (!mesh.vertex_normals.empty())
    out += "property double nx\nproperty double ny\nproperty double nz\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\n";
  out += "property list uchar " + std::string(scalar_name(index_type)) + " vertex_indices\n";
  out += "end_header\n";
  for (std::size_t i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) put(&out, mesh.vertices[i][k], ScalarType::kDouble, enc, k == 0);
    if (!mesh.vertex_normals.empty())
      for (int k = 0; k < 3; ++k)
        put(&out, mesh.vertex_normals[i][k], ScalarType::kDouble, enc, false);
    if (enc == PlyEncoding::kAscii) out += '\n';
  }
  for (const auto& t : mesh.triangles) {
    put(&out, 3, ScalarType::kUchar, enc, true);
    for (auto v : t) put(&out, v, index_type, enc, false);
    if (enc == PlyEncoding::kAscii) out += '\n';
  }
  return out;
}

}  // namespace chronoscan::cloud::io_detail
