// A bounded pool of low-priority threads for plan searches, so that a search never holds one of
// gRPC's callback threads (which write every stream's frames): while plans run, streams keep flowing.
// Jobs run earliest deadline first: a stream's first horizon or a steering command is needed now, the
// next horizon of a stream that has a second of frames decided is needed in a second.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <queue>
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

  using Clock = std::chrono::steady_clock;
  /// Queues `job`, needed by `deadline`: jobs start earliest deadline first (submission order among
  /// equal deadlines).
  void Submit(std::function<void()> job, Clock::time_point deadline);
  /// Needed now.
  void Submit(std::function<void()> job) { Submit(std::move(job), Clock::now()); }
  std::size_t queued() const;
  std::size_t running() const;
  unsigned threads() const { return static_cast<unsigned>(workers_.size()); }

 private:
  void Work(int nice);
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  struct Job {
    Clock::time_point deadline;
    std::uint64_t seq;
    std::function<void()> run;
    bool operator>(const Job& o) const { return deadline != o.deadline ? deadline > o.deadline : seq > o.seq; }
  };
  std::priority_queue<Job, std::vector<Job>, std::greater<>> jobs_;
  std::uint64_t seq_ = 0;
  std::size_t running_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace essgraph::server
