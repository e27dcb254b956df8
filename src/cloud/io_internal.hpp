// Shared pieces of the cloud readers and writers (not installed).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/text.hpp"

namespace chronoscan::cloud::io_detail {

/// Throws CloudIoError("<source>: <where>: <what>") (or "<source>: <what>" if where is empty).
[[noreturn]] void fail(std::string_view source, const std::string& where, const std::string& what);

/// A token for a message: at most 40 characters, non-printable bytes as \xNN, in quotes.
using common::quote;

/// The scalar types of PLY (PCD's TYPE/SIZE pairs map onto the same set).
enum class ScalarType : std::uint8_t {
  kChar,
  kUchar,
  kShort,
  kUshort,
  kInt,
  kUint,
  kFloat,
  kDouble
};
std::size_t scalar_size(ScalarType t);
const char* scalar_name(ScalarType t);  ///< canonical PLY name: char uchar ... double
/// Accepts the PLY 1.0 names and the sized aliases int8 uint8 ... float32 float64.
bool parse_scalar_type(std::string_view name, ScalarType* out);
bool is_integer(ScalarType t);

/// Reads one value of type t at p (big or little endian) as a double (exact for all types).
double load_scalar(const unsigned char* p, ScalarType t, bool big_endian);
/// Appends `v` as type t. The caller has checked fits().
void store_scalar(std::string* out, double v, ScalarType t, bool big_endian);
/// True if `v` is representable in t (integral and in range for integer types; any value
/// for double; in range, or not finite, for float).
bool fits(double v, ScalarType t);

/// Parses a whole token as a number (common::parse_integer, common::parse_real). Integers:
/// optional sign, decimal digits. Reals: decimal, no hex; nan and inf included (the caller
/// decides); out of range rejected.
bool parse_int64(std::string_view s, std::int64_t* out);
bool parse_double(std::string_view s, double* out);
/// Parses `s` as a value of type t: integer types must be integral and in range; float
/// values are rounded to float. False if not.
bool parse_typed(std::string_view s, ScalarType t, double* out);

/// Shortest text that reads back to exactly `v` (as a float when t is kFloat).
void append_number(std::string* out, double v, ScalarType t = ScalarType::kDouble);

/// Line-by-line view of text; line numbers start at 1. Strips a trailing '\r'.
class LineReader {
 public:
  explicit LineReader(std::string_view data, std::size_t first_line = 1)
      : data_(data), next_line_(first_line) {}
  bool next(std::string_view* line);
  std::size_t line_number() const { return line_; }  ///< of the line last returned
  std::size_t offset() const { return pos_; }        ///< byte after the line last returned
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
  std::size_t next_line_;
};

/// Splits at spaces, tabs, '\r', '\v', '\f'. Stops after max_tokens + 1 tokens.
void split_ws(std::string_view line, std::vector<std::string_view>* tokens,
              std::size_t max_tokens = static_cast<std::size_t>(-1));

/// Checks the cloud before writing; throws CloudIoError naming `dest` if it is inconsistent.
void check_cloud_for_write(const PointCloud& cloud, std::string_view dest);

// Format readers and writers (io_ply.cpp, io_pcd.cpp, io_text.cpp).
PointCloud parse_ply_cloud(std::string_view bytes, std::string_view source, ReadStats* stats);
TriangleMesh parse_ply_mesh(std::string_view bytes, std::string_view source, ReadStats* stats);
std::string encode_ply_cloud(const PointCloud& cloud, PlyEncoding encoding, std::string_view dest);
std::string encode_ply_mesh(const TriangleMesh& mesh, PlyEncoding encoding, std::string_view dest);

PointCloud parse_pcd(std::string_view bytes, std::string_view source, ReadStats* stats);
std::string encode_pcd_binary(const PointCloud& cloud, std::string_view dest);
/// LZF decompression (the format PCD's binary_compressed uses); throws CloudIoError naming
/// `source` and the byte offset `base` + position on a malformed stream or a size mismatch.
std::string lzf_decompress(std::string_view in, std::size_t expected_size, std::string_view source,
                           std::size_t base);

PointCloud parse_xyz(std::string_view bytes, std::string_view source, bool pwn, ReadStats* stats);
std::string encode_xyz(const PointCloud& cloud, bool pwn, std::string_view dest);
PointCloud parse_off_cloud(std::string_view bytes, std::string_view source, ReadStats* stats);
TriangleMesh parse_off_mesh(std::string_view bytes, std::string_view source, ReadStats* stats);

/// Appends the triangles of polygon `poly` as a fan (v0, vi, vi+1), dropping the ones that
/// repeat a vertex (counted in *dropped). Indices must already be checked.
void add_fan(const std::vector<std::uint32_t>& poly, std::vector<std::array<std::uint32_t, 3>>* out,
             std::size_t* dropped);

}  // namespace chronoscan::cloud::io_detail
