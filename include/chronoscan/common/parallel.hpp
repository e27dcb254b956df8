// The project's one thread pool: parallel loops over an index range on std::thread (no TBB,
// no OpenMP). The pool's helpers start on first use (default_threads() - 1 of them: the
// calling thread runs chunks too); the CLI's --threads (and library Options' `threads` fields)
// set how many threads take part in a loop.
#pragma once

#include <cstddef>
#include <functional>
#include <utility>

namespace chronoscan::common {

/// Threads a loop asked for `requested` uses: requested if > 0, else default_threads().
unsigned thread_count(unsigned requested);

/// The thread count a loop gets when it asks for 0 (initially the hardware concurrency, at
/// least 1). set_default_threads(0) restores that.
unsigned default_threads();
void set_default_threads(unsigned threads);

/// Type-erased form of parallel_for (the pool lives in parallel.cpp).
void parallel_for_chunks(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body,
                         unsigned threads, std::size_t grain);

/// Calls body(begin, end) on disjoint chunks covering [0, n), from up to `threads` threads
/// (0 = default_threads()), the caller included. Chunks are handed out dynamically, `grain`
/// indices at a time. The first exception thrown by a body is rethrown here after every
/// running chunk has finished; the remaining chunks are skipped. One loop uses the pool at a
/// time: a parallel_for called from inside a body (on a worker or on the caller), or from
/// another thread while a loop runs, calls body(0, n) serially on its caller (no deadlock, no
/// oversubscription). With one thread, or n <= grain, the loop is body(0, n) on the caller.
/// The pool grows to the largest `threads` asked for (at most 256 threads); its helpers are
/// joined at exit.
template <class Body>
void parallel_for(std::size_t n, Body&& body, unsigned threads = 0, std::size_t grain = 1024) {
  if (n == 0) return;
  parallel_for_chunks(
      n, [&body](std::size_t b, std::size_t e) { body(b, e); }, threads, grain);
}

}  // namespace chronoscan::common
