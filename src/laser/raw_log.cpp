// The raw log's binary format (docs/laser-formats.md, "Raw log"): validation, the reader,
// the encoder, the appending writer, and the table-driven CRC-32 they share.
#include "chronoscan/laser/raw_log.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/os_error.hpp"
#include "text_util.hpp"

namespace chronoscan::laser {
namespace {

using detail::num;
using detail::quote;
using detail::trim;

constexpr char kMagic[8] = {'C', 'S', 'N', 'O', 'D', 'L', 'O', 'G'};
constexpr std::uint8_t kTypeScan = 1;
constexpr std::uint8_t kTypeEncoder = 2;
/// Header payload without the description: mirror_hz, mode + 3 reserved, max_range, 6 mount
/// values, description length.
constexpr std::size_t kHeaderFixed = 8 + 4 + 8 + 6 * 8 + 2;
constexpr std::size_t kMaxDescription = 65535;
constexpr std::size_t kMaxHeaderPayload = kHeaderFixed + kMaxDescription;
/// Bytes before the header payload: magic, version, payload length.
constexpr std::size_t kFileHead = 8 + 4 + 4;
/// A record's frame: type, flags, reserved u16, payload length, then payload and CRC.
constexpr std::size_t kFrameHead = 8;
constexpr std::size_t kFrameTail = 4;
constexpr std::size_t kMaxRecordPayload = 65536;
/// Scan payload without the ranges: id, time, mode, interleave, unit, reserved, count.
constexpr std::size_t kScanFixed = 4 + 8 + 4 + 2;
constexpr std::size_t kEncoderPayload = 8 + 8;
/// The writer pushes its buffer to the kernel once it holds this much.
constexpr std::size_t kWriterBuffer = 64 * 1024;

// --- CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib's crc32()) ---------------

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

std::uint32_t crc32(const char* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i)
    c = kCrcTable[(c ^ static_cast<std::uint8_t>(data[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

// --- little-endian encoding -------------------------------------------------------------

void put_u8(std::string& out, std::uint8_t v) { out.push_back(static_cast<char>(v)); }
void put_u16(std::string& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void put_i64(std::string& out, std::int64_t v) { put_u64(out, static_cast<std::uint64_t>(v)); }
void put_f64(std::string& out, double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  put_u64(out, u);
}

std::uint64_t get_le(const char* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(p[i]);
  return v;
}
std::uint16_t get_u16(const char* p) { return static_cast<std::uint16_t>(get_le(p, 2)); }
std::uint32_t get_u32(const char* p) { return static_cast<std::uint32_t>(get_le(p, 4)); }
std::int64_t get_i64(const char* p) { return static_cast<std::int64_t>(get_le(p, 8)); }
double get_f64(const char* p) {
  const std::uint64_t u = get_le(p, 8);
  double v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

std::string hex32(std::uint32_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s = "0x";
  for (int i = 7; i >= 0; --i) s += digits[(v >> (4 * i)) & 0xFu];
  return s;
}

// --- the rules shared by validate(), the reader and the writer -----------------------------

bool valid_mode(std::uint8_t m) {
  return m == static_cast<std::uint8_t>(AngularMode::kOneDegree) ||
         m == static_cast<std::uint8_t>(AngularMode::kQuarterInterleaved);
}

/// Empty if the header can be written; else "field: problem".
std::string check_header(const SensorHeader& h) {
  if (!std::isfinite(h.mirror_hz) || h.mirror_hz <= 0)
    return "mirror_hz: " + num(h.mirror_hz) + " is not a positive finite number";
  if (!valid_mode(static_cast<std::uint8_t>(h.mode)))
    return "mode: " + std::to_string(static_cast<unsigned>(h.mode)) + " is not 1 or 4";
  if (!std::isfinite(h.max_range_m) || h.max_range_m <= 0)
    return "max_range_m: " + num(h.max_range_m) + " is not a positive finite number";
  static const char* names[6] = {"mount x",    "mount y",     "mount z",
                                 "mount roll", "mount pitch", "mount yaw"};
  for (int i = 0; i < 6; ++i) {
    const double v = i < 3 ? h.mount_xyz_m[i] : h.mount_rpy_deg[i - 3];
    if (!std::isfinite(v)) return std::string(names[i]) + ": " + num(v) + " is not finite";
  }
  if (h.description.size() > kMaxDescription)
    return "description: " + std::to_string(h.description.size()) + " bytes (at most 65535)";
  return {};
}

/// Empty if the scan on its own is consistent with a log of mode `header_mode`.
std::string check_scan_fields(const ScanRecord& s, AngularMode header_mode) {
  const auto mode = static_cast<std::uint8_t>(s.mode);
  if (!valid_mode(mode)) return "mode: " + std::to_string(mode) + " is not 1 or 4";
  if (s.mode != header_mode)
    return "mode: " + std::to_string(mode) + " differs from the header's mode " +
           std::to_string(static_cast<unsigned>(header_mode));
  if (s.interleave >= mode)
    return "interleave: " + std::to_string(s.interleave) + " out of range for mode " +
           std::to_string(mode);
  if (s.range_unit_mm != 1 && s.range_unit_mm != 10)
    return "range_unit_mm: " + std::to_string(s.range_unit_mm) + " is not 1 or 10";
  const std::size_t expected = expected_beam_count(s.mode, s.interleave);
  if (s.ranges.size() != expected)
    return "count: " + std::to_string(s.ranges.size()) + " beams, expected " +
           std::to_string(expected);
  return {};
}

/// The ordering state of the two streams, shared by validate(), the reader and the writer.
struct StreamState {
  bool have_scan = false;
  std::uint32_t last_scan_id = 0;
  std::int64_t last_scan_time = 0;
  bool have_encoder = false;
  std::int64_t last_encoder_time = 0;

  /// Empty if `s` may follow the scans seen so far.
  std::string check(const ScanRecord& s) const {
    if (have_scan && s.scan_id <= last_scan_id)
      return "scan_id: " + std::to_string(s.scan_id) + " does not increase (previous " +
             std::to_string(last_scan_id) + ")";
    if (have_scan && s.host_time_ns < last_scan_time)
      return "host_time_ns: " + std::to_string(s.host_time_ns) +
             " goes backwards (previous scan at " + std::to_string(last_scan_time) + ")";
    return {};
  }
  std::string check(const EncoderSample& e) const {
    if (!std::isfinite(e.voltage)) return "voltage: " + num(e.voltage) + " is not finite";
    if (have_encoder && e.host_time_ns < last_encoder_time)
      return "host_time_ns: " + std::to_string(e.host_time_ns) +
             " goes backwards (previous encoder sample at " + std::to_string(last_encoder_time) +
             ")";
    return {};
  }
  void accept(const ScanRecord& s) {
    have_scan = true;
    last_scan_id = s.scan_id;
    last_scan_time = s.host_time_ns;
  }
  void accept(const EncoderSample& e) {
    have_encoder = true;
    last_encoder_time = e.host_time_ns;
  }
};

// --- encoding -------------------------------------------------------------------------

void append_header(std::string& out, const SensorHeader& h) {
  std::string p;
  p.reserve(kHeaderFixed + h.description.size());
  put_f64(p, h.mirror_hz);
  put_u8(p, static_cast<std::uint8_t>(h.mode));
  put_u8(p, 0);
  put_u8(p, 0);
  put_u8(p, 0);
  put_f64(p, h.max_range_m);
  for (double v : h.mount_xyz_m) put_f64(p, v);
  for (double v : h.mount_rpy_deg) put_f64(p, v);
  put_u16(p, static_cast<std::uint16_t>(h.description.size()));
  p += h.description;
  out.append(kMagic, sizeof kMagic);
  put_u32(out, kRawLogVersion);
  put_u32(out, static_cast<std::uint32_t>(p.size()));
  out += p;
  put_u32(out, crc32(p.data(), p.size()));
}

void append_frame(std::string& out, std::uint8_t type, const std::string& payload) {
  const std::size_t start = out.size();
  put_u8(out, type);
  put_u8(out, 0);
  put_u16(out, 0);
  put_u32(out, static_cast<std::uint32_t>(payload.size()));
  out += payload;
  put_u32(out, crc32(out.data() + start, out.size() - start));
}

void append_record(std::string& out, const ScanRecord& s) {
  std::string p;
  p.reserve(kScanFixed + 2 * s.ranges.size());
  put_u32(p, s.scan_id);
  put_i64(p, s.host_time_ns);
  put_u8(p, static_cast<std::uint8_t>(s.mode));
  put_u8(p, s.interleave);
  put_u8(p, s.range_unit_mm);
  put_u8(p, 0);
  put_u16(p, static_cast<std::uint16_t>(s.ranges.size()));
  for (std::uint16_t r : s.ranges) put_u16(p, r);
  append_frame(out, kTypeScan, p);
}

void append_record(std::string& out, const EncoderSample& e) {
  std::string p;
  p.reserve(kEncoderPayload);
  put_i64(p, e.host_time_ns);
  put_f64(p, e.voltage);
  append_frame(out, kTypeEncoder, p);
}

// --- decoding -------------------------------------------------------------------------

class Reader {
 public:
  Reader(std::string_view bytes, std::string_view source, bool strict)
      : b_(bytes), source_(source), strict_(strict) {}

  RawLog run(RawLogReadStats* stats) {
    RawLog log;
    std::size_t pos = read_header(log.header);
    StreamState state;
    std::size_t record = 0;
    RawLogReadStats st;
    while (pos < b_.size()) {
      ++record;
      const std::size_t left = b_.size() - pos;
      const char* p = b_.data() + pos;
      // Check whatever part of the frame head is present before deciding it is a cut tail.
      if (left >= 1 && p[0] != static_cast<char>(kTypeScan) &&
          p[0] != static_cast<char>(kTypeEncoder))
        fail(record, pos, "type",
             std::to_string(static_cast<std::uint8_t>(p[0])) + " is not 1 (scan) or 2 (encoder)");
      if (left >= 2 && p[1] != 0)
        fail(record, pos, "flags",
             std::to_string(static_cast<std::uint8_t>(p[1])) + " (must be 0)");
      if (left >= 4 && get_u16(p + 2) != 0)
        fail(record, pos, "reserved", std::to_string(get_u16(p + 2)) + " (must be 0)");
      if (left < kFrameHead) {
        truncated(record, pos, left, &st);
        break;
      }
      const std::uint8_t type = static_cast<std::uint8_t>(p[0]);
      const std::uint32_t len = get_u32(p + 4);
      if (len > kMaxRecordPayload)
        fail(record, pos, "length",
             std::to_string(len) + " bytes exceeds the maximum " +
                 std::to_string(kMaxRecordPayload));
      if (type == kTypeEncoder && len != kEncoderPayload)
        fail(record, pos, "length",
             std::to_string(len) + " bytes for an encoder record (must be " +
                 std::to_string(kEncoderPayload) + ")");
      if (type == kTypeScan && len < kScanFixed)
        fail(record, pos, "length",
             std::to_string(len) + " bytes for a scan record (at least " +
                 std::to_string(kScanFixed) + ")");
      const std::size_t frame = kFrameHead + len + kFrameTail;
      if (left < frame) {
        truncated(record, pos, left, &st);
        break;
      }
      const std::uint32_t stored = get_u32(p + kFrameHead + len);
      const std::uint32_t computed = crc32(p, kFrameHead + len);
      if (stored != computed)
        fail(record, pos, "crc", "stored " + hex32(stored) + ", computed " + hex32(computed));
      const char* q = p + kFrameHead;
      if (type == kTypeScan) {
        ScanRecord s;
        s.scan_id = get_u32(q);
        s.host_time_ns = get_i64(q + 4);
        const std::uint8_t mode = static_cast<std::uint8_t>(q[12]);
        s.interleave = static_cast<std::uint8_t>(q[13]);
        s.range_unit_mm = static_cast<std::uint8_t>(q[14]);
        const std::uint8_t reserved = static_cast<std::uint8_t>(q[15]);
        const std::uint16_t count = get_u16(q + 16);
        if (!valid_mode(mode)) fail(record, pos, "mode", std::to_string(mode) + " is not 1 or 4");
        s.mode = static_cast<AngularMode>(mode);
        if (reserved != 0)
          fail(record, pos, "scan reserved", std::to_string(reserved) + " (must be 0)");
        if (len != kScanFixed + 2 * std::size_t{count})
          fail(record, pos, "length",
               std::to_string(len) + " bytes does not match count " + std::to_string(count) +
                   " (expected " + std::to_string(kScanFixed + 2 * std::size_t{count}) + ")");
        // The count is now known to be backed by bytes in the record: allocate.
        s.ranges.resize(count);
        for (std::size_t i = 0; i < count; ++i) s.ranges[i] = get_u16(q + kScanFixed + 2 * i);
        std::string why = check_scan_fields(s, log.header.mode);
        if (why.empty()) why = state.check(s);
        if (!why.empty()) fail(record, pos, why);
        state.accept(s);
        log.scans.push_back(std::move(s));
      } else {
        EncoderSample e;
        e.host_time_ns = get_i64(q);
        e.voltage = get_f64(q + 8);
        const std::string why = state.check(e);
        if (!why.empty()) fail(record, pos, why);
        state.accept(e);
        log.encoder.push_back(e);
      }
      ++st.records;
      pos += frame;
    }
    st.dropped_scans = count_dropped_scans(log);
    if (stats) *stats = st;
    return log;
  }

 private:
  [[noreturn]] void fail(std::size_t record, std::size_t offset, const std::string& field,
                         const std::string& what) const {
    fail(record, offset, field + ": " + what);
  }
  [[noreturn]] void fail(std::size_t record, std::size_t offset, const std::string& what) const {
    std::string m(source_);
    m += ": record " + std::to_string(record) + " at byte " + std::to_string(offset) + ": " + what;
    throw RawLogError(m);
  }

  void truncated(std::size_t record, std::size_t pos, std::size_t left, RawLogReadStats* st) {
    if (strict_)
      fail(record, pos, "frame",
           "truncated: " + std::to_string(left) + " bytes left at the end of the file");
    st->truncated_tail_bytes = left;
  }

  std::size_t read_header(SensorHeader& h) const {
    const std::size_t n = b_.size();
    const char* p = b_.data();
    if (n < sizeof kMagic)
      fail(0, 0, "magic", "file of " + std::to_string(n) + " bytes is too short for a header");
    if (std::memcmp(p, kMagic, sizeof kMagic) != 0)
      fail(0, 0, "magic", "not a chronoscan nodding-laser log (expected \"CSNODLOG\")");
    if (n < kFileHead) fail(0, 0, "header", "truncated file header");
    const std::uint32_t version = get_u32(p + 8);
    if (version != kRawLogVersion)
      fail(0, 0, "version",
           "unsupported version " + std::to_string(version) + " (expected " +
               std::to_string(kRawLogVersion) + ")");
    const std::uint32_t len = get_u32(p + 12);
    if (len < kHeaderFixed || len > kMaxHeaderPayload)
      fail(0, 0, "header length",
           std::to_string(len) + " bytes (must be " + std::to_string(kHeaderFixed) + ".." +
               std::to_string(kMaxHeaderPayload) + ")");
    if (n - kFileHead < std::size_t{len} + kFrameTail)
      fail(0, 0, "header", "truncated file header (" + std::to_string(n) + " bytes in the file)");
    const char* q = p + kFileHead;
    const std::uint32_t stored = get_u32(q + len);
    const std::uint32_t computed = crc32(q, len);
    if (stored != computed)
      fail(0, 0, "header crc", "stored " + hex32(stored) + ", computed " + hex32(computed));
    h.mirror_hz = get_f64(q);
    const std::uint8_t mode = static_cast<std::uint8_t>(q[8]);
    if (!valid_mode(mode)) fail(0, 0, "mode", std::to_string(mode) + " is not 1 or 4");
    h.mode = static_cast<AngularMode>(mode);
    if (q[9] != 0 || q[10] != 0 || q[11] != 0) fail(0, 0, "header reserved", "must be 0");
    h.max_range_m = get_f64(q + 12);
    for (int i = 0; i < 3; ++i) h.mount_xyz_m[i] = get_f64(q + 20 + 8 * i);
    for (int i = 0; i < 3; ++i) h.mount_rpy_deg[i] = get_f64(q + 44 + 8 * i);
    const std::uint16_t desc = get_u16(q + 68);
    if (std::size_t{len} != kHeaderFixed + desc)
      fail(0, 0, "description length",
           std::to_string(desc) + " bytes does not match the header length " + std::to_string(len));
    h.description.assign(q + kHeaderFixed, desc);
    const std::string why = check_header(h);
    if (!why.empty()) fail(0, 0, why);
    return kFileHead + len + kFrameTail;
  }

  std::string_view b_;
  std::string_view source_;
  bool strict_;
};

}  // namespace

std::size_t expected_beam_count(AngularMode mode, std::uint8_t interleave) {
  const auto m = static_cast<std::uint8_t>(mode);
  if (!valid_mode(m) || interleave >= m) return 0;  // no such scan
  return interleave == 0 ? 181 : 180;
}

std::string validate(const RawLog& log) {
  std::string why = check_header(log.header);
  if (!why.empty()) return "header: " + why;
  StreamState state;
  for (std::size_t i = 0; i < log.scans.size(); ++i) {
    const ScanRecord& s = log.scans[i];
    why = check_scan_fields(s, log.header.mode);
    if (why.empty()) why = state.check(s);
    if (!why.empty()) return "scan " + std::to_string(i) + ": " + why;
    state.accept(s);
  }
  for (std::size_t i = 0; i < log.encoder.size(); ++i) {
    why = state.check(log.encoder[i]);
    if (!why.empty()) return "encoder sample " + std::to_string(i) + ": " + why;
    state.accept(log.encoder[i]);
  }
  return {};
}

RawLog parse_raw_log(std::string_view bytes, std::string_view source_name, RawLogReadStats* stats,
                     bool strict) {
  return Reader(bytes, source_name, strict).run(stats);
}

RawLog read_raw_log(const std::string& path, RawLogReadStats* stats, bool strict) {
  std::string bytes;
  try {
    bytes = common::read_file(path);
  } catch (const std::runtime_error& e) {
    throw RawLogError(e.what());
  }
  return parse_raw_log(bytes, path, stats, strict);
}

std::string encode_raw_log(const RawLog& log) {
  const std::string why = validate(log);
  if (!why.empty()) throw std::invalid_argument("encode_raw_log: " + why);
  std::string out;
  out.reserve(kFileHead + kHeaderFixed + log.header.description.size() + kFrameTail +
              log.scans.size() * (kFrameHead + kScanFixed + 2 * 181 + kFrameTail) +
              log.encoder.size() * (kFrameHead + kEncoderPayload + kFrameTail));
  append_header(out, log.header);
  std::size_t i = 0, j = 0;
  while (i < log.scans.size() || j < log.encoder.size()) {
    if (j < log.encoder.size() &&
        (i == log.scans.size() || log.encoder[j].host_time_ns <= log.scans[i].host_time_ns))
      append_record(out, log.encoder[j++]);
    else
      append_record(out, log.scans[i++]);
  }
  return out;
}

std::size_t count_dropped_scans(const RawLog& log) {
  std::size_t dropped = 0;
  for (std::size_t i = 1; i < log.scans.size(); ++i) {
    const std::uint32_t a = log.scans[i - 1].scan_id, b = log.scans[i].scan_id;
    if (b > a) dropped += static_cast<std::size_t>(b - a - 1);
  }
  return dropped;
}

// --- RawLogWriter ---------------------------------------------------------------------

struct RawLogWriter::Impl {
  std::string path;
  int fd = -1;
  AngularMode mode = AngularMode::kOneDegree;
  std::string buffer;
  StreamState state;

  [[noreturn]] void io_fail(const char* what, int err) const {
    throw RawLogError(path + ": " + what + ": " + common::os_error(err));
  }

  void require_open() const {
    if (fd < 0) throw RawLogError(path + ": the writer is closed");
  }

  /// Writes the whole buffer; on an error keeps the part not yet written, so that a retry
  /// continues exactly where the file ends.
  void drain() {
    std::size_t done = 0;
    while (done < buffer.size()) {
      const ssize_t n = ::write(fd, buffer.data() + done, buffer.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        buffer.erase(0, done);
        io_fail("write", err);
      }
      done += static_cast<std::size_t>(n);
    }
    buffer.clear();
  }
};

RawLogWriter::RawLogWriter(const std::string& path, const SensorHeader& header)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  const std::string why = check_header(header);
  if (!why.empty()) throw std::invalid_argument(path + ": header: " + why);
  impl_->mode = header.mode;
  impl_->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (impl_->fd < 0) impl_->io_fail("cannot create", errno);
  append_header(impl_->buffer, header);
  try {
    impl_->drain();
  } catch (...) {
    ::close(impl_->fd);
    impl_->fd = -1;
    throw;
  }
}

RawLogWriter::~RawLogWriter() {
  try {
    close();
  } catch (...) {
    // Documented: errors on this path are swallowed; close() reports them.
  }
}

void RawLogWriter::append(const ScanRecord& scan) {
  impl_->require_open();
  std::string why = check_scan_fields(scan, impl_->mode);
  if (why.empty()) why = impl_->state.check(scan);
  if (!why.empty()) throw std::invalid_argument(impl_->path + ": scan: " + why);
  append_record(impl_->buffer, scan);
  impl_->state.accept(scan);
  if (impl_->buffer.size() >= kWriterBuffer) impl_->drain();
}

void RawLogWriter::append(const EncoderSample& sample) {
  impl_->require_open();
  const std::string why = impl_->state.check(sample);
  if (!why.empty()) throw std::invalid_argument(impl_->path + ": encoder sample: " + why);
  append_record(impl_->buffer, sample);
  impl_->state.accept(sample);
  if (impl_->buffer.size() >= kWriterBuffer) impl_->drain();
}

void RawLogWriter::flush() {
  impl_->require_open();
  impl_->drain();
}

void RawLogWriter::close() {
  if (!impl_ || impl_->fd < 0) return;
  const int fd = impl_->fd;
  int err = 0;
  const char* what = nullptr;
  try {
    impl_->drain();
  } catch (...) {
    impl_->fd = -1;
    ::close(fd);
    throw;
  }
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
    err = errno;
    what = "fsync";
  }
  impl_->fd = -1;
  if (::close(fd) != 0 && what == nullptr) {
    err = errno;
    what = "close";
  }
  if (what) impl_->io_fail(what, err);
}

std::uint64_t capture_fingerprint(const RawLog& log) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  auto mix = [&h](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= (v >> (8 * i)) & 0xffu;
      h *= 0x100000001b3ULL;
    }
  };
  for (std::size_t i = 0; i < log.scans.size() && i < 16; ++i) {
    const ScanRecord& s = log.scans[i];
    mix(s.scan_id);
    mix(static_cast<std::uint64_t>(s.host_time_ns));
    for (std::uint16_t r : s.ranges) mix(r);
  }
  for (std::size_t i = 0; i < log.encoder.size() && i < 16; ++i) {
    mix(static_cast<std::uint64_t>(log.encoder[i].host_time_ns));
    std::uint64_t bits = 0;
    static_assert(sizeof(double) == sizeof(bits));
    std::memcpy(&bits, &log.encoder[i].voltage, sizeof bits);
    mix(bits);
  }
  return h == 0 ? 1 : h;
}

}  // namespace chronoscan::laser
