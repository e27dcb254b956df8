// Per-packet and per-read costs of the time service's defences (issue 13), side by side:
// a mapping read from a live writer against one whose writer died mid-update, the rate
// limiter's check, and the NTP MAC check per key type.
//
//   build/bin/chronoscan-bench-net
#include <benchmark/benchmark.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>

#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/ntp_auth.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/rate_limiter.hpp"
#include "chronoscan/net/shared_mapping.hpp"

namespace cn = chronoscan::net;
namespace fs = std::filesystem;

namespace {

// A private directory with a live mapping and a copy of it whose sequence is left odd (a
// writer killed in the middle of an update).
struct Mappings {
  fs::path dir;
  std::unique_ptr<cn::MappingPublisher> publisher;
  std::optional<cn::MappingReader> live, stuck;

  Mappings() {
    std::string templ = (fs::temp_directory_path() / "chronoscan-bench-XXXXXX").string();
    dir = ::mkdtemp(templ.data());
    publisher = std::make_unique<cn::MappingPublisher>((dir / "live.mapping").string());
    cn::MappingSnapshot s;
    s.valid = true;
    publisher->publish(s);
    std::ifstream in(dir / "live.mapping", std::ios::binary);
    std::string bytes{std::istreambuf_iterator<char>(in), {}};
    std::uint64_t sequence = 0;
    std::memcpy(&sequence, &bytes[48], 8);  // header word 6: the seqlock
    sequence |= 1;
    std::memcpy(&bytes[48], &sequence, 8);
    std::ofstream(dir / "stuck.mapping", std::ios::binary) << bytes;
    ::chmod((dir / "stuck.mapping").c_str(), 0644);
    live = cn::MappingReader::open((dir / "live.mapping").string(), nullptr);
    stuck = cn::MappingReader::open((dir / "stuck.mapping").string(), nullptr);
  }
  ~Mappings() {
    publisher.reset();
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Mappings& mappings() {
  static Mappings m;
  return m;
}

void BM_MappingRead_LiveWriter(benchmark::State& state) {
  auto& r = mappings().live;
  if (!r) return state.SkipWithError("cannot open the mapping");
  for (auto _ : state) benchmark::DoNotOptimize(r->read());
}
BENCHMARK(BM_MappingRead_LiveWriter);

// After the first read has found the sequence stuck, every later read fails at once.
void BM_MappingRead_DeadWriterMidUpdate(benchmark::State& state) {
  auto& r = mappings().stuck;
  if (!r) return state.SkipWithError("cannot open the mapping");
  const auto retries_before = r->retries();
  for (auto _ : state) benchmark::DoNotOptimize(r->read());
  state.counters["retries_per_read"] = benchmark::Counter(
      static_cast<double>(r->retries() - retries_before), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_MappingRead_DeadWriterMidUpdate);

// One flooding address: the check a limited packet costs before it is dropped.
void BM_RateLimiter_Flooder(benchmark::State& state) {
  cn::RateLimiter limiter{cn::RateLimitOptions{}};
  const cn::Endpoint from = *cn::parse_endpoint("127.0.0.2:40000", nullptr);
  std::int64_t now = 1'000'000'000;
  for (auto _ : state) benchmark::DoNotOptimize(limiter.check(from, now += 10'000));  // 100 kHz
}
BENCHMARK(BM_RateLimiter_Flooder);

void BM_NtpMacVerify(benchmark::State& state, const char* key_line) {
  std::string error;
  const auto keys = cn::NtpKeyring::parse(key_line, "bench", &error);
  if (!keys) return state.SkipWithError(error.c_str());
  const cn::NtpKey& key = keys->keys().front();
  std::array<std::uint8_t, 128> packet{};
  const std::size_t header =
      cn::encode_ntp(cn::make_ntp_request(cn::NtpTimestamp{1, 2}), packet.data(), packet.size());
  const std::size_t size = cn::append_ntp_mac(key, 4, packet.data(), header, packet.size());
  for (auto _ : state) benchmark::DoNotOptimize(keys->verify(packet.data(), size, header, 4));
}
BENCHMARK_CAPTURE(BM_NtpMacVerify, SHA1, "1 SHA1 HEX:00112233445566778899AABBCCDDEEFF00112233");
BENCHMARK_CAPTURE(BM_NtpMacVerify, SHA256,
                  "1 SHA256 HEX:00112233445566778899AABBCCDDEEFF00112233445566778899AABBCCDDEEFF");
BENCHMARK_CAPTURE(BM_NtpMacVerify, AES128, "1 AES128 HEX:00112233445566778899AABBCCDDEEFF");

}  // namespace

BENCHMARK_MAIN();
