// A minimal parallel loop over an index range on std::thread (no TBB, no OpenMP).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace chronoscan::cloud {

/// Threads to use for `requested` (0 = hardware concurrency, at least 1).
inline unsigned thread_count(unsigned requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? hw : 1;
}

/// Calls body(begin, end) on disjoint chunks covering [0, n), from up to `threads`
/// threads (0 = all cores). Chunks are handed out dynamically, `grain` indices at a time.
/// The first exception thrown by a body is rethrown here after all threads finish.
template <class Body>
void parallel_for(std::size_t n, Body&& body, unsigned threads = 0, std::size_t grain = 1024) {
  if (n == 0) return;
  grain = std::max<std::size_t>(grain, 1);
  const unsigned t = std::min<std::size_t>(thread_count(threads), (n + grain - 1) / grain);
  if (t <= 1) {
    body(std::size_t{0}, n);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (;;) {
      const std::size_t b = next.fetch_add(grain);
      if (b >= n) return;
      try {
        body(b, std::min(n, b + grain));
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(n);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (unsigned i = 1; i < t; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace chronoscan::cloud
