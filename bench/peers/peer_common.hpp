// Shared by the peer programs (PCL, Open3D, CGAL): a small binary PLY reader and writer
// for vertex positions, normals and viewpoints (any scalar type on input; float or double
// on output), a face writer for meshes, argument parsing, a wall clock and the JSON line.
// Written for this benchmark; it depends on nothing but the standard library so that each
// peer reads and writes exactly the same bytes without chronoscan in its process.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace peer {

struct Cloud {
  std::vector<double> xyz;  // 3 per point
  std::vector<double> nrm;  // 3 per point, or empty
  std::vector<double> vp;   // 3 per point (viewpoint), or empty
  std::size_t size() const { return xyz.size() / 3; }
};

inline int scalar_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  throw std::runtime_error("ply: unknown type " + t);
}

inline double scalar_value(const std::string& t, const unsigned char* p) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return get(std::int8_t{});
  if (t == "uchar" || t == "uint8") return get(std::uint8_t{});
  if (t == "short" || t == "int16") return get(std::int16_t{});
  if (t == "ushort" || t == "uint16") return get(std::uint16_t{});
  if (t == "int" || t == "int32") return get(std::int32_t{});
  if (t == "uint" || t == "uint32") return get(std::uint32_t{});
  if (t == "float" || t == "float32") return get(float{});
  return get(double{});
}

/// Reads the vertex element of a binary little-endian PLY file (the vertex element must
/// come first and have no list properties, as chronoscan and these programs write it).
inline Cloud read_ply(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open " + path);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto end = bytes.find("end_header\n");
  if (bytes.compare(0, 4, "ply\n") != 0 || end == std::string::npos)
    throw std::runtime_error(path + ": not a PLY file");
  std::istringstream hdr(bytes.substr(0, end));
  std::string line;
  std::size_t n = 0;
  bool in_vertex = false, seen_vertex = false;
  struct Prop {
    std::string name, type;
    int offset;
  };
  std::vector<Prop> props;
  int stride = 0;
  while (std::getline(hdr, line)) {
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "format") {
      std::string enc;
      ls >> enc;
      if (enc != "binary_little_endian")
        throw std::runtime_error(path + ": only binary_little_endian PLY is supported");
    } else if (w == "element") {
      std::string name;
      ls >> name;
      in_vertex = name == "vertex" && !seen_vertex;
      if (in_vertex) {
        ls >> n;
        seen_vertex = true;
      }
    } else if (w == "property" && in_vertex) {
      std::string type, name;
      ls >> type >> name;
      if (type == "list") throw std::runtime_error(path + ": list property in vertex");
      props.push_back({name, type, stride});
      stride += scalar_size(type);
    }
  }
  const std::size_t data = end + std::strlen("end_header\n");
  if (bytes.size() < data + n * static_cast<std::size_t>(stride))
    throw std::runtime_error(path + ": truncated");
  std::map<std::string, const Prop*> by_name;
  for (const auto& p : props) by_name[p.name] = &p;
  auto has = [&](const char* a, const char* b, const char* c) {
    return by_name.count(a) && by_name.count(b) && by_name.count(c);
  };
  Cloud c;
  auto fill = [&](std::vector<double>* out, const char* a, const char* b, const char* cc) {
    const Prop* p[3] = {by_name[a], by_name[b], by_name[cc]};
    out->resize(3 * n);
    const auto* base = reinterpret_cast<const unsigned char*>(bytes.data() + data);
    for (std::size_t i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d)
        (*out)[3 * i + d] = scalar_value(p[d]->type, base + i * stride + p[d]->offset);
  };
  if (!has("x", "y", "z")) throw std::runtime_error(path + ": no x y z");
  fill(&c.xyz, "x", "y", "z");
  if (has("nx", "ny", "nz")) fill(&c.nrm, "nx", "ny", "nz");
  if (has("vx", "vy", "vz")) fill(&c.vp, "vx", "vy", "vz");
  return c;
}

inline void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + path);
}

/// x y z and (if given) nx ny nz as float, binary little endian.
inline void write_ply(const std::string& path, const std::vector<double>& xyz,
                      const std::vector<double>& nrm) {
  const std::size_t n = xyz.size() / 3;
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) +
                  "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!nrm.empty()) s += "property float nx\nproperty float ny\nproperty float nz\n";
  s += "end_header\n";
  const std::size_t head = s.size();
  const int per = nrm.empty() ? 3 : 6;
  s.resize(head + n * per * sizeof(float));
  char* p = &s[head];
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d, p += 4) {
      const float v = static_cast<float>(xyz[3 * i + d]);
      std::memcpy(p, &v, 4);
    }
    if (!nrm.empty())
      for (int d = 0; d < 3; ++d, p += 4) {
        const float v = static_cast<float>(nrm[3 * i + d]);
        std::memcpy(p, &v, 4);
      }
  }
  write_all(path, s);
}

/// A triangle mesh: vertex float x y z, face list uchar int vertex_indices.
inline void write_mesh_ply(const std::string& path, const std::vector<float>& xyz,
                           const std::vector<std::int32_t>& tri) {
  const std::size_t nv = xyz.size() / 3, nf = tri.size() / 3;
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(nv) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                  std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
  const std::size_t head = s.size();
  s.resize(head + nv * 12 + nf * 13);
  char* p = &s[head];
  std::memcpy(p, xyz.data(), nv * 12);
  p += nv * 12;
  for (std::size_t f = 0; f < nf; ++f) {
    *p++ = 3;
    std::memcpy(p, &tri[3 * f], 12);
    p += 12;
  }
  write_all(path, s);
}

/// --key value arguments.
struct Args {
  std::map<std::string, std::string> kv;
  Args(int argc, char** argv) {
    for (int i = 1; i + 1 < argc; i += 2) {
      std::string k = argv[i];
      if (k.rfind("--", 0) != 0) throw std::runtime_error("bad argument " + k);
      kv[k.substr(2)] = argv[i + 1];
    }
  }
  std::string str(const std::string& k, const std::string& def = "") const {
    auto it = kv.find(k);
    if (it != kv.end()) return it->second;
    if (def.empty()) throw std::runtime_error("missing --" + k);
    return def;
  }
  double num(const std::string& k, double def) const {
    auto it = kv.find(k);
    return it == kv.end() ? def : std::atof(it->second.c_str());
  }
};

/// Wall seconds of a callable.
template <class F>
double time_it(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// The deterministic sign scramble all orientation inputs get: flip point i if bit set.
inline bool scramble_bit(std::size_t i) {
  std::uint64_t x = i * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 29;
  return x & 1;
}

/// One JSON line on stdout: {"tool":..,"step":..,"seconds":..,"threads":..,"points":..,<extra>}
inline void report(const std::string& tool, const std::string& step, double seconds, int threads,
                   std::size_t points, const std::string& extra = "") {
  std::printf(
      "{\"tool\":\"%s\",\"step\":\"%s\",\"seconds\":%.6f,\"threads\":%d,\"points\":%zu%s%s}\n",
      tool.c_str(), step.c_str(), seconds, threads, points, extra.empty() ? "" : ",",
      extra.c_str());
  std::fflush(stdout);
}

}  // namespace peer
