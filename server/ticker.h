// Threads that run callbacks at given times: how live (Drive) streams are paced at their frame rate
// without holding a gRPC callback thread while a frame is not yet due. A callback makes the frame that
// is due (mostly an encoded-frame cache hit, at worst one encode) and starts its write.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

namespace essgraph::server {

class Ticker {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Ticker(unsigned threads = 2);
  ~Ticker();  ///< runs what is queued at once (due or not), then joins
  Ticker(const Ticker&) = delete;
  Ticker& operator=(const Ticker&) = delete;

  /// Runs `fn` on the ticker's thread at `when` (at once if it has passed), in time order.
  void At(Clock::time_point when, std::function<void()> fn);

 private:
  struct Item {
    Clock::time_point when;
    std::uint64_t seq;
    std::function<void()> fn;
    bool operator>(const Item& o) const { return when != o.when ? when > o.when : seq > o.seq; }
  };
  void Run();
  std::mutex mutex_;
  std::condition_variable cv_;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> items_;
  std::uint64_t seq_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace essgraph::server
