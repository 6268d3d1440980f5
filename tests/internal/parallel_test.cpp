// core/src/util/parallel.h: every worker runs exactly once per call or round, with its own index, and
// work split by PartRange covers every item exactly once.
#include "util/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <numeric>
#include <set>
#include <thread>
#include <vector>

namespace essgraph {
namespace {

TEST(WorkerCount, RequestedOrHardwareCappedByWhatIsUseful) {
  EXPECT_EQ(WorkerCount(3, 100), 3u);
  EXPECT_EQ(WorkerCount(8, 2), 2u);
  EXPECT_EQ(WorkerCount(5, 0), 1u);
  EXPECT_EQ(WorkerCount(0, 1000), std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(WorkerCount(-2, 1000), std::max(1u, std::thread::hardware_concurrency()));
}

TEST(RunOnThreads, EveryWorkerRunsOnceWithItsIndex) {
  for (const bool with_tick : {false, true}) {
    std::mutex m;
    std::multiset<unsigned> seen;
    std::atomic<int> ticks{0};
    const auto tick = [&] { ++ticks; };
    const unsigned ran = RunOnThreads(
        4,
        [&](unsigned w) {
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          std::lock_guard<std::mutex> lock(m);
          seen.insert(w);
        },
        with_tick ? std::function<void()>(tick) : std::function<void()>(), 0.005);
    EXPECT_EQ(ran, 4u);
    EXPECT_EQ(seen, (std::multiset<unsigned>{0, 1, 2, 3}));
    if (with_tick) {
      EXPECT_GT(ticks.load(), 0);
    } else {
      EXPECT_EQ(ticks.load(), 0);
    }
  }
}

TEST(RunOnThreads, SharedCounterWorkIsDoneExactlyOnce) {
  constexpr std::size_t n = 100000;
  std::vector<int> hits(n, 0);
  std::atomic<std::size_t> next{0};
  RunOnThreads(3, [&](unsigned) {
    for (std::size_t i; (i = next.fetch_add(1)) < n;) ++hits[i];
  });
  EXPECT_EQ(std::accumulate(hits.begin(), hits.end(), 0), int(n));
  EXPECT_EQ(*std::min_element(hits.begin(), hits.end()), 1);
}

TEST(ForkJoinPool, ManyRoundsEachRunEveryWorkerOnce) {
  ForkJoinPool pool(3);
  ASSERT_EQ(pool.size(), 3u);
  std::vector<std::atomic<int>> per_worker(3);
  std::vector<long long> sums;
  for (int round = 0; round < 2000; ++round) {
    std::vector<long long> part(3, 0);
    pool.Run([&](unsigned w) {
      ++per_worker[w];
      const auto [lo, hi] = PartRange(1000, pool.size(), w);
      for (std::size_t i = lo; i < hi; ++i) part[w] += static_cast<long long>(i) + round;
    });
    sums.push_back(part[0] + part[1] + part[2]);  // Run returned: every part is written
  }
  for (auto& c : per_worker) EXPECT_EQ(c.load(), 2000);
  for (int round = 0; round < 2000; ++round) EXPECT_EQ(sums[round], 999LL * 1000 / 2 + 1000LL * round) << round;
}

TEST(ForkJoinPool, OneThreadRunsInline) {
  ForkJoinPool pool(1);
  EXPECT_EQ(pool.size(), 1u);
  const auto caller = std::this_thread::get_id();
  std::thread::id ran_on;
  pool.Run([&](unsigned w) {
    EXPECT_EQ(w, 0u);
    ran_on = std::this_thread::get_id();
  });
  EXPECT_EQ(ran_on, caller);
}

TEST(PartRange, CoversEveryItemOnceInOrder) {
  for (std::size_t n : {0u, 1u, 7u, 64u, 1001u})
    for (unsigned parts : {1u, 2u, 3u, 8u}) {
      std::size_t expect_begin = 0;
      for (unsigned k = 0; k < parts; ++k) {
        const auto [b, e] = PartRange(n, parts, k);
        EXPECT_EQ(b, expect_begin) << n << " " << parts << " " << k;
        EXPECT_LE(b, e);
        expect_begin = e;
      }
      EXPECT_EQ(expect_begin, n) << n << " " << parts;
    }
}

}  // namespace
}  // namespace essgraph
