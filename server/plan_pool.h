// A bounded pool of low-priority threads for plan searches, so that a search never holds one of
// gRPC's callback threads (which write every stream's frames): while plans run, streams keep flowing.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace essgraph::server {

class PlanPool {
 public:
  /// `threads` workers (0: one per hardware thread), each lowered by `nice` (Linux per-thread nice:
  /// the kernel then gives frame writers the cores first when both want them).
  explicit PlanPool(unsigned threads, int nice = 5);
  ~PlanPool();  ///< runs what is queued, then joins
  PlanPool(const PlanPool&) = delete;
  PlanPool& operator=(const PlanPool&) = delete;

  /// Queues `job`; jobs start in submission order.
  void Submit(std::function<void()> job);
  std::size_t queued() const;
  std::size_t running() const;
  unsigned threads() const { return static_cast<unsigned>(workers_.size()); }

 private:
  void Work(int nice);
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::size_t running_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace essgraph::server
