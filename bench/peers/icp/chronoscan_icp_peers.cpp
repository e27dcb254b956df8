// chronoscan-icp-peers: Open3D's point-to-plane ICP and generalized ICP registering
// consecutive sub-clouds, the peers of the moving-platform correction (issue 16, thesis
// sec. 4.1: "sparse sub-clouds defeat ICP" is the claim they test). Independent of chronoscan:
// it links Open3D only and talks through files (README.md next to this file):
//   DIR/subcloud_<k>.bin  little-endian u64 count, then count x (x, y, z) as f64, metres
//   DIR/pairs.txt         per line: k_prev k_next and the 16 numbers of T_prev_next (row major)
// and writes one JSON document with every pair's T_prev_next, fitness and RMSE.
#include <dlfcn.h>
#include <open3d/Open3DConfig.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace reg = open3d::pipelines::registration;
using Clock = std::chrono::steady_clock;
using open3d::geometry::PointCloud;

// Bad input or arguments: a message on stderr and exit status 1 (as for any failure).
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char kUsage[] =
    "usage: chronoscan-icp-peers --method point-to-plane|gicp --input DIR --out RESULTS.json\n"
    "         [--max-correspondence M] [--voxel M] [--normal-radius M] [--normal-max-nn K]\n"
    "         [--max-iterations N] [--threads T]\n"
    "DIR holds subcloud_<k>.bin (u64 count + count x 3 f64, little endian) and pairs.txt\n"
    "(k_prev k_next + 16 numbers of the initial T_prev_next, row major, per line).\n"
    "Defaults: max-correspondence 0.5, voxel 0.05 (0 = none), normal-radius 0.5,\n"
    "normal-max-nn 30, max-iterations 50, threads 0 (Open3D's default).\n";

struct Args {
  std::string method, input, out;
  double max_correspondence_m = 0.5;
  double voxel_m = 0.05;
  double normal_radius_m = 0.5;
  int normal_max_nn = 30;
  int max_iterations = 50;
  int threads = 0;  // 0 = the OpenMP runtime's default
};

double parse_number(const std::string& flag, const char* text, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream msg;
    msg.precision(12);
    msg << flag << ": '" << text << "' is not a number in [" << lo << ", " << hi << "]";
    throw InputError(msg.str());
  }
  return v;
}

int parse_int(const std::string& flag, const char* text, int lo, int hi) {
  const double v = parse_number(flag, text, lo, hi);
  if (v != std::floor(v)) throw InputError(flag + ": '" + text + "' is not an integer");
  return static_cast<int>(v);
}

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::cout << kUsage;
      std::exit(0);
    }
    if (i + 1 >= argc) throw InputError(flag + ": missing value (or unknown option)");
    const char* v = argv[++i];
    if (flag == "--method")
      a.method = v;
    else if (flag == "--input")
      a.input = v;
    else if (flag == "--out")
      a.out = v;
    else if (flag == "--max-correspondence")
      a.max_correspondence_m = parse_number(flag, v, 1e-9, 1e6);
    else if (flag == "--voxel")
      a.voxel_m = parse_number(flag, v, 0, 1e6);
    else if (flag == "--normal-radius")
      a.normal_radius_m = parse_number(flag, v, 1e-9, 1e6);
    else if (flag == "--normal-max-nn")
      a.normal_max_nn = parse_int(flag, v, 3, 100000);
    else if (flag == "--max-iterations")
      a.max_iterations = parse_int(flag, v, 1, 1000000);
    else if (flag == "--threads")
      a.threads = parse_int(flag, v, 0, 4096);
    else
      throw InputError("unknown option " + flag);
  }
  if (a.method != "point-to-plane" && a.method != "gicp")
    throw InputError("--method must be point-to-plane or gicp (got '" + a.method + "')");
  if (a.input.empty() || a.out.empty()) throw InputError("--input and --out are required");
  return a;
}

std::uint64_t decode_u64(const unsigned char* b) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[i];
  return v;
}

double decode_f64(const unsigned char* b) {
  const std::uint64_t bits = decode_u64(b);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

// subcloud_<k>.bin: the size must be exactly 8 + 24 x count and every coordinate finite.
std::vector<Eigen::Vector3d> read_subcloud(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError(path + ": cannot open");
  const std::streamoff size = f.tellg();
  f.seekg(0);
  std::vector<unsigned char> bytes(size > 0 ? static_cast<std::size_t>(size) : 0);
  if (size < 8 || !f.read(reinterpret_cast<char*>(bytes.data()), size))
    throw InputError(path + ": shorter than its 8-byte count");
  const std::uint64_t count = decode_u64(bytes.data());
  if (count > static_cast<std::uint64_t>((size - 8) / 24) ||
      8 + 24 * count != static_cast<std::uint64_t>(size))
    throw InputError(path + ": count " + std::to_string(count) + " does not match the size " +
                     std::to_string(size) + " bytes (expected 8 + 24 x count)");
  std::vector<Eigen::Vector3d> points(count);
  for (std::uint64_t i = 0; i < count; ++i) {
    const unsigned char* p = bytes.data() + 8 + 24 * i;
    points[i] = {decode_f64(p), decode_f64(p + 8), decode_f64(p + 16)};
    if (!points[i].allFinite())
      throw InputError(path + ": point " + std::to_string(i) + " is not finite");
  }
  return points;
}

struct Pair {
  std::size_t prev = 0, next = 0;
  Eigen::Matrix4d T_init;  // T_prev_next: next's frame in prev's
};

std::vector<Pair> read_pairs(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw InputError(path + ": cannot open");
  std::vector<Pair> pairs;
  std::string line;
  for (int n = 1; std::getline(f, line); ++n) {
    const std::string where = path + ":" + std::to_string(n) + ": ";
    std::istringstream s(line);
    std::vector<std::string> tok;
    for (std::string t; s >> t;) tok.push_back(t);
    if (tok.empty() || tok[0][0] == '#') continue;
    if (tok.size() != 18)
      throw InputError(where + "expected 18 fields, got " + std::to_string(tok.size()));
    Pair p;
    p.prev = static_cast<std::size_t>(parse_int(where + "k_prev", tok[0].c_str(), 0, 1 << 30));
    p.next = static_cast<std::size_t>(parse_int(where + "k_next", tok[1].c_str(), 0, 1 << 30));
    for (int i = 0; i < 16; ++i)
      p.T_init(i / 4, i % 4) =
          parse_number(where + "T[" + std::to_string(i) + "]", tok[2 + i].c_str(), -1e9, 1e9);
    const Eigen::Matrix3d R = p.T_init.topLeftCorner<3, 3>();
    if ((p.T_init.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9 ||
        (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
      throw InputError(where + "T_prev_next is not a rigid transform");
    pairs.push_back(p);
  }
  if (pairs.empty()) throw InputError(path + ": no pairs");
  return pairs;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A sub-cloud read, down-sampled and (once, when a pair first needs them) given normals.
struct Prepared {
  std::shared_ptr<PointCloud> cloud;
  std::size_t input_points = 0;
  bool normals = false;
};

struct Peer {
  Args args;
  std::map<std::size_t, Prepared> clouds;
  double downsample_seconds = 0;  // reading excluded; not in "seconds"
  double total_seconds = 0;       // registration calls, plus normal estimation
  double normals_seconds = 0;     // the normal estimation part of total_seconds

  Prepared& cloud(std::size_t k) {
    auto it = clouds.find(k);
    if (it != clouds.end()) return it->second;
    Prepared p;
    auto raw = std::make_shared<PointCloud>(
        read_subcloud(args.input + "/subcloud_" + std::to_string(k) + ".bin"));
    p.input_points = raw->points_.size();
    const auto t0 = Clock::now();
    p.cloud = args.voxel_m > 0 && !raw->points_.empty() ? raw->VoxelDownSample(args.voxel_m) : raw;
    downsample_seconds += seconds_since(t0);
    return clouds.emplace(k, std::move(p)).first->second;
  }

  void ensure_normals(Prepared& p) {
    if (p.normals) return;
    const auto t0 = Clock::now();
    p.cloud->EstimateNormals(
        open3d::geometry::KDTreeSearchParamHybrid(args.normal_radius_m, args.normal_max_nn));
    p.normals = true;
    normals_seconds += seconds_since(t0);
  }

  // Source = next, target = prev: Open3D's answer maps next's points into prev's frame.
  std::string register_pair(const Pair& pair) {
    Prepared& target = cloud(pair.prev);
    Prepared& source = cloud(pair.next);
    const bool gicp = args.method == "gicp";
    std::ostringstream js;
    js.precision(17);
    js << "{\"prev\": " << pair.prev << ", \"next\": " << pair.next;
    const double normals_before = normals_seconds;
    const auto t0 = Clock::now();
    reg::RegistrationResult r(pair.T_init);  // fitness 0: kept when too few points
    const std::size_t ns = source.cloud->points_.size(), nt = target.cloud->points_.size();
    const bool enough = ns >= 3 && nt >= 3;
    if (enough) {
      ensure_normals(target);
      if (gicp) ensure_normals(source);  // GICP's plane covariances come from normals
      const reg::ICPConvergenceCriteria criteria(1e-6, 1e-6, args.max_iterations);
      if (gicp)
        r = reg::RegistrationGeneralizedICP(
            *source.cloud, *target.cloud, args.max_correspondence_m, pair.T_init,
            reg::TransformationEstimationForGeneralizedICP(), criteria);
      else
        r = reg::RegistrationICP(*source.cloud, *target.cloud, args.max_correspondence_m,
                                 pair.T_init, reg::TransformationEstimationPointToPlane(),
                                 criteria);
    }
    const double seconds = seconds_since(t0);
    total_seconds += seconds;
    const Eigen::Matrix4d T = r.transformation_;
    if (!T.allFinite() || !std::isfinite(r.fitness_) || !std::isfinite(r.inlier_rmse_))
      throw std::runtime_error("pair " + std::to_string(pair.prev) + " " +
                               std::to_string(pair.next) + ": Open3D returned a non-finite result");
    js << ", \"T_prev_next\": [";
    for (int i = 0; i < 16; ++i) js << (i ? ", " : "") << T(i / 4, i % 4);
    js << "], \"fitness\": " << r.fitness_ << ", \"inlier_rmse\": " << r.inlier_rmse_
       << ", \"correspondences\": " << r.correspondence_set_.size() << ", \"seconds\": " << seconds
       << ", \"normals_seconds\": " << normals_seconds - normals_before
       << ", \"source_points\": " << ns << ", \"target_points\": " << nt
       << ", \"registered\": " << (enough ? "true" : "false") << "}";
    return js.str();
  }
};

// Open3D's loops run on the OpenMP runtime it loaded (libgomp); both its default and the
// environment variable some of its code paths read are set.
void set_threads(int threads) {
  if (threads <= 0) return;
  ::setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  using SetFn = void (*)(int);
  auto set = reinterpret_cast<SetFn>(::dlsym(RTLD_DEFAULT, "omp_set_num_threads"));
  if (!set) throw std::runtime_error("--threads: Open3D's OpenMP runtime was not found");
  set(threads);
}

void run(const Args& args) {
  set_threads(args.threads);
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  const auto pairs = read_pairs(args.input + "/pairs.txt");
  Peer peer{args, {}, 0, 0, 0};
  std::vector<std::string> results;
  for (const auto& p : pairs) results.push_back(peer.register_pair(p));
  std::size_t points = 0;
  for (const auto& [k, c] : peer.clouds) points += c.input_points;
  std::ostringstream js;
  js.precision(17);
  js << "{\n  \"method\": \"" << args.method << "\",\n  \"open3d_version\": \"" << OPEN3D_VERSION
     << "\",\n  \"threads\": " << args.threads
     << ",\n  \"params\": {\"max_correspondence_m\": " << args.max_correspondence_m
     << ", \"voxel_m\": " << args.voxel_m << ", \"normal_radius_m\": " << args.normal_radius_m
     << ", \"normal_max_nn\": " << args.normal_max_nn
     << ", \"max_iterations\": " << args.max_iterations << "},\n  \"points\": " << points
     << ",\n  \"seconds\": " << peer.total_seconds
     << ",\n  \"normals_seconds\": " << peer.normals_seconds
     << ",\n  \"downsample_seconds\": " << peer.downsample_seconds << ",\n  \"pairs\": [";
  for (std::size_t i = 0; i < results.size(); ++i) js << (i ? ",\n    " : "\n    ") << results[i];
  js << "\n  ]\n}\n";
  const std::string tmp = args.out + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!(f << js.str()) || !f.flush()) throw InputError(tmp + ": cannot write");
  }
  if (std::rename(tmp.c_str(), args.out.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError(args.out + ": cannot write");
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    run(parse_args(argc, argv));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "chronoscan-icp-peers: error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "chronoscan-icp-peers: error: unknown exception\n";
  }
  return 1;
}
