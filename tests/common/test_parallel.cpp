#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "chronoscan/cloud/parallel.hpp"
#include "chronoscan/common/parallel.hpp"

namespace cc = chronoscan::common;

namespace {

/// Runs a loop and checks that every index of [0, n) was visited exactly once, by chunks of
/// at most `grain` (the serial case is the one chunk [0, n)).
void check_cover(std::size_t n, unsigned threads, std::size_t grain, const std::string& what) {
  std::vector<std::atomic<int>> hits(n);
  std::atomic<bool> bad_chunk{false};
  cc::parallel_for(
      n,
      [&](std::size_t b, std::size_t e) {
        if (!(b < e && e <= n)) bad_chunk = true;
        if (e - b > std::max<std::size_t>(grain, 1) && !(b == 0 && e == n)) bad_chunk = true;
        for (std::size_t i = b; i < e; ++i) hits[i].fetch_add(1);
      },
      threads, grain);
  EXPECT_FALSE(bad_chunk) << what;
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << what << " index " << i;
}

}  // namespace

TEST(ParallelFor, CoversEveryIndexOnce) {
  const unsigned seed = 20240614;
  std::mt19937 rng(seed);
  const std::size_t ns[] = {0, 1, 2, 3, 7, 64, 1000, 1023, 1024, 1025, 4097};
  for (std::size_t n : ns) {
    for (unsigned threads : {0u, 1u, 2u, 3u, 8u}) {
      for (std::size_t grain : {std::size_t{0}, std::size_t{1}, std::size_t{3}, std::size_t{64},
                                std::size_t{1024}, n + 1}) {
        check_cover(n, threads, grain,
                    "n=" + std::to_string(n) + " threads=" + std::to_string(threads) +
                        " grain=" + std::to_string(grain));
      }
    }
  }
  for (int k = 0; k < 200; ++k) {
    const std::size_t n = rng() % 20000;
    const unsigned threads = rng() % 9;
    const std::size_t grain = 1 + rng() % 3000;
    check_cover(n, threads, grain,
                "seed " + std::to_string(seed) + " case " + std::to_string(k) +
                    " n=" + std::to_string(n) + " threads=" + std::to_string(threads) +
                    " grain=" + std::to_string(grain));
  }
}

TEST(ParallelFor, UsesSeveralThreadsAndNoMoreThanAsked) {
  std::mutex m;
  std::set<std::thread::id> ids;
  std::atomic<int> inside{0}, max_inside{0};
  cc::parallel_for(
      64,
      [&](std::size_t, std::size_t) {
        const int now = ++inside;
        int prev = max_inside.load();
        while (now > prev && !max_inside.compare_exchange_weak(prev, now)) {
        }
        {
          std::lock_guard<std::mutex> lock(m);
          ids.insert(std::this_thread::get_id());
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        --inside;
      },
      3, 1);
  EXPECT_LE(ids.size(), 3u);
  EXPECT_LE(max_inside.load(), 3);
  EXPECT_GE(ids.size(), 2u);  // 64 chunks of 5 ms: the helpers take some
}

TEST(ParallelFor, OneThreadRunsSeriallyOnTheCaller) {
  std::vector<std::pair<std::size_t, std::size_t>> chunks;
  const auto caller = std::this_thread::get_id();
  bool other_thread = false;
  cc::parallel_for(
      5000,
      [&](std::size_t b, std::size_t e) {
        if (std::this_thread::get_id() != caller) other_thread = true;
        chunks.emplace_back(b, e);
      },
      1, 10);
  EXPECT_FALSE(other_thread);
  ASSERT_EQ(chunks.size(), 1u);
  EXPECT_EQ(chunks[0], std::make_pair(std::size_t{0}, std::size_t{5000}));
}

TEST(ParallelFor, RethrowsTheFirstExceptionAndSkipsTheRest) {
  for (unsigned threads : {1u, 2u, 4u}) {
    std::atomic<std::size_t> done{0};
    try {
      cc::parallel_for(
          100000,
          [&](std::size_t b, std::size_t e) {
            if (b == 0) throw std::runtime_error("chunk 0");
            done += e - b;
          },
          threads, 100);
      FAIL() << "no exception, threads " << threads;
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "chunk 0");
    }
    EXPECT_LT(done.load(), 100000u) << threads;
  }
  // Several bodies throw: exactly one exception comes out, and the pool keeps working.
  EXPECT_THROW(cc::parallel_for(
                   1000, [](std::size_t, std::size_t) { throw std::logic_error("every"); }, 4, 1),
               std::logic_error);
  check_cover(10000, 4, 7, "after exceptions");
}

TEST(ParallelFor, NestedLoopsRunSeriallyWithoutDeadlock) {
  const std::size_t outer = 64, inner = 500;
  std::vector<std::atomic<int>> hits(outer * inner);
  cc::parallel_for(
      outer,
      [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          cc::parallel_for(
              inner,
              [&](std::size_t ib, std::size_t ie) {
                for (std::size_t j = ib; j < ie; ++j) hits[i * inner + j].fetch_add(1);
              },
              4, 16);
        }
      },
      4, 1);
  for (std::size_t k = 0; k < hits.size(); ++k) ASSERT_EQ(hits[k].load(), 1) << k;
}

TEST(ParallelFor, ConcurrentCallersFromSeveralThreads) {
  const unsigned seed = 77;
  std::vector<std::thread> callers;
  std::atomic<int> failures{0};
  for (int c = 0; c < 6; ++c) {
    callers.emplace_back([c, &failures] {
      std::mt19937 rng(seed + c);
      for (int k = 0; k < 40; ++k) {
        const std::size_t n = rng() % 5000;
        std::vector<std::atomic<int>> hits(n);
        cc::parallel_for(
            n,
            [&](std::size_t b, std::size_t e) {
              for (std::size_t i = b; i < e; ++i) ++hits[i];
            },
            rng() % 5, 1 + rng() % 200);
        for (std::size_t i = 0; i < n; ++i)
          if (hits[i].load() != 1) ++failures;
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(failures.load(), 0) << "seed " << seed;
}

TEST(ParallelFor, DefaultThreads) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  EXPECT_EQ(cc::default_threads(), hw);
  EXPECT_EQ(cc::thread_count(0), hw);
  EXPECT_EQ(cc::thread_count(5), 5u);
  cc::set_default_threads(3);
  EXPECT_EQ(cc::default_threads(), 3u);
  EXPECT_EQ(cc::thread_count(0), 3u);
  EXPECT_EQ(cc::thread_count(2), 2u);
  std::mutex m;
  std::set<std::thread::id> ids;
  cc::parallel_for(
      40,
      [&](std::size_t, std::size_t) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        std::lock_guard<std::mutex> lock(m);
        ids.insert(std::this_thread::get_id());
      },
      0, 1);
  EXPECT_LE(ids.size(), 3u);
  check_cover(3000, 0, 5, "default 3");
  cc::set_default_threads(1);
  check_cover(3000, 0, 5, "default 1");
  cc::set_default_threads(0);
  EXPECT_EQ(cc::default_threads(), hw);
}

TEST(ParallelFor, CloudHeaderForwards) {
  EXPECT_EQ(chronoscan::cloud::thread_count(7), 7u);
  std::atomic<std::size_t> sum{0};
  chronoscan::cloud::parallel_for(
      1000, [&](std::size_t b, std::size_t e) { sum += e - b; }, 2, 10);
  EXPECT_EQ(sum.load(), 1000u);
}
