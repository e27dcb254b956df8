// Text point and mesh formats.
//
// XYZ: one point per line, "x y z" or "x y z nx ny nz" (the first point line decides which;
// every line must then have the same count). PWN (CGAL's "points with normals"): "x y z nx
// ny nz" per line. Either may start with a line holding just the number of points (CGAL
// writes one in some versions), which must then match. Blank lines and lines starting with
// '#' are skipped.
//
// OFF (Geomview's Object File Format, as CGAL and Princeton's shape benchmark use it):
//   [C][N]OFF            keyword (C: a colour after each vertex, N: a normal after it)
//   nv nf ne             counts (may follow the keyword on the same line; ne is ignored)
//   x y z [nx ny nz] [r g b [a]]      nv vertex lines
//   n i0 ... i(n-1) [colour]          nf face lines (polygons, 0-based indices)
// '#' starts a comment that runs to the end of the line.
#include <algorithm>
#include <cmath>

#include "io_internal.hpp"

namespace chronoscan::cloud::io_detail {
namespace {

std::string line_at(std::size_t n) { return "line " + std::to_string(n); }

double finite_number(std::string_view s, std::string_view src, std::size_t line, const char* what) {
  double v;
  if (!parse_double(s, &v)) fail(src, line_at(line), std::string("bad ") + what + " " + quote(s));
  if (!std::isfinite(v))
    fail(src, line_at(line), std::string(what) + " is not finite: " + quote(s));
  return v;
}

}  // namespace

PointCloud parse_xyz(std::string_view bytes, std::string_view src, bool pwn, ReadStats* stats) {
  stats->encoding = "text";
  PointCloud cloud;
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  bool first = true;
  bool have_count = false;
  std::int64_t declared = 0;
  std::size_t columns = pwn ? 6 : 0;
  const std::size_t cap = bytes.size() / 6 + 1;  // a point line has at least 6 bytes
  while (lines.next(&line)) {
    split_ws(line, &tok, 6);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::size_t ln = lines.line_number();
    if (first) {
      first = false;
      if (tok.size() == 1) {
        if (!parse_int64(tok[0], &declared) || declared < 0)
          fail(src, line_at(ln), "bad point count " + quote(tok[0]));
        have_count = true;
        stats->declared_points = static_cast<std::size_t>(declared);
        continue;
      }
    }
    if (columns == 0) {
      if (tok.size() != 3 && tok.size() != 6)
        fail(src, line_at(ln),
             "expected 3 (x y z) or 6 (x y z nx ny nz) values, found " +
                 (tok.size() > 6 ? std::string("more") : std::to_string(tok.size())));
      columns = tok.size();
      const std::size_t reserve = have_count ? std::min<std::size_t>(cap, declared) : cap / 4;
      cloud.points.reserve(reserve);
      if (columns == 6) cloud.normals.reserve(reserve);
    }
    if (tok.size() != columns)
      fail(src, line_at(ln),
           "expected " + std::to_string(columns) + " values, found " +
               (tok.size() > 6 ? std::string("more") : std::to_string(tok.size())));
    cloud.points.emplace_back(finite_number(tok[0], src, ln, "x"),
                              finite_number(tok[1], src, ln, "y"),
                              finite_number(tok[2], src, ln, "z"));
    if (columns == 6)
      cloud.normals.emplace_back(finite_number(tok[3], src, ln, "nx"),
                                 finite_number(tok[4], src, ln, "ny"),
                                 finite_number(tok[5], src, ln, "nz"));
  }
  if (have_count && static_cast<std::size_t>(declared) != cloud.size())
    fail(src, line_at(lines.line_number()),
         "the count line declares " + std::to_string(declared) + " points, " +
             std::to_string(cloud.size()) + " found");
  if (!have_count) stats->declared_points = cloud.size();
  return cloud;
}

std::string encode_xyz(const PointCloud& cloud, bool pwn, std::string_view dest) {
  check_cloud_for_write(cloud, dest);
  if (pwn && !cloud.has_normals()) fail(dest, "", "cannot write PWN: the cloud has no normals");
  std::string out;
  out.reserve(cloud.size() * (cloud.has_normals() ? 120 : 60));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (k) out += ' ';
      append_number(&out, cloud.points[i][k]);
    }
    if (cloud.has_normals())
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        append_number(&out, cloud.normals[i][k]);
      }
    out += '\n';
  }
  return out;
}

namespace {

/// OFF as lines of tokens with comments removed.
class OffLines {
 public:
  OffLines(std::string_view bytes, std::string_view src) : lines_(bytes), src_(src) {}
  /// The next non-empty line's tokens (at most max + 1); false at the end of the data.
  bool next(std::vector<std::string_view>* tok, std::size_t max = 64) {
    std::string_view line;
    while (lines_.next(&line)) {
      if (const auto h = line.find('#'); h != std::string_view::npos) line = line.substr(0, h);
      split_ws(line, tok, max);
      if (!tok->empty()) return true;
    }
    return false;
  }
  void need(std::vector<std::string_view>* tok, const std::string& what, std::size_t max = 64) {
    if (!next(tok, max)) fail(src_, where(), "unexpected end of file: " + what + " missing");
  }
  std::string where() const { return line_at(lines_.line_number()); }
  std::size_t line() const { return lines_.line_number(); }
  std::size_t remaining() const { return lines_.remaining(); }

 private:
  LineReader lines_;
  std::string_view src_;
};

struct OffData {
  std::vector<Vec3> vertices, normals;
  std::vector<Rgb> colors;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::size_t declared_faces = 0;
};

std::uint8_t color_component(std::string_view s, bool integer, std::string_view src,
                             std::size_t line) {
  double v;
  if (integer) {
    std::int64_t i;
    if (!parse_int64(s, &i) || i < 0 || i > 255)
      fail(src, line_at(line), "bad colour value " + quote(s));
    return static_cast<std::uint8_t>(i);
  }
  if (!parse_double(s, &v) || !(v >= 0.0 && v <= 1.0))
    fail(src, line_at(line), "bad colour value " + quote(s));
  return static_cast<std::uint8_t>(std::lround(v * 255.0));
}

OffData parse_off(std::string_view bytes, std::string_view src, bool faces, ReadStats* stats) {
  stats->encoding = "text";
  OffLines in(bytes, src);
  std::vector<std::string_view> tok;
  in.need(&tok, "the OFF keyword");
  const std::string_view kw = tok[0];
  if (kw.size() < 3 || kw.substr(kw.size() - 3) != "OFF")
    fail(src, in.where(), "not an OFF file (no OFF keyword): " + quote(kw));
  bool has_color = false, has_normal = false;
  for (char c : kw.substr(0, kw.size() - 3)) {
    if (c == 'C' && !has_color) {
      has_color = true;
    } else if (c == 'N' && !has_normal) {
      has_normal = true;
    } else {
      fail(src, in.where(),
           "unsupported OFF variant " + quote(kw) + " (OFF, COFF, NOFF, CNOFF only)");
    }
  }
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (counts.empty()) {
    in.need(&tok, "the vertex and face counts");
    counts = tok;
  }
  if (counts.size() < 2 || counts.size() > 3)
    fail(src, in.where(), "expected the counts 'vertices faces [edges]'");
  std::int64_t nv, nf;
  if (!parse_int64(counts[0], &nv) || nv < 0)
    fail(src, in.where(), "bad vertex count " + quote(counts[0]));
  if (!parse_int64(counts[1], &nf) || nf < 0)
    fail(src, in.where(), "bad face count " + quote(counts[1]));
  if (nv > 0xffffffffLL)
    fail(src, in.where(), "vertex count " + std::to_string(nv) + " exceeds the limit");
  stats->declared_points = static_cast<std::size_t>(nv);
  OffData d;
  d.declared_faces = static_cast<std::size_t>(nf);
  // Each vertex line needs at least 6 bytes ("0 0 0\n"): cap what a count can reserve.
  const std::size_t reserve = std::min<std::size_t>(nv, in.remaining() / 6 + 1);
  d.vertices.reserve(reserve);
  if (has_normal) d.normals.reserve(reserve);
  if (has_color) d.colors.reserve(reserve);
  const std::size_t need = 3 + (has_normal ? 3 : 0);
  for (std::int64_t i = 0; i < nv; ++i) {
    in.need(&tok, "vertex " + std::to_string(i) + " of " + std::to_string(nv));
    const std::size_t ln = in.line();
    if (tok.size() < need)
      fail(src, in.where(),
           "vertex " + std::to_string(i) + ": expected " + std::to_string(need) +
               " values, found " + std::to_string(tok.size()));
    d.vertices.emplace_back(finite_number(tok[0], src, ln, "x"),
                            finite_number(tok[1], src, ln, "y"),
                            finite_number(tok[2], src, ln, "z"));
    if (has_normal)
      d.normals.emplace_back(finite_number(tok[3], src, ln, "nx"),
                             finite_number(tok[4], src, ln, "ny"),
                             finite_number(tok[5], src, ln, "nz"));
    if (has_color) {
      const std::size_t nc = tok.size() - need;
      if (nc != 3 && nc != 4)
        fail(src, in.where(), "vertex " + std::to_string(i) + ": expected an r g b [a] colour");
      bool integer = true;
      for (std::size_t k = need; k < tok.size(); ++k)
        integer = integer && tok[k].find_first_of(".eE") == std::string_view::npos;
      d.colors.push_back({color_component(tok[need], integer, src, ln),
                          color_component(tok[need + 1], integer, src, ln),
                          color_component(tok[need + 2], integer, src, ln)});
    }
  }
  if (!faces) return d;
  std::vector<std::uint32_t> poly;
  std::size_t dropped = 0;
  d.triangles.reserve(std::min<std::size_t>(nf, in.remaining() / 8 + 1));
  for (std::int64_t f = 0; f < nf; ++f) {
    in.need(&tok, "face " + std::to_string(f) + " of " + std::to_string(nf), 1 << 20);
    std::int64_t n;
    if (!parse_int64(tok[0], &n))
      fail(src, in.where(), "face " + std::to_string(f) + ": bad vertex count " + quote(tok[0]));
    if (n < 3)
      fail(src, in.where(),
           "face " + std::to_string(f) + ": a face needs at least 3 vertices, has " +
               std::to_string(n));
    if (static_cast<std::size_t>(n) >= tok.size())
      fail(src, in.where(),
           "face " + std::to_string(f) + ": " + std::to_string(n) + " indices declared, " +
               std::to_string(tok.size() - 1) + " present");
    poly.clear();
    for (std::int64_t k = 1; k <= n; ++k) {
      std::int64_t v;
      if (!parse_int64(tok[k], &v))
        fail(src, in.where(), "face " + std::to_string(f) + ": bad index " + quote(tok[k]));
      if (v < 0 || v >= nv)
        fail(src, in.where(),
             "face " + std::to_string(f) + ": vertex index " + std::to_string(v) +
                 " out of range (" + std::to_string(nv) + " vertices)");
      poly.push_back(static_cast<std::uint32_t>(v));
    }
    add_fan(poly, &d.triangles, &dropped);
  }
  stats->degenerate_faces_dropped = dropped;
  return d;
}

}  // namespace

PointCloud parse_off_cloud(std::string_view bytes, std::string_view src, ReadStats* stats) {
  OffData d = parse_off(bytes, src, false, stats);
  PointCloud cloud;
  cloud.points = std::move(d.vertices);
  cloud.normals = std::move(d.normals);
  cloud.colors = std::move(d.colors);
  return cloud;
}

TriangleMesh parse_off_mesh(std::string_view bytes, std::string_view src, ReadStats* stats) {
  OffData d = parse_off(bytes, src, true, stats);
  TriangleMesh mesh;
  mesh.vertices = std::move(d.vertices);
  mesh.vertex_normals = std::move(d.normals);
  mesh.triangles = std::move(d.triangles);
  return mesh;
}

}  // namespace chronoscan::cloud::io_detail
