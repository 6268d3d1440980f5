// One Synthesize request as a plain object (no gRPC): validation of the wire request, the plan, the
// header, then frames one at a time, each Draco-encoded in its clip's local frame plus a placement.
#pragma once

#include <atomic>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <unordered_map>

#include "essgraph/motion_stream.h"
#include "essgraph/status.h"
#include "essgraph/v1/essgraph.pb.h"
#include "registry.h"

namespace essgraph::server {

/// Bounded cache of encoded original frames, keyed by (dataset hash, frame, bits): original frames are
/// sent in their clip's own coordinates, so one encoding serves every stream that shows the frame.
class EncodedFrameCache {
 public:
  explicit EncodedFrameCache(std::size_t budget_bytes) : budget_(budget_bytes) {}
  std::shared_ptr<const std::string> Get(std::uint64_t key);
  void Put(std::uint64_t key, std::shared_ptr<const std::string> bytes);
  std::size_t bytes() const;
  std::uint64_t hits() const { return hits_; }
  std::uint64_t misses() const { return misses_; }

 private:
  std::size_t budget_;
  mutable std::mutex mutex_;
  std::list<std::pair<std::uint64_t, std::shared_ptr<const std::string>>> lru_;
  std::unordered_map<std::uint64_t, decltype(lru_)::iterator> index_;
  std::size_t bytes_ = 0;
  std::atomic<std::uint64_t> hits_{0}, misses_{0};
};

/// Plans of recent requests, keyed by the dataset's content hash and the serialized constraint and
/// budget: the same request (a game backend replaying a route, a load test) is planned once.
class PlanCache {
 public:
  explicit PlanCache(std::size_t capacity) : capacity_(capacity) {}
  std::shared_ptr<const Plan> Get(const std::string& key);
  void Put(const std::string& key, std::shared_ptr<const Plan> plan);
  std::uint64_t hits() const { return hits_; }

 private:
  std::size_t capacity_;
  std::mutex mutex_;
  std::list<std::pair<std::string, std::shared_ptr<const Plan>>> lru_;
  std::unordered_map<std::string, decltype(lru_)::iterator> index_;
  std::atomic<std::uint64_t> hits_{0};
};

struct SessionLimits {
  /// Plan search budget of a request that does not ask for one (a work budget: SearchOptionsForBudget).
  /// 50 ms: a worst case near 50 ms, so the first frame meets the latency goal under load, for 0.1 m
  /// more mean path deviation than an unbounded search (BENCHMARKS.md, "Plan search budget").
  double default_budget_ms = 50;
  double max_budget_ms = 10000;
};

class SynthSession {
 public:
  /// Validates the request against the dataset and plans. Errors carry gRPC-compatible codes.
  static StatusOr<std::unique_ptr<SynthSession>> Create(std::shared_ptr<const ServingDataset> ds,
                                                        const v1::SynthesizeRequest& req, EncodedFrameCache* cache,
                                                        const SessionLimits& limits, PlanCache* plans = nullptr,
                                                        const std::atomic<bool>* cancel = nullptr);
  const v1::Header& header() const { return header_; }
  bool done() const { return sent_ >= count_; }
  /// The next frame message. OUT_OF_RANGE when done.
  StatusOr<v1::Frame> Next();
  std::uint32_t frames_sent() const { return sent_; }
  std::size_t constraint_size() const { return constraint_size_; }

 private:
  SynthSession() = default;
  std::shared_ptr<const ServingDataset> ds_;
  EncodedFrameCache* cache_ = nullptr;
  std::optional<MotionStream> stream_;
  v1::Header header_;
  int bits_ = 14;
  std::uint32_t first_ = 0, count_ = 0, sent_ = 0;
  std::size_t constraint_size_ = 0;
};

/// The constraint of a request in core form (exposed for tests).
StatusOr<PathConstraint> PathFromProto(const v1::PathConstraint& p);
StatusOr<PoseConstraint> PosesFromProto(const v1::PoseConstraint& p, const Dataset& ds);

}  // namespace essgraph::server
