// The server's plain parts on their own, without a network: the encoded-frame cache, the plan cache,
// the plan pool and the mapping of essgraph::Status onto grpc::Status.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "auth.h"
#include "grpc_service.h"
#include "plan_pool.h"
#include "synth_session.h"

namespace essgraph::server {
namespace {

FrameCacheKey Key(std::uint64_t frame, FrameCacheKind kind = FrameCacheKind::kSequential, std::uint8_t bits = 14) {
  FrameCacheKey k;
  k.dataset = 42;
  k.kind = kind;
  k.bits = bits;
  k.frame = frame;
  return k;
}

std::shared_ptr<const CachedFrame> Bytes(std::size_t n, char fill = 'x') {
  return std::make_shared<const CachedFrame>(CachedFrame{std::string(n, fill), 0});
}

TEST(EncodedFrameCache, CountsHitsAndMisses) {
  EncodedFrameCache cache(1000);
  EXPECT_EQ(cache.Get(Key(1)), nullptr);
  cache.Put(Key(1), Bytes(100, 'a'));
  const auto hit = cache.Get(Key(1));
  ASSERT_NE(hit, nullptr);
  EXPECT_EQ(hit->draco, std::string(100, 'a'));
  EXPECT_EQ(cache.hits(), 1u);
  EXPECT_EQ(cache.misses(), 1u);
  EXPECT_EQ(cache.bytes(), 100u);
}

TEST(EncodedFrameCache, EveryKeyFieldSeparatesEntries) {
  EncodedFrameCache cache(1000);
  cache.Put(Key(1), Bytes(10, 'a'));
  EXPECT_EQ(cache.Get(Key(1, FrameCacheKind::kGridKeyframe)), nullptr);
  EXPECT_EQ(cache.Get(Key(1, FrameCacheKind::kSequential, 11)), nullptr);
  FrameCacheKey other_dataset = Key(1);
  other_dataset.dataset = 43;
  EXPECT_EQ(cache.Get(other_dataset), nullptr);
  FrameCacheKey with_prev = Key(1, FrameCacheKind::kGridDelta);
  with_prev.prev = 0;
  cache.Put(with_prev, Bytes(10, 'd'));
  FrameCacheKey other_prev = with_prev;
  other_prev.prev = 2;
  EXPECT_EQ(cache.Get(other_prev), nullptr);
  ASSERT_NE(cache.Get(with_prev), nullptr);
  EXPECT_EQ(cache.Get(with_prev)->draco, std::string(10, 'd'));
}

TEST(EncodedFrameCache, EvictsTheLeastRecentlyUsedWithinTheByteBudget) {
  EncodedFrameCache cache(250);
  cache.Put(Key(1), Bytes(100));
  cache.Put(Key(2), Bytes(100));
  ASSERT_NE(cache.Get(Key(1)), nullptr);  // 1 is now more recent than 2
  cache.Put(Key(3), Bytes(100));          // 300 > 250: the least recent (2) goes
  EXPECT_NE(cache.Get(Key(1)), nullptr);
  EXPECT_EQ(cache.Get(Key(2)), nullptr);
  EXPECT_NE(cache.Get(Key(3)), nullptr);
  EXPECT_EQ(cache.bytes(), 200u);
}

TEST(EncodedFrameCache, RefusesAFrameLargerThanTheBudgetAndKeepsTheFirstCopy) {
  EncodedFrameCache cache(100);
  cache.Put(Key(1), Bytes(101));
  EXPECT_EQ(cache.Get(Key(1)), nullptr);
  EXPECT_EQ(cache.bytes(), 0u);
  cache.Put(Key(2), Bytes(10, 'a'));
  cache.Put(Key(2), Bytes(20, 'b'));  // the same key again: the cached encoding stays
  EXPECT_EQ(cache.Get(Key(2))->draco, std::string(10, 'a'));
  EXPECT_EQ(cache.bytes(), 10u);
}

TEST(EncodedFrameCache, ConcurrentUseKeepsTheAccounting) {
  EncodedFrameCache cache(50 * 64);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&cache, t] {
      for (std::uint64_t i = 0; i < 2000; ++i) {
        const std::uint64_t f = (i * 7 + std::uint64_t(t)) % 200;
        if (!cache.Get(Key(f))) cache.Put(Key(f), Bytes(64));
      }
    });
  for (std::thread& t : threads) t.join();
  EXPECT_LE(cache.bytes(), 50u * 64u);
  EXPECT_EQ(cache.bytes() % 64, 0u);
  EXPECT_EQ(cache.hits() + cache.misses(), 4u * 2000u);
}

TEST(PlanCache, KeepsTheMostRecentPlansUpToItsCapacity) {
  PlanCache cache(2);
  auto plan = [](std::size_t frames) {
    auto p = std::make_shared<Plan>();
    p->steps.resize(frames);
    return std::shared_ptr<const Plan>(p);
  };
  cache.Put("a", plan(1));
  cache.Put("b", plan(2));
  ASSERT_NE(cache.Get("a"), nullptr);  // a is now more recent than b
  cache.Put("c", plan(3));
  EXPECT_EQ(cache.Get("b"), nullptr);
  ASSERT_NE(cache.Get("a"), nullptr);
  ASSERT_NE(cache.Get("c"), nullptr);
  EXPECT_EQ(cache.Get("c")->steps.size(), 3u);
  EXPECT_EQ(cache.hits(), 4u);
}

TEST(PlanCache, CapacityZeroCachesNothing) {
  PlanCache cache(0);
  cache.Put("a", std::make_shared<const Plan>());
  EXPECT_EQ(cache.Get("a"), nullptr);
}

TEST(PlanPool, OneThreadRunsJobsInSubmissionOrder) {
  std::vector<int> order;
  std::mutex m;
  {
    PlanPool pool(1);
    EXPECT_EQ(pool.threads(), 1u);
    for (int i = 0; i < 20; ++i)
      pool.Submit([&, i] {
        std::lock_guard<std::mutex> lock(m);
        order.push_back(i);
      });
  }  // the destructor runs what is queued, then joins
  ASSERT_EQ(order.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(order[i], i);
}

TEST(PlanPool, RunsTheEarliestDeadlineFirst) {
  std::vector<int> order;
  std::mutex m;
  std::mutex gate;
  gate.lock();
  {
    PlanPool pool(1);
    pool.Submit([&] { std::lock_guard<std::mutex> hold(gate); });  // keeps the worker busy while we queue
    const auto now = PlanPool::Clock::now();
    for (int i = 0; i < 10; ++i)
      pool.Submit(
          [&, i] {
            std::lock_guard<std::mutex> lock(m);
            order.push_back(i);
          },
          now + std::chrono::milliseconds(10 * (10 - i)));  // later submissions are needed sooner
    gate.unlock();
  }
  ASSERT_EQ(order.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(order[i], 9 - i);
}

TEST(PlanPool, RunsJobsConcurrentlyAndReportsWhatIsRunning) {
  PlanPool pool(2);
  std::atomic<int> inside{0}, most{0};
  std::atomic<bool> release{false};
  for (int i = 0; i < 2; ++i)
    pool.Submit([&] {
      const int now = ++inside;
      int seen = most.load();
      while (now > seen && !most.compare_exchange_weak(seen, now)) {
      }
      while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      --inside;
    });
  pool.Submit([] {});
  for (int spin = 0; spin < 5000 && pool.running() < 2; ++spin)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(pool.running(), 2u);
  EXPECT_EQ(pool.queued(), 1u);
  release = true;
  for (int spin = 0; spin < 5000 && (pool.running() > 0 || pool.queued() > 0); ++spin)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(pool.running(), 0u);
  EXPECT_EQ(pool.queued(), 0u);
  EXPECT_EQ(most.load(), 2);
}

TEST(PlanPool, ZeroThreadsMeansOnePerCore) {
  PlanPool pool(0);
  EXPECT_EQ(pool.threads(), std::max(1u, std::thread::hardware_concurrency()));
}

TEST(StatusMapping, EveryCodeKeepsItsNumberNameAndMessage) {
  EXPECT_TRUE(ToGrpc(Status::Ok()).ok());
  const std::pair<StatusCode, grpc::StatusCode> pairs[] = {
      {StatusCode::kCancelled, grpc::StatusCode::CANCELLED},
      {StatusCode::kUnknown, grpc::StatusCode::UNKNOWN},
      {StatusCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
      {StatusCode::kDeadlineExceeded, grpc::StatusCode::DEADLINE_EXCEEDED},
      {StatusCode::kNotFound, grpc::StatusCode::NOT_FOUND},
      {StatusCode::kAlreadyExists, grpc::StatusCode::ALREADY_EXISTS},
      {StatusCode::kPermissionDenied, grpc::StatusCode::PERMISSION_DENIED},
      {StatusCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
      {StatusCode::kFailedPrecondition, grpc::StatusCode::FAILED_PRECONDITION},
      {StatusCode::kAborted, grpc::StatusCode::ABORTED},
      {StatusCode::kOutOfRange, grpc::StatusCode::OUT_OF_RANGE},
      {StatusCode::kUnimplemented, grpc::StatusCode::UNIMPLEMENTED},
      {StatusCode::kInternal, grpc::StatusCode::INTERNAL},
      {StatusCode::kUnavailable, grpc::StatusCode::UNAVAILABLE},
      {StatusCode::kDataLoss, grpc::StatusCode::DATA_LOSS},
      {StatusCode::kUnauthenticated, grpc::StatusCode::UNAUTHENTICATED},
  };
  for (const auto& [core, wire] : pairs) {
    const grpc::Status g = ToGrpc(Status(core, std::string("why: ") + StatusCodeName(core)));
    EXPECT_EQ(g.error_code(), wire) << StatusCodeName(core);
    EXPECT_EQ(g.error_message(), std::string("why: ") + StatusCodeName(core));
  }
}

TEST(DatasetRegistry, AConfigThatIsNotJsonSaysWhere) {
  const auto file =
      std::filesystem::temp_directory_path() / ("essgraph-datasets-" + std::to_string(::getpid()) + ".json");
  std::ofstream(file) << "{\"datasets\": [\n  {\"name\": \"a\" \"spec\": \"b\"}]}";
  DatasetRegistry registry(std::filesystem::temp_directory_path());
  const Status st = registry.AddFromConfig(file);
  std::filesystem::remove(file);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  // nlohmann stops after the token it did not expect ("spec", which ends in column 21).
  EXPECT_NE(st.message().find("not valid JSON at line 2, column 21"), std::string::npos) << st.ToString();
}

// --- tokens (--auth-tokens) -------------------------------------------------------------------------------

using Metadata = std::multimap<grpc::string_ref, grpc::string_ref>;

std::shared_ptr<const TokenTable> Tokens() {
  auto t = TokenTable::Parse(R"({"tokens": [
      {"name": "game", "token": "0123456789abcdef", "datasets": ["builtin"]},
      {"name": "ops", "token": "fedcba9876543210", "datasets": ["*"]}]})",
                             "tokens.json");
  EXPECT_TRUE(t.ok()) << t.status().ToString();
  return t.ok() ? *t : nullptr;
}

TEST(TokenTable, AuthenticatesBearerTokensAndChecksGrants) {
  const auto t = Tokens();
  ASSERT_TRUE(t);
  EXPECT_EQ(t->size(), 2u);
  const std::string game = "Bearer 0123456789abcdef", ops = "Bearer fedcba9876543210";
  Metadata md{{"authorization", game}};
  auto g = t->Authorize(md, "builtin");
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ((*g)->name, "game");
  EXPECT_EQ(t->Authorize(md, "other").status().code(), StatusCode::kPermissionDenied);
  Metadata md_ops{{"authorization", ops}};
  EXPECT_TRUE(t->Authorize(md_ops, "anything").ok());
  EXPECT_EQ((*t->Authenticate(md_ops))->name, "ops");
}

TEST(TokenTable, RefusesMissingMalformedAndUnknownTokens) {
  const auto t = Tokens();
  ASSERT_TRUE(t);
  const std::string cases[] = {"0123456789abcdef",        "Bearer ",
                               "Bearer 0123456789abcde",  "Bearer 0123456789abcdefg",
                               "bearer 0123456789abcdef", "Basic 0123456789abcdef"};
  for (const std::string& v : cases) {
    Metadata md{{"authorization", v}};
    EXPECT_EQ(t->Authenticate(md).status().code(), StatusCode::kUnauthenticated) << v;
  }
  EXPECT_EQ(t->Authenticate(Metadata{}).status().code(), StatusCode::kUnauthenticated);
}

TEST(TokenTable, RefusesBadFilesWithTheseWords) {
  const std::pair<const char*, const char*> cases[] = {
      {"{\n  \"tokens\": [,]}", "tokens.json: not valid JSON at line 2, column 14"},
      {R"({"token": []})", "no 'tokens' list"},
      {R"({"tokens": [], "x": 1})", "unknown key 'x'"},
      {R"({"tokens": []})", "the 'tokens' list is empty"},
      {R"({"tokens": [{"name": "a", "token": "short", "datasets": ["*"]}]})", "at least 16 characters"},
      {R"({"tokens": [{"name": "a", "token": "0123456789 abcdef", "datasets": ["*"]}]})", "without spaces"},
      {R"({"tokens": [{"name": "a", "token": "0123456789abcdef", "datasets": []}]})", "non-empty 'datasets'"},
      {R"({"tokens": [{"name": "a", "token": "0123456789abcdef", "dataset": ["*"]}]})", "unknown key 'dataset'"},
      {R"({"tokens": [{"token": "0123456789abcdef", "datasets": ["*"]}]})", "non-empty string 'name'"},
      {R"({"tokens": [{"name": "a", "token": "0123456789abcdef", "datasets": ["*"]},
                      {"name": "a", "token": "0123456789abcdeg", "datasets": ["*"]}]})",
       "name 'a' is used twice"},
      {R"({"tokens": [{"name": "a", "token": "0123456789abcdef", "datasets": ["*"]},
                      {"name": "b", "token": "0123456789abcdef", "datasets": ["*"]}]})",
       "repeats the token of 'a'"},
  };
  for (const auto& [text, words] : cases) {
    auto t = TokenTable::Parse(text, "tokens.json");
    ASSERT_FALSE(t.ok()) << text;
    EXPECT_EQ(t.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(t.status().message().find(words), std::string::npos) << t.status().message();
    EXPECT_EQ(t.status().message().find("0123456789abcdef"), std::string::npos) << "a token in a message";
  }
}

}  // namespace
}  // namespace essgraph::server
