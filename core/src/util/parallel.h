// The one way core runs work on several threads. Two shapes:
//  * RunOnThreads: T threads run the same worker (which pulls its share of the work, usually from an
//    atomic counter) once; the caller waits, calling a progress tick at an interval while it does.
//  * ForkJoinPool: a fixed set of threads reused by many short fork-join rounds (Floyd-Warshall runs one
//    round per pivot), so that no round pays for starting threads.
// Results never depend on the thread count: callers partition work so that every item is computed the
// same way whichever thread takes it.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace essgraph {

/// Threads to use: `requested` when positive, else one per hardware thread; at most `max_useful`, at least 1.
unsigned WorkerCount(long long requested, std::size_t max_useful);

/// Runs work(worker) for worker = 0..threads-1, each on its own thread, and returns when all have
/// returned. With a `tick`, the calling thread calls it every `interval_s` seconds while it waits; without
/// one, the calling thread runs worker 0 itself. When the system refuses to start a thread, the workers
/// that started do the work (at least one runs, inline if need be). Returns how many workers ran.
unsigned RunOnThreads(unsigned threads, const std::function<void(unsigned worker)>& work,
                      const std::function<void()>& tick = {}, double interval_s = 0.5);

/// `threads` - 1 helper threads started once; Run(fn) calls fn(worker) for worker = 0..threads-1 (worker 0
/// on the calling thread) and returns when every call has returned. Not re-entrant: one Run at a time.
class ForkJoinPool {
 public:
  explicit ForkJoinPool(unsigned threads);
  ~ForkJoinPool();
  ForkJoinPool(const ForkJoinPool&) = delete;
  ForkJoinPool& operator=(const ForkJoinPool&) = delete;

  unsigned size() const { return static_cast<unsigned>(helpers_.size()) + 1; }
  void Run(const std::function<void(unsigned worker)>& fn);

 private:
  void Help(unsigned worker);
  std::mutex mutex_;
  std::condition_variable start_, finished_;
  const std::function<void(unsigned)>* job_ = nullptr;
  std::uint64_t round_ = 0;
  unsigned pending_ = 0;
  bool stop_ = false;
  std::vector<std::thread> helpers_;
};

/// [begin, end) of part `k` of `parts` contiguous, nearly equal parts of [0, n).
inline std::pair<std::size_t, std::size_t> PartRange(std::size_t n, unsigned parts, unsigned k) {
  const std::size_t chunk = (n + parts - 1) / parts;
  const std::size_t b = std::min(n, std::size_t(k) * chunk);
  return {b, std::min(n, b + chunk)};
}

}  // namespace essgraph
