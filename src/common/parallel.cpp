// The process-wide thread pool behind common::parallel_for: persistent helper threads that
// sleep on a condition variable between loops, one loop at a time. A loop that finds the pool
// busy (a nested call from a body, or a second caller on another thread) runs serially on its
// caller, so nothing waits for a pool that is waiting for it.
#include "chronoscan/common/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace chronoscan::common {
namespace {

/// Upper bound on helper threads, whatever a caller asks for.
constexpr unsigned kMaxHelpers = 255;

std::atomic<unsigned> g_default_threads{0};  // 0: the hardware concurrency

unsigned hardware_threads() {
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? hw : 1;
}

/// One parallel loop: the chunk counter, the first error and the helpers taking part.
struct Job {
  const std::function<void(std::size_t, std::size_t)>* body = nullptr;
  std::size_t n = 0;
  std::size_t grain = 1;
  unsigned max_helpers = 0;  // guarded by Pool::mutex_
  unsigned helpers = 0;      // joined so far, guarded by Pool::mutex_
  unsigned active = 0;       // still running chunks, guarded by Pool::mutex_
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;

  /// The next chunk's begin, or false when none is left.
  bool take(std::size_t* begin, std::size_t* end) {
    std::size_t b = next.load(std::memory_order_relaxed);
    for (;;) {
      if (b >= n) return false;
      const std::size_t e = b + std::min(grain, n - b);
      if (next.compare_exchange_weak(b, e, std::memory_order_relaxed)) {
        *begin = b;
        *end = e;
        return true;
      }
    }
  }

  /// Runs chunks until none is left or a body has thrown.
  void run() {
    std::size_t b = 0, e = 0;
    while (take(&b, &e)) {
      try {
        (*body)(b, e);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(n, std::memory_order_relaxed);  // skip the remaining chunks
        return;
      }
    }
  }
};

class Pool {
 public:
  Pool() = default;
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  /// Joins the helpers at exit. A loop still running on another thread finishes first.
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_cv_.notify_all();
    for (auto& t : workers_) t.join();
  }

  /// Claims the pool for one loop; false if another loop holds it.
  bool try_claim() { return !busy_.exchange(true, std::memory_order_acquire); }

  /// Runs `job` on the caller and up to job.max_helpers helpers, then releases the pool.
  void run(Job& job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      grow(job.max_helpers);
      job.max_helpers = std::min<unsigned>(job.max_helpers, static_cast<unsigned>(workers_.size()));
      current_ = &job;
      ++generation_;
    }
    if (job.max_helpers > 0) work_cv_.notify_all();
    job.run();
    {
      std::unique_lock<std::mutex> lock(mutex_);
      current_ = nullptr;  // no helper joins from now on
      done_cv_.wait(lock, [&] { return job.active == 0; });
    }
    busy_.store(false, std::memory_order_release);
  }

 private:
  /// Starts helpers until there are `helpers` (or as many as the system lets us start).
  void grow(unsigned helpers) {
    helpers = std::min(helpers, kMaxHelpers);
    while (workers_.size() < helpers) {
      try {
        workers_.emplace_back([this] { worker(); });
      } catch (const std::exception&) {  // std::system_error, std::bad_alloc
        return;                          // fewer threads: the loop still completes
      }
    }
  }

  void worker() {
    std::unique_lock<std::mutex> lock(mutex_);
    std::uint64_t seen = 0;
    for (;;) {
      work_cv_.wait(lock, [&] { return stop_ || (current_ != nullptr && generation_ != seen); });
      if (stop_) return;
      seen = generation_;
      Job& job = *current_;
      if (job.helpers >= job.max_helpers) continue;
      ++job.helpers;
      ++job.active;
      lock.unlock();
      job.run();
      lock.lock();
      if (--job.active == 0) done_cv_.notify_all();
    }
  }

  std::atomic<bool> busy_{false};
  std::mutex mutex_;
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;
  std::vector<std::thread> workers_;  // guarded by mutex_
  Job* current_ = nullptr;            // guarded by mutex_
  std::uint64_t generation_ = 0;      // guarded by mutex_
  bool stop_ = false;                 // guarded by mutex_
};

Pool& pool() {
  static Pool instance;
  return instance;
}

}  // namespace

unsigned default_threads() {
  const unsigned t = g_default_threads.load(std::memory_order_relaxed);
  return t > 0 ? t : hardware_threads();
}

void set_default_threads(unsigned threads) {
  g_default_threads.store(threads, std::memory_order_relaxed);
}

unsigned thread_count(unsigned requested) { return requested > 0 ? requested : default_threads(); }

void parallel_for_chunks(std::size_t n, const std::function<void(std::size_t, std::size_t)>& body,
                         unsigned threads, std::size_t grain) {
  if (n == 0) return;
  grain = std::max<std::size_t>(grain, 1);
  const std::size_t chunks = n / grain + (n % grain != 0 ? 1 : 0);
  const auto t = static_cast<unsigned>(std::min<std::size_t>(thread_count(threads), chunks));
  Pool& p = pool();
  if (t <= 1 || !p.try_claim()) {
    body(0, n);  // one thread, one chunk, a nested loop, or the pool busy with another loop
    return;
  }
  Job job;
  job.body = &body;
  job.n = n;
  job.grain = grain;
  job.max_helpers = t - 1;
  p.run(job);
  if (job.error) std::rethrow_exception(job.error);
}

}  // namespace chronoscan::common
