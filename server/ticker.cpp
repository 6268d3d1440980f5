#include "ticker.h"

#include <algorithm>

namespace essgraph::server {

Ticker::Ticker(unsigned threads) {
  for (unsigned i = 0; i < std::max(1u, threads); ++i) threads_.emplace_back([this] { Run(); });
}

Ticker::~Ticker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void Ticker::At(Clock::time_point when, std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    items_.push(Item{when, seq_++, std::move(fn)});
  }
  cv_.notify_one();
}

void Ticker::Run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (stop_ && items_.empty()) return;
    if (items_.empty()) {
      cv_.wait(lock);
      continue;
    }
    const Clock::time_point when = items_.top().when;
    if (!stop_ && Clock::now() < when) {
      cv_.wait_until(lock, when);
      continue;
    }
    std::function<void()> fn = std::move(const_cast<Item&>(items_.top()).fn);
    items_.pop();
    lock.unlock();
    fn();
    lock.lock();
  }
}

}  // namespace essgraph::server
