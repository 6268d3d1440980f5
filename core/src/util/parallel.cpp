#include "util/parallel.h"

#include <algorithm>
#include <chrono>
#include <system_error>

namespace essgraph {

unsigned WorkerCount(long long requested, std::size_t max_useful) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t want = requested > 0 ? static_cast<std::size_t>(requested) : hw;
  return static_cast<unsigned>(std::max<std::size_t>(1, std::min(want, std::max<std::size_t>(1, max_useful))));
}

unsigned RunOnThreads(unsigned threads, const std::function<void(unsigned)>& work, const std::function<void()>& tick,
                      double interval_s) {
  threads = std::max(1u, threads);
  std::mutex mu;
  std::condition_variable cv;
  unsigned running = 0;
  std::vector<std::thread> pool;
  pool.reserve(threads);
  // Without a tick the calling thread is worker 0.
  const unsigned first_spawned = tick ? 0 : 1;
  for (unsigned t = first_spawned; t < threads; ++t) {
    try {
      {
        std::lock_guard<std::mutex> lk(mu);
        ++running;
      }
      pool.emplace_back([&, t] {
        work(t);
        std::lock_guard<std::mutex> lk(mu);
        if (--running == 0) cv.notify_all();
      });
    } catch (const std::system_error&) {  // cannot start more threads: go on with those we have
      std::lock_guard<std::mutex> lk(mu);
      --running;
      break;
    }
  }
  unsigned ran = static_cast<unsigned>(pool.size());
  if (!tick || pool.empty()) {  // worker 0 on this thread (inline when no thread could start)
    work(0);
    ++ran;
  }
  {
    std::unique_lock<std::mutex> lk(mu);
    const auto period = std::chrono::duration<double>(std::max(interval_s, 1e-3));
    while (running > 0) {
      if (!cv.wait_for(lk, period, [&] { return running == 0; }) && tick) {
        lk.unlock();
        tick();
        lk.lock();
      }
    }
  }
  for (std::thread& t : pool) t.join();
  return ran;
}

ForkJoinPool::ForkJoinPool(unsigned threads) {
  for (unsigned w = 1; w < std::max(1u, threads); ++w) {
    try {
      helpers_.emplace_back([this, w] { Help(w); });
    } catch (const std::system_error&) {  // fewer helpers: every Run still covers all its workers
      break;
    }
  }
}

ForkJoinPool::~ForkJoinPool() {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& t : helpers_) t.join();
}

void ForkJoinPool::Run(const std::function<void(unsigned)>& fn) {
  if (helpers_.empty()) return fn(0);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    job_ = &fn;
    pending_ = static_cast<unsigned>(helpers_.size());
    ++round_;
  }
  start_.notify_all();
  fn(0);
  std::unique_lock<std::mutex> lk(mutex_);
  finished_.wait(lk, [&] { return pending_ == 0; });
  job_ = nullptr;
}

void ForkJoinPool::Help(unsigned worker) {
  std::uint64_t seen = 0;
  for (;;) {
    const std::function<void(unsigned)>* job;
    {
      std::unique_lock<std::mutex> lk(mutex_);
      start_.wait(lk, [&] { return stop_ || round_ != seen; });
      if (stop_) return;
      seen = round_;
      job = job_;
    }
    (*job)(worker);
    std::lock_guard<std::mutex> lk(mutex_);
    if (--pending_ == 0) finished_.notify_one();
  }
}

}  // namespace essgraph
