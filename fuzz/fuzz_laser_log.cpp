// libFuzzer target: the nodding-laser raw log reader (lenient and strict), and the encoder
// on whatever it accepts: an accepted log must validate, and re-encoding it must read back
// to the same records with no truncated tail. Each input is tried as it is and once more
// with every CRC that can be located recomputed, so that mutations reach the field checks
// behind the checksums.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "chronoscan/laser/raw_log.hpp"

namespace cl = chronoscan::laser;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same(const cl::RawLog& a, const cl::RawLog& b) {
  const cl::SensorHeader &x = a.header, &y = b.header;
  if (!same_bits(x.mirror_hz, y.mirror_hz) || x.mode != y.mode ||
      !same_bits(x.max_range_m, y.max_range_m) || x.description != y.description)
    return false;
  for (int i = 0; i < 3; ++i)
    if (!same_bits(x.mount_xyz_m[i], y.mount_xyz_m[i]) ||
        !same_bits(x.mount_rpy_deg[i], y.mount_rpy_deg[i]))
      return false;
  if (a.scans.size() != b.scans.size() || a.encoder.size() != b.encoder.size()) return false;
  for (std::size_t i = 0; i < a.scans.size(); ++i) {
    const cl::ScanRecord &s = a.scans[i], &t = b.scans[i];
    if (s.scan_id != t.scan_id || s.host_time_ns != t.host_time_ns || s.mode != t.mode ||
        s.interleave != t.interleave || s.range_unit_mm != t.range_unit_mm || s.ranges != t.ranges)
      return false;
  }
  for (std::size_t i = 0; i < a.encoder.size(); ++i)
    if (a.encoder[i].host_time_ns != b.encoder[i].host_time_ns ||
        !same_bits(a.encoder[i].voltage, b.encoder[i].voltage))
      return false;
  return true;
}

std::uint32_t crc32(const char* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= static_cast<std::uint8_t>(p[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint32_t get_u32(const std::string& s, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

void put_u32(std::string& s, std::size_t at, std::uint32_t v) { std::memcpy(&s[at], &v, 4); }

/// `bytes` with the header's and every complete frame's CRC recomputed (little-endian host).
std::string fix_crcs(std::string_view bytes) {
  std::string s(bytes);
  if (s.size() < 16) return s;
  const std::size_t hl = get_u32(s, 12);
  if (s.size() < 20 || s.size() - 20 < hl) return s;
  put_u32(s, 16 + hl, crc32(s.data() + 16, hl));
  std::size_t pos = 16 + hl + 4;
  while (s.size() - pos >= 8) {
    const std::size_t len = get_u32(s, pos + 4);
    if (s.size() - pos < 12 || s.size() - pos - 12 < len) break;
    put_u32(s, pos + 8 + len, crc32(s.data() + pos, 8 + len));
    pos += 12 + len;
  }
  return s;
}

bool starts_with_source(const cl::RawLogError& e) {
  return std::string_view(e.what()).rfind("fuzz: record ", 0) == 0;
}

void check(std::string_view bytes) {
  const std::size_t size = bytes.size();
  cl::RawLog log;
  cl::RawLogReadStats st;
  try {
    log = cl::parse_raw_log(bytes, "fuzz", &st);
  } catch (const cl::RawLogError& e) {
    if (!starts_with_source(e)) __builtin_trap();
    // Strict reading accepts a subset of lenient reading.
    try {
      cl::parse_raw_log(bytes, "fuzz", nullptr, true);
      __builtin_trap();
    } catch (const cl::RawLogError& e2) {
      if (!starts_with_source(e2)) __builtin_trap();
    }
    return;
  }
  if (st.records != log.scans.size() + log.encoder.size()) __builtin_trap();
  if (st.truncated_tail_bytes >= size) __builtin_trap();
  if (st.dropped_scans != cl::count_dropped_scans(log)) __builtin_trap();
  if (!cl::validate(log).empty()) __builtin_trap();
  // Strict reading fails exactly when there is a truncated tail.
  bool strict_ok = true;
  try {
    cl::parse_raw_log(bytes, "fuzz", nullptr, true);
  } catch (const cl::RawLogError& e) {
    if (!starts_with_source(e)) __builtin_trap();
    strict_ok = false;
  }
  if (strict_ok != (st.truncated_tail_bytes == 0)) __builtin_trap();
  const std::string out = cl::encode_raw_log(log);  // must not throw: validate() was empty
  cl::RawLogReadStats st2;
  const cl::RawLog back = cl::parse_raw_log(out, "fuzz", &st2, true);
  if (st2.truncated_tail_bytes != 0 || st2.records != st.records || !same(log, back))
    __builtin_trap();
  if (cl::encode_raw_log(back) != out) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  check(bytes);
  const std::string fixed = fix_crcs(bytes);
  if (fixed != bytes) check(fixed);
  return 0;
}
