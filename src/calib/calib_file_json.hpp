// Private helpers of the calibration's JSON result files (extrinsics_io.cpp,
// corner_files.cpp): a reader whose every error names the file and the field
// ("corners.json: corners_laser[3][1]: expected a finite number"), and writers of
// fixed-size matrices as nested row lists.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "chronoscan/calib/target_model.hpp"

namespace chronoscan::calib::detail {

using Json = nlohmann::ordered_json;

class JsonFileReader {
 public:
  explicit JsonFileReader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const;

  /// Parses `text` (a top-level object) and checks "format" and "version".
  Json parse(std::string_view text, const char* format, int version) const;

  const Json& member(const Json& obj, const std::string& prefix, const char* key) const;
  const Json* optional_member(const Json& obj, const char* key) const;
  double number(const Json& v, const std::string& field) const;
  std::int64_t integer(const Json& v, const std::string& field, std::int64_t lo,
                       std::int64_t hi) const;
  bool boolean(const Json& v, const std::string& field) const;
  std::string string(const Json& v, const std::string& field) const;

  /// A rows x cols matrix of finite numbers written as `rows` lists of `cols`.
  template <int R, int C>
  Eigen::Matrix<double, R, C> matrix(const Json& v, const std::string& field) const {
    Eigen::Matrix<double, R, C> m;
    if (!v.is_array() || v.size() != static_cast<std::size_t>(R))
      fail(field, "expected " + std::to_string(R) + " rows of " + std::to_string(C) + " numbers");
    for (int r = 0; r < R; ++r) {
      const Json& row = v[static_cast<std::size_t>(r)];
      const std::string rf = field + "[" + std::to_string(r) + "]";
      if (!row.is_array() || row.size() != static_cast<std::size_t>(C))
        fail(rf, "expected a list of " + std::to_string(C) + " numbers");
      for (int c = 0; c < C; ++c)
        m(r, c) = number(row[static_cast<std::size_t>(c)], rf + "[" + std::to_string(c) + "]");
    }
    return m;
  }
  /// A list of n finite numbers.
  template <int N>
  Eigen::Matrix<double, N, 1> vector(const Json& v, const std::string& field) const {
    Eigen::Matrix<double, N, 1> out;
    if (!v.is_array() || v.size() != static_cast<std::size_t>(N))
      fail(field, "expected a list of " + std::to_string(N) + " numbers");
    for (int i = 0; i < N; ++i)
      out[i] = number(v[static_cast<std::size_t>(i)], field + "[" + std::to_string(i) + "]");
    return out;
  }

  /// A 6x6 covariance: finite, symmetric to 1e-9 relative, non-negative diagonal.
  Eigen::Matrix<double, 6, 6> covariance(const Json& v, const std::string& field) const;
  /// A rigid transform as {"matrix": 4x4 row-major} and/or {"xyz_m", "rpy_deg"}; when both
  /// are given they must agree (1e-6).
  Isometry3 transform(const Json& v, const std::string& field) const;

  const std::string& name() const { return name_; }

 private:
  std::string name_;
};

template <typename M>
Json matrix_json(const M& m) {
  Json rows = Json::array();
  for (int r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}
template <typename V>
Json vector_json(const V& v) {
  Json out = Json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}
/// {"matrix": 4x4 row-major, "xyz_m": [...], "rpy_deg": [...]}.
Json transform_json(const Isometry3& T);
/// Pretty JSON text + newline: two-space indents, a list of scalars on one line (a matrix is
/// one row per line), doubles as the shortest text that reads back exactly.
std::string dump_json(const Json& j);

}  // namespace chronoscan::calib::detail
