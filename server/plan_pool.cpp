#include "plan_pool.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace essgraph::server {

PlanPool::PlanPool(unsigned threads, int nice) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  workers_.reserve(threads);
  for (unsigned i = 0; i < threads; ++i) workers_.emplace_back([this, nice] { Work(nice); });
}

PlanPool::~PlanPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void PlanPool::Submit(std::function<void()> job, Clock::time_point deadline) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push(Job{deadline, seq_++, std::move(job)});
  }
  cv_.notify_one();
}

std::size_t PlanPool::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return jobs_.size();
}

std::size_t PlanPool::running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_;
}

void PlanPool::Work(int nice) {
  // On Linux, setpriority(PRIO_PROCESS, tid) sets one thread's nice value; lowering priority needs no
  // privilege. Failure only costs the preference, so it is logged, not fatal.
  if (nice != 0 && setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice) != 0)
    spdlog::warn("plan pool: cannot set nice {} on a worker thread", nice);
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stop_ and nothing left
    std::function<void()> job = std::move(const_cast<Job&>(jobs_.top()).run);
    jobs_.pop();
    ++running_;
    lock.unlock();
    job();  // jobs catch their own exceptions (see SynthesizeReactor)
    lock.lock();
    --running_;
  }
}

}  // namespace essgraph::server
