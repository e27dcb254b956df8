// The raw log format: a file built byte by byte from docs/laser-formats.md (with a CRC-32
// written independently here), round trips, a table of corrupt records whose errors must
// name the record, its offset and the field, truncation at every byte offset, single-byte
// corruption anywhere, validate(), and RawLogWriter read back while it is still open.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

// --- an independent, bitwise CRC-32 and byte builder ------------------------------------

std::uint32_t bitwise_crc32(std::string_view s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

struct Bytes {
  std::string s;
  Bytes& u8(unsigned v) {
    s.push_back(static_cast<char>(v & 0xFF));
    return *this;
  }
  Bytes& u16(unsigned v) { return u8(v).u8(v >> 8); }
  Bytes& u32(std::uint32_t v) { return u16(v & 0xFFFF).u16(v >> 16); }
  Bytes& u64(std::uint64_t v) { return u32(static_cast<std::uint32_t>(v)).u32(v >> 32); }
  Bytes& i64(std::int64_t v) { return u64(static_cast<std::uint64_t>(v)); }
  Bytes& f64(double v) {
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    return u64(u);
  }
  Bytes& raw(std::string_view v) {
    s += v;
    return *this;
  }
};

struct HeaderFields {
  double mirror_hz = 75;
  unsigned mode = 1;
  unsigned reserved = 0;
  double max_range = 32;
  double mount[6] = {0.1, -0.2, 1.5, 0, 2, 90};
  std::string description = "test rig";
  int desc_len_delta = 0;  // lie about the description length
};

std::string header_payload(const HeaderFields& h) {
  Bytes p;
  p.f64(h.mirror_hz).u8(h.mode).u8(h.reserved).u8(0).u8(0).f64(h.max_range);
  for (double v : h.mount) p.f64(v);
  p.u16(static_cast<unsigned>(static_cast<int>(h.description.size()) + h.desc_len_delta))
      .raw(h.description);
  return p.s;
}

std::string file_header(const HeaderFields& h, std::uint32_t version = 1) {
  const std::string p = header_payload(h);
  Bytes b;
  b.raw("CSNODLOG")
      .u32(version)
      .u32(static_cast<std::uint32_t>(p.size()))
      .raw(p)
      .u32(bitwise_crc32(p));
  return b.s;
}

std::string frame(unsigned type, const std::string& payload, unsigned flags = 0,
                  unsigned reserved = 0) {
  Bytes b;
  b.u8(type).u8(flags).u16(reserved).u32(static_cast<std::uint32_t>(payload.size())).raw(payload);
  return b.u32(bitwise_crc32(b.s)).s;
}

struct ScanFields {
  std::uint32_t id = 10;
  std::int64_t t = 1000;
  unsigned mode = 1, interleave = 0, unit = 1, reserved = 0;
  int count = 181;
  int count_field_delta = 0;  // lie about the count
};

std::string scan_payload(const ScanFields& f) {
  Bytes p;
  p.u32(f.id).i64(f.t).u8(f.mode).u8(f.interleave).u8(f.unit).u8(f.reserved);
  p.u16(static_cast<unsigned>(f.count + f.count_field_delta));
  for (int i = 0; i < f.count; ++i) p.u16(static_cast<unsigned>(1000 + 7 * i));
  return p.s;
}

std::string encoder_payload(std::int64_t t, double v) {
  Bytes p;
  return p.i64(t).f64(v).s;
}

// --- valid logs --------------------------------------------------------------------------

cl::ScanRecord make_scan(std::mt19937_64& rng, std::uint32_t id, std::int64_t t,
                         cl::AngularMode mode, std::uint8_t interleave, std::uint8_t unit) {
  cl::ScanRecord s;
  s.scan_id = id;
  s.host_time_ns = t;
  s.mode = mode;
  s.interleave = interleave;
  s.range_unit_mm = unit;
  std::uniform_int_distribution<int> r(0, 65535);
  s.ranges.resize(cl::expected_beam_count(mode, interleave));
  for (auto& v : s.ranges) v = static_cast<std::uint16_t>(r(rng) % 8 == 0 ? 0 : r(rng));
  return s;
}

/// A log of `scans` scans (with a gap in the IDs every 5th scan) and two encoder samples per
/// scan, with arrival times that tie now and then.
cl::RawLog make_log(std::uint64_t seed, std::size_t scans, cl::AngularMode mode,
                    std::uint8_t unit = 1) {
  std::mt19937_64 rng(seed);
  cl::RawLog log;
  log.header.mode = mode;
  log.header.mirror_hz = 75;
  log.header.max_range_m = unit == 1 ? 32 : 80;
  log.header.mount_xyz_m[2] = 1.25;
  log.header.mount_rpy_deg[2] = 90;
  log.header.description = std::string("seed ") + std::to_string(seed) + std::string("\0\xff", 2);
  std::uint32_t id = 1000;
  std::int64_t t = 1'700'000'000'000'000'000;
  const auto m = static_cast<std::uint8_t>(mode);
  for (std::size_t k = 0; k < scans; ++k) {
    id += (k % 5 == 4) ? 2 : 1;
    t += 13'333'333;
    log.scans.push_back(make_scan(rng, id, t, mode, static_cast<std::uint8_t>(k % m), unit));
    log.encoder.push_back({t - 2'000'000, 2.5 + std::sin(0.1 * static_cast<double>(k))});
    log.encoder.push_back({k % 3 == 0 ? t : t + 1'000'000, 2.5 - 0.01 * static_cast<double>(k)});
  }
  return log;
}

void expect_equal(const cl::RawLog& a, const cl::RawLog& b) {
  EXPECT_EQ(a.header.mirror_hz, b.header.mirror_hz);
  EXPECT_EQ(a.header.mode, b.header.mode);
  EXPECT_EQ(a.header.max_range_m, b.header.max_range_m);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a.header.mount_xyz_m[i], b.header.mount_xyz_m[i]);
    EXPECT_EQ(a.header.mount_rpy_deg[i], b.header.mount_rpy_deg[i]);
  }
  EXPECT_EQ(a.header.description, b.header.description);
  ASSERT_EQ(a.scans.size(), b.scans.size());
  for (std::size_t i = 0; i < a.scans.size(); ++i) {
    EXPECT_EQ(a.scans[i].scan_id, b.scans[i].scan_id);
    EXPECT_EQ(a.scans[i].host_time_ns, b.scans[i].host_time_ns);
    EXPECT_EQ(a.scans[i].mode, b.scans[i].mode);
    EXPECT_EQ(a.scans[i].interleave, b.scans[i].interleave);
    EXPECT_EQ(a.scans[i].range_unit_mm, b.scans[i].range_unit_mm);
    EXPECT_EQ(a.scans[i].ranges, b.scans[i].ranges);
  }
  ASSERT_EQ(a.encoder.size(), b.encoder.size());
  for (std::size_t i = 0; i < a.encoder.size(); ++i) {
    EXPECT_EQ(a.encoder[i].host_time_ns, b.encoder[i].host_time_ns);
    EXPECT_EQ(a.encoder[i].voltage, b.encoder[i].voltage);
  }
}

/// Byte offsets at which each record (0 = the file header) of `bytes` starts, and the end.
std::vector<std::size_t> record_offsets(const std::string& bytes) {
  std::vector<std::size_t> off{0};
  std::uint32_t len;
  std::memcpy(&len, bytes.data() + 12, 4);
  std::size_t pos = 16 + len + 4;
  while (pos + 8 <= bytes.size()) {
    off.push_back(pos);
    std::memcpy(&len, bytes.data() + pos + 4, 4);
    pos += 8 + len + 4;
  }
  off.push_back(bytes.size());
  return off;
}

std::string error_of(const std::string& bytes, bool strict = false) {
  try {
    cl::parse_raw_log(bytes, "log.bin", nullptr, strict);
  } catch (const cl::RawLogError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(RawLogFormat, CrcMatchesZlibCheckValue) {
  // The standard check value of CRC-32/ISO-HDLC, which zlib's crc32() computes.
  EXPECT_EQ(bitwise_crc32("123456789"), 0xCBF43926u);
}

TEST(RawLogFormat, ExpectedBeamCount) {
  struct Case {
    cl::AngularMode mode;
    int interleave;
    std::size_t beams;
  } cases[] = {{cl::AngularMode::kOneDegree, 0, 181},
               {cl::AngularMode::kOneDegree, 1, 0},
               {cl::AngularMode::kQuarterInterleaved, 0, 181},
               {cl::AngularMode::kQuarterInterleaved, 1, 180},
               {cl::AngularMode::kQuarterInterleaved, 3, 180},
               {cl::AngularMode::kQuarterInterleaved, 4, 0},
               {static_cast<cl::AngularMode>(2), 0, 0}};
  for (const auto& c : cases)
    EXPECT_EQ(cl::expected_beam_count(c.mode, static_cast<std::uint8_t>(c.interleave)), c.beams)
        << static_cast<int>(c.mode) << "/" << c.interleave;
}

TEST(RawLogFormat, HandBuiltFileMatchesTheDocumentedLayout) {
  HeaderFields h;
  ScanFields s;
  s.id = 7;
  s.t = -5;
  const std::string bytes = file_header(h) + frame(2, encoder_payload(-10, 1.25)) +
                            frame(1, scan_payload(s)) + frame(2, encoder_payload(-5, 1.5));
  ASSERT_EQ(file_header(h).size(), 16u + 70 + h.description.size() + 4);
  cl::RawLogReadStats st;
  const cl::RawLog log = cl::parse_raw_log(bytes, "hand", &st, true);
  EXPECT_EQ(st.records, 3u);
  EXPECT_EQ(st.truncated_tail_bytes, 0u);
  EXPECT_EQ(log.header.mirror_hz, 75);
  EXPECT_EQ(log.header.mode, cl::AngularMode::kOneDegree);
  EXPECT_EQ(log.header.max_range_m, 32);
  EXPECT_EQ(log.header.mount_xyz_m[1], -0.2);
  EXPECT_EQ(log.header.mount_rpy_deg[2], 90);
  EXPECT_EQ(log.header.description, "test rig");
  ASSERT_EQ(log.scans.size(), 1u);
  EXPECT_EQ(log.scans[0].scan_id, 7u);
  EXPECT_EQ(log.scans[0].host_time_ns, -5);
  ASSERT_EQ(log.scans[0].ranges.size(), 181u);
  EXPECT_EQ(log.scans[0].ranges[180], 1000 + 7 * 180);
  EXPECT_DOUBLE_EQ(log.scans[0].range_m(1), 1.007);
  ASSERT_EQ(log.encoder.size(), 2u);
  EXPECT_EQ(log.encoder[1].voltage, 1.5);
  // The encoder writes the same records, interleaved by time with the encoder sample first
  // on the tie at t = -5 (the reader accepts any interleaving of the two streams).
  EXPECT_EQ(cl::encode_raw_log(log), file_header(h) + frame(2, encoder_payload(-10, 1.25)) +
                                         frame(2, encoder_payload(-5, 1.5)) +
                                         frame(1, scan_payload(s)));
}

TEST(RawLogFormat, RoundTrips) {
  struct Case {
    const char* name;
    std::size_t scans;
    cl::AngularMode mode;
    std::uint8_t unit;
  } cases[] = {{"empty", 0, cl::AngularMode::kOneDegree, 1},
               {"one-degree", 23, cl::AngularMode::kOneDegree, 1},
               {"quarter", 41, cl::AngularMode::kQuarterInterleaved, 1},
               {"centimetres", 9, cl::AngularMode::kQuarterInterleaved, 10}};
  std::uint64_t seed = 1;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const cl::RawLog log = make_log(seed++, c.scans, c.mode, c.unit);
    ASSERT_EQ(cl::validate(log), "");
    const std::string bytes = cl::encode_raw_log(log);
    cl::RawLogReadStats st;
    const cl::RawLog back = cl::parse_raw_log(bytes, "rt", &st, true);
    expect_equal(log, back);
    EXPECT_EQ(st.records, log.scans.size() + log.encoder.size());
    EXPECT_EQ(st.truncated_tail_bytes, 0u);
    EXPECT_EQ(st.dropped_scans, cl::count_dropped_scans(log));
    EXPECT_EQ(cl::encode_raw_log(back), bytes);
  }
  // Only one stream.
  cl::RawLog enc_only = make_log(9, 5, cl::AngularMode::kOneDegree);
  enc_only.scans.clear();
  expect_equal(enc_only, cl::parse_raw_log(cl::encode_raw_log(enc_only), "e"));
  cl::RawLog scans_only = make_log(9, 5, cl::AngularMode::kOneDegree);
  scans_only.encoder.clear();
  expect_equal(scans_only, cl::parse_raw_log(cl::encode_raw_log(scans_only), "s"));
}

TEST(RawLogFormat, EncodeInterleavesByHostTimeEncoderFirstOnTies) {
  const cl::RawLog log = make_log(3, 12, cl::AngularMode::kQuarterInterleaved);
  const std::string bytes = cl::encode_raw_log(log);
  const std::vector<std::size_t> off = record_offsets(bytes);
  std::int64_t prev = std::numeric_limits<std::int64_t>::min();
  int prev_type = 0;
  for (std::size_t r = 1; r + 1 < off.size(); ++r) {
    const int type = static_cast<unsigned char>(bytes[off[r]]);
    const std::size_t time_at = off[r] + 8 + (type == 1 ? 4 : 0);
    std::int64_t t;
    std::memcpy(&t, bytes.data() + time_at, 8);
    EXPECT_GE(t, prev) << "record " << r;
    if (t == prev) {
      EXPECT_FALSE(prev_type == 1 && type == 2) << "scan before encoder on a tie, record " << r;
    }
    prev = t;
    prev_type = type;
  }
}

TEST(RawLogFormat, CountDroppedScans) {
  cl::RawLog log;
  EXPECT_EQ(cl::count_dropped_scans(log), 0u);
  std::mt19937_64 rng(5);
  for (std::uint32_t id : {5u, 6u, 9u, 10u, 20u})
    log.scans.push_back(make_scan(rng, id, id, cl::AngularMode::kOneDegree, 0, 1));
  EXPECT_EQ(cl::count_dropped_scans(log), 2u + 9u);
  cl::RawLogReadStats st;
  cl::parse_raw_log(cl::encode_raw_log(log), "d", &st);
  EXPECT_EQ(st.dropped_scans, 11u);
}

TEST(RawLogFormat, CorruptFilesNameRecordOffsetAndField) {
  const HeaderFields good_header;
  const std::string head = file_header(good_header);
  const std::string enc1 = frame(2, encoder_payload(100, 1.0));
  const std::string scan1 = frame(1, scan_payload(ScanFields{}));
  // Records after the header: 1 = encoder, 2 = scan, 3 = the record under test.
  const std::string prefix = head + enc1 + scan1;
  const std::size_t at3 = prefix.size();
  auto with_header = [&](auto mutate) {
    HeaderFields h;
    mutate(h);
    return file_header(h) + enc1;
  };
  ScanFields next_scan;
  next_scan.id = 11;
  next_scan.t = 2000;

  struct Case {
    const char* name;
    std::string bytes;
    std::string record;  // "record N at byte OFF"
    std::string field;
  };
  auto rec = [](int n, std::size_t off) {
    return "record " + std::to_string(n) + " at byte " + std::to_string(off);
  };
  std::vector<Case> cases;
  {
    std::string b = head;
    b[3] = 'X';
    cases.push_back({"magic", b, rec(0, 0), "magic"});
  }
  cases.push_back({"short file", "CSNO", rec(0, 0), "magic"});
  cases.push_back({"version", file_header(good_header, 2), rec(0, 0), "version"});
  {
    std::string b = head;
    b[20] ^= 1;
    cases.push_back({"header crc", b, rec(0, 0), "header crc"});
  }
  {
    std::string b = head;
    const std::uint32_t big = 1u << 30;
    std::memcpy(&b[12], &big, 4);
    cases.push_back({"header length", b, rec(0, 0), "header length"});
  }
  cases.push_back({"cut header", head.substr(0, head.size() - 1), rec(0, 0), "header"});
  cases.push_back({"mirror_hz zero", with_header([](HeaderFields& h) { h.mirror_hz = 0; }),
                   rec(0, 0), "mirror_hz"});
  cases.push_back({"mirror_hz nan",
                   with_header([](HeaderFields& h) { h.mirror_hz = std::nan(""); }), rec(0, 0),
                   "mirror_hz"});
  cases.push_back({"max range", with_header([](HeaderFields& h) { h.max_range = -1; }), rec(0, 0),
                   "max_range_m"});
  cases.push_back({"mount inf", with_header([](HeaderFields& h) {
                     h.mount[4] = std::numeric_limits<double>::infinity();
                   }),
                   rec(0, 0), "mount pitch"});
  cases.push_back(
      {"header mode", with_header([](HeaderFields& h) { h.mode = 2; }), rec(0, 0), "mode"});
  cases.push_back({"header reserved", with_header([](HeaderFields& h) { h.reserved = 1; }),
                   rec(0, 0), "header reserved"});
  cases.push_back({"description length",
                   with_header([](HeaderFields& h) { h.desc_len_delta = -1; }), rec(0, 0),
                   "description length"});
  cases.push_back({"type", prefix + frame(3, encoder_payload(200, 1)), rec(3, at3), "type"});
  cases.push_back({"flags", prefix + frame(2, encoder_payload(200, 1), 1), rec(3, at3), "flags"});
  cases.push_back(
      {"reserved", prefix + frame(2, encoder_payload(200, 1), 0, 9), rec(3, at3), "reserved"});
  {
    Bytes b;
    b.u8(1).u8(0).u16(0).u32(70000);
    cases.push_back({"huge length", prefix + b.s + std::string(100, '\0'), rec(3, at3), "length"});
  }
  cases.push_back(
      {"encoder length", prefix + frame(2, encoder_payload(200, 1) + "x"), rec(3, at3), "length"});
  cases.push_back(
      {"scan length short", prefix + frame(1, std::string(10, '\0')), rec(3, at3), "length"});
  {
    std::string f = frame(2, encoder_payload(200, 1));
    f[f.size() - 6] ^= 0x40;  // inside the payload
    cases.push_back({"record crc", prefix + f, rec(3, at3), "crc"});
  }
  {
    ScanFields s = next_scan;
    s.mode = 3;
    cases.push_back({"scan mode", prefix + frame(1, scan_payload(s)), rec(3, at3), "mode"});
    s.mode = 4;
    cases.push_back({"scan mode vs header", prefix + frame(1, scan_payload(s)), rec(3, at3),
                     "differs from the header"});
  }
  {
    ScanFields s = next_scan;
    s.interleave = 1;
    s.count = 180;
    cases.push_back({"interleave", prefix + frame(1, scan_payload(s)), rec(3, at3), "interleave"});
  }
  {
    ScanFields s = next_scan;
    s.unit = 5;
    cases.push_back({"unit", prefix + frame(1, scan_payload(s)), rec(3, at3), "range_unit_mm"});
  }
  {
    ScanFields s = next_scan;
    s.reserved = 1;
    cases.push_back(
        {"scan reserved", prefix + frame(1, scan_payload(s)), rec(3, at3), "scan reserved"});
  }
  {
    ScanFields s = next_scan;
    s.count = 180;
    cases.push_back({"beam count", prefix + frame(1, scan_payload(s)), rec(3, at3), "count"});
  }
  {
    ScanFields s = next_scan;
    s.count_field_delta = 1;
    cases.push_back({"count vs length", prefix + frame(1, scan_payload(s)), rec(3, at3), "length"});
  }
  {
    ScanFields s = next_scan;
    s.id = 10;
    cases.push_back(
        {"scan id repeats", prefix + frame(1, scan_payload(s)), rec(3, at3), "scan_id"});
  }
  {
    ScanFields s = next_scan;
    s.t = 999;
    cases.push_back({"scan time", prefix + frame(1, scan_payload(s)), rec(3, at3), "host_time_ns"});
  }
  cases.push_back(
      {"encoder time", prefix + frame(2, encoder_payload(99, 1)), rec(3, at3), "host_time_ns"});
  cases.push_back(
      {"voltage", prefix + frame(2, encoder_payload(200, std::nan(""))), rec(3, at3), "voltage"});
  cases.push_back(
      {"voltage inf",
       prefix + frame(2, encoder_payload(200, -std::numeric_limits<double>::infinity())),
       rec(3, at3), "voltage"});
  // A later record after a good one: the numbering goes on.
  cases.push_back({"record 4", prefix + frame(2, encoder_payload(200, 1)) + frame(7, ""),
                   rec(4, at3 + 28), "type"});

  // The valid prefix itself parses, so every error below is the record under test.
  ASSERT_EQ(error_of(prefix, true), "");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string e = error_of(c.bytes);
    EXPECT_EQ(e.rfind("log.bin: ", 0), 0u) << e;
    EXPECT_NE(e.find(c.record + ": "), std::string::npos) << e;
    EXPECT_NE(e.find(c.field), std::string::npos) << e;
  }
}

TEST(RawLogFormat, TruncationAtEveryByteOffset) {
  const cl::RawLog log = make_log(11, 7, cl::AngularMode::kQuarterInterleaved);
  const std::string bytes = cl::encode_raw_log(log);
  ASSERT_LT(bytes.size(), 8000u);
  const std::vector<std::size_t> off = record_offsets(bytes);
  const std::size_t header_end = off[1];
  for (std::size_t cut = 0; cut <= bytes.size(); ++cut) {
    SCOPED_TRACE(cut);
    const std::string part = bytes.substr(0, cut);
    if (cut < header_end) {
      EXPECT_THROW(cl::parse_raw_log(part, "cut"), cl::RawLogError);
      continue;
    }
    // Complete records in the prefix.
    std::size_t complete = 0;
    while (complete + 2 < off.size() && off[complete + 2] <= cut) ++complete;
    const std::size_t boundary = off[complete + 1];
    cl::RawLogReadStats st;
    cl::RawLog back;
    ASSERT_NO_THROW(back = cl::parse_raw_log(part, "cut", &st));
    EXPECT_EQ(st.records, complete);
    EXPECT_EQ(st.truncated_tail_bytes, cut - boundary);
    EXPECT_EQ(back.scans.size() + back.encoder.size(), complete);
    for (std::size_t i = 0; i < back.scans.size(); ++i)
      EXPECT_EQ(back.scans[i].ranges, log.scans[i].ranges);
    for (std::size_t i = 0; i < back.encoder.size(); ++i)
      EXPECT_EQ(back.encoder[i].voltage, log.encoder[i].voltage);
    if (cut != boundary) {
      const std::string e = error_of(part, true);
      EXPECT_NE(
          e.find("record " + std::to_string(complete + 1) + " at byte " + std::to_string(boundary)),
          std::string::npos)
          << e;
      EXPECT_NE(e.find("truncated"), std::string::npos) << e;
    } else {
      EXPECT_EQ(error_of(part, true), "");
    }
  }
}

TEST(RawLogFormat, CrcFlipInTheMiddleIsAnError) {
  const cl::RawLog log = make_log(12, 10, cl::AngularMode::kOneDegree);
  const std::string bytes = cl::encode_raw_log(log);
  const std::vector<std::size_t> off = record_offsets(bytes);
  const std::size_t r = (off.size() - 1) / 2;  // a record in the middle
  std::string bad = bytes;
  bad[off[r] + 8 + 5] ^= 0x01;  // a payload byte (of either record type)
  const std::string e = error_of(bad);
  EXPECT_NE(e.find("record " + std::to_string(r) + " at byte " + std::to_string(off[r]) + ": crc"),
            std::string::npos)
      << e;
}

TEST(RawLogFormat, AnySingleByteCorruptionIsDetected) {
  // Flip each byte: the reader must throw, or (a length field now pointing past the end)
  // report a truncated tail with fewer records; never return the log as if nothing happened.
  const cl::RawLog log = make_log(13, 3, cl::AngularMode::kQuarterInterleaved);
  const std::string bytes = cl::encode_raw_log(log);
  const std::size_t total = log.scans.size() + log.encoder.size();
  std::mt19937_64 rng(13);
  std::uniform_int_distribution<int> mask(1, 255);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string bad = bytes;
    bad[i] = static_cast<char>(bad[i] ^ mask(rng));
    try {
      cl::RawLogReadStats st;
      cl::parse_raw_log(bad, "flip", &st);
      EXPECT_GT(st.truncated_tail_bytes, 0u) << "byte " << i;
      EXPECT_LT(st.records, total) << "byte " << i;
    } catch (const cl::RawLogError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("flip: record ", 0), 0u) << e.what();
    }
  }
}

TEST(RawLogFormat, ValidateAndEncodeRejectInconsistentLogs) {
  struct Case {
    const char* name;
    std::function<void(cl::RawLog&)> mutate;
    std::string expect;
  } cases[] = {
      {"mirror", [](cl::RawLog& l) { l.header.mirror_hz = -1; }, "header: mirror_hz"},
      {"range", [](cl::RawLog& l) { l.header.max_range_m = std::nan(""); }, "header: max_range_m"},
      {"mount",
       [](cl::RawLog& l) { l.header.mount_xyz_m[0] = std::numeric_limits<double>::infinity(); },
       "header: mount x"},
      {"header mode", [](cl::RawLog& l) { l.header.mode = static_cast<cl::AngularMode>(3); },
       "header: mode"},
      {"description", [](cl::RawLog& l) { l.header.description.assign(70000, 'x'); },
       "header: description"},
      {"scan mode", [](cl::RawLog& l) { l.scans[2].mode = cl::AngularMode::kOneDegree; },
       "scan 2: mode"},
      {"interleave", [](cl::RawLog& l) { l.scans[1].interleave = 4; }, "scan 1: interleave"},
      {"unit", [](cl::RawLog& l) { l.scans[3].range_unit_mm = 100; }, "scan 3: range_unit_mm"},
      {"count", [](cl::RawLog& l) { l.scans[0].ranges.pop_back(); }, "scan 0: count"},
      {"id", [](cl::RawLog& l) { l.scans[4].scan_id = l.scans[3].scan_id; }, "scan 4: scan_id"},
      {"scan time", [](cl::RawLog& l) { l.scans[4].host_time_ns = l.scans[3].host_time_ns - 1; },
       "scan 4: host_time_ns"},
      {"encoder time",
       [](cl::RawLog& l) { l.encoder[5].host_time_ns = l.encoder[4].host_time_ns - 1; },
       "encoder sample 5: host_time_ns"},
      {"voltage", [](cl::RawLog& l) { l.encoder[0].voltage = std::nan(""); },
       "encoder sample 0: voltage"},
  };
  const cl::RawLog good = make_log(14, 8, cl::AngularMode::kQuarterInterleaved);
  ASSERT_EQ(cl::validate(good), "");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    cl::RawLog bad = good;
    c.mutate(bad);
    const std::string why = cl::validate(bad);
    EXPECT_EQ(why.rfind(c.expect, 0), 0u) << why;
    EXPECT_THROW(cl::encode_raw_log(bad), std::invalid_argument);
  }
  // Equal host times within a stream are allowed.
  cl::RawLog ties = good;
  ties.scans[1].host_time_ns = ties.scans[0].host_time_ns;
  ties.encoder[1].host_time_ns = ties.encoder[0].host_time_ns;
  EXPECT_EQ(cl::validate(ties), "");
  expect_equal(ties, cl::parse_raw_log(cl::encode_raw_log(ties), "ties"));
}

TEST(RawLogFile, ReadMissingFileNamesThePath) {
  chronoscan::testing::TempDir dir("rawlog");
  try {
    cl::read_raw_log(dir.file("missing.bin"));
    FAIL() << "no error";
  } catch (const cl::RawLogError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.bin"), std::string::npos) << e.what();
  }
}

TEST(RawLogFile, WriterOutputReadsBackAfterEveryFlush) {
  chronoscan::testing::TempDir dir("rawlog");
  const std::string path = dir.file("log.bin");
  const cl::RawLog log = make_log(21, 30, cl::AngularMode::kQuarterInterleaved);
  cl::RawLogWriter w(path, log.header);
  // The header alone is a valid, empty log.
  cl::RawLogReadStats st;
  EXPECT_EQ(cl::read_raw_log(path, &st, true).scans.size(), 0u);
  cl::RawLog expected;
  expected.header = log.header;
  // Append in arrival order, as encode_raw_log orders them.
  std::size_t i = 0, j = 0, n = 0;
  while (i < log.scans.size() || j < log.encoder.size()) {
    if (j < log.encoder.size() &&
        (i == log.scans.size() || log.encoder[j].host_time_ns <= log.scans[i].host_time_ns)) {
      w.append(log.encoder[j]);
      expected.encoder.push_back(log.encoder[j++]);
    } else {
      w.append(log.scans[i]);
      expected.scans.push_back(log.scans[i++]);
    }
    if (++n % 7 == 0) {
      w.flush();
      SCOPED_TRACE(n);
      expect_equal(expected, cl::read_raw_log(path, &st, true));
    }
  }
  w.flush();
  expect_equal(log, cl::read_raw_log(path, nullptr, true));
  w.close();
  EXPECT_EQ(chronoscan::common::read_file(path), cl::encode_raw_log(log));
  w.close();  // a second close is harmless
  EXPECT_THROW(w.append(log.encoder[0]), cl::RawLogError);
}

TEST(RawLogFile, WriterRejectsBadRecordsAndCarriesOn) {
  chronoscan::testing::TempDir dir("rawlog");
  const std::string path = dir.file("log.bin");
  const cl::RawLog log = make_log(22, 4, cl::AngularMode::kOneDegree);
  {
    cl::RawLogWriter w(path, log.header);
    w.append(log.scans[0]);
    w.append(log.encoder[0]);
    cl::ScanRecord again = log.scans[0];
    EXPECT_THROW(w.append(again), std::invalid_argument);  // ID does not increase
    cl::ScanRecord wrong_mode = log.scans[1];
    wrong_mode.mode = cl::AngularMode::kQuarterInterleaved;
    EXPECT_THROW(w.append(wrong_mode), std::invalid_argument);
    cl::ScanRecord short_scan = log.scans[1];
    short_scan.ranges.resize(10);
    EXPECT_THROW(w.append(short_scan), std::invalid_argument);
    cl::EncoderSample back_in_time = log.encoder[0];
    back_in_time.host_time_ns -= 1;
    EXPECT_THROW(w.append(back_in_time), std::invalid_argument);
    EXPECT_THROW(w.append(cl::EncoderSample{log.encoder[1].host_time_ns, std::nan("")}),
                 std::invalid_argument);
    w.append(log.scans[1]);
    w.append(log.encoder[1]);
    // destructor closes
  }
  const cl::RawLog back = cl::read_raw_log(path, nullptr, true);
  ASSERT_EQ(back.scans.size(), 2u);
  ASSERT_EQ(back.encoder.size(), 2u);
  EXPECT_EQ(back.scans[1].ranges, log.scans[1].ranges);
  EXPECT_EQ(back.encoder[1].voltage, log.encoder[1].voltage);
}

TEST(RawLogFile, WriterBeyondItsBufferAndBadPaths) {
  chronoscan::testing::TempDir dir("rawlog");
  const std::string path = dir.file("big.bin");
  const cl::RawLog log = make_log(23, 600, cl::AngularMode::kQuarterInterleaved, 10);  // ~240 KB
  {
    cl::RawLogWriter w(path, log.header);
    for (const auto& s : log.scans) w.append(s);
    for (const auto& e : log.encoder) w.append(e);  // streams are independent
    w.flush();
    const cl::RawLog back = cl::read_raw_log(path, nullptr, true);
    EXPECT_EQ(back.scans.size(), log.scans.size());
    EXPECT_EQ(back.encoder.size(), log.encoder.size());
    w.close();
  }
  try {
    cl::RawLogWriter w(dir.file("no/such/dir/x.bin"), log.header);
    FAIL() << "no error";
  } catch (const cl::RawLogError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/dir/x.bin"), std::string::npos) << e.what();
  }
  cl::SensorHeader bad = log.header;
  bad.mirror_hz = 0;
  EXPECT_THROW(cl::RawLogWriter(dir.file("bad.bin"), bad), std::invalid_argument);
}
