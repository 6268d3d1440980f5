// One Synthesize request as a plain object (no gRPC): validation of the wire request, the plan, the
// header, then frames one at a time, each Draco-encoded in its clip's local frame plus a placement:
// TEMPORAL_GRID keyframes and deltas by default, SEQUENTIAL_POINT_CLOUD frames on request.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <unordered_map>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/synth/path_search.h"
#include "essgraph/v1/essgraph.pb.h"
#include "registry.h"

namespace essgraph::server {

/// What a cached encoding is an encoding of. Frames are named in their own local coordinates by a
/// LocalFrameId (LocalFrameIdOf): dataset frame f in its clip's coordinates, or step t of transition
/// edge e in its target clip's coordinates; those are independent of where a plan puts them, so one
/// encoding serves every stream that shows the frame.
/// - kSequential: (frame, bits).
/// - kGridKeyframe: (frame, bits) on the dataset's grid.
/// - kGridDelta: (frame, previous frame of the stream, the one before it or kNoFrame, bits). The
///   session sends a delta only within one segment in one local frame (SynthSession), so for an original
///   frame f these are its clip's f-1 (and f-2), for a blend step t of edge e they are steps t-1 (and
///   t-2) of e: the key is still a function of (frame, bits) and of whether second order was allowed.
/// Every kind is bounded by the same byte budget (LRU).
enum class FrameCacheKind : std::uint8_t { kSequential = 0, kGridKeyframe = 1, kGridDelta = 2 };
inline constexpr std::uint64_t kNoFrame = ~std::uint64_t(0);

struct FrameCacheKey {
  std::uint64_t dataset = 0;  ///< content hash
  FrameCacheKind kind = FrameCacheKind::kSequential;
  std::uint8_t bits = 0;
  std::uint64_t frame = kNoFrame, prev = kNoFrame, prev2 = kNoFrame;  ///< LocalFrameIds
  bool operator==(const FrameCacheKey&) const = default;
};
struct FrameCacheKeyHash {
  std::size_t operator()(const FrameCacheKey& k) const;
};

/// A dataset frame f (original) or step t of transition edge e (blended), as a LocalFrameId.
std::uint64_t LocalFrameIdOf(bool blended, std::uint32_t source, long long edge, std::uint32_t step);

/// One encoded frame: the Draco bytes, and for grid deltas the order the encoder chose (Frame.delta_order).
struct CachedFrame {
  std::string draco;
  std::uint32_t delta_order = 0;
};

/// Bounded cache of encoded frames (FrameCacheKey above): LRU within a byte budget.
class EncodedFrameCache {
 public:
  explicit EncodedFrameCache(std::size_t budget_bytes) : budget_(budget_bytes) {}
  std::shared_ptr<const CachedFrame> Get(const FrameCacheKey& key);
  void Put(const FrameCacheKey& key, std::shared_ptr<const CachedFrame> frame);
  std::size_t bytes() const;
  std::uint64_t hits() const { return hits_; }
  std::uint64_t misses() const { return misses_; }

 private:
  std::size_t budget_;
  mutable std::mutex mutex_;
  std::list<std::pair<FrameCacheKey, std::shared_ptr<const CachedFrame>>> lru_;
  std::unordered_map<FrameCacheKey, decltype(lru_)::iterator, FrameCacheKeyHash> index_;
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
  std::uint64_t misses() const { return misses_; }
  std::size_t size() const;  ///< plans held

 private:
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::list<std::pair<std::string, std::shared_ptr<const Plan>>> lru_;
  std::unordered_map<std::string, decltype(lru_)::iterator> index_;
  std::atomic<std::uint64_t> hits_{0}, misses_{0};
};

/// Largest quantisation a request may ask for (see SynthSession::Create).
inline constexpr int kMaxServedBits = 20;

struct SessionLimits {
  /// Plan search budget of a request that does not ask for one (a work budget: SearchOptionsForBudget).
  /// 50 ms: a worst case near 50 ms, so the first frame meets the latency goal under load, for 0.1 m
  /// more mean path deviation than an unbounded search (BENCHMARKS.md, "Plan search budget").
  double default_budget_ms = 50;
  double max_budget_ms = 10000;
  /// TEMPORAL_GRID: keyframe interval of a request that does not ask for one (frames). 30: one second
  /// at 30 fps bounds what a client that loses its place must wait for, for about 1/30 of a keyframe's
  /// extra bytes per frame (BENCHMARKS.md "Frame codec").
  std::uint32_t default_keyframe_interval = 30;
};

/// What the temporal grid needs of a dataset: the largest single-frame bounding-box extent (the grid
/// step is extent / 2^bits) and the largest |coordinate| of any frame in its clip's coordinates (whether
/// the grid's int32 range holds the dataset at some bits). Computed once per dataset content.
struct DatasetGridInfo {
  double extent_m = 0;
  double max_abs_m = 0;
};
DatasetGridInfo DatasetGrid(const ServingDataset& ds);
/// Bits up to which the grid's int32 range holds every coordinate of the dataset: |x| / step stays
/// within kMaxGridValue with a factor 2 of margin (blends in target coordinates place the source frame
/// by the inverse junction alignment, a little outside the target clip's own coordinates). Above them
/// an UNSPECIFIED request gets SEQUENTIAL_POINT_CLOUD and an explicit TEMPORAL_GRID is refused.
int MaxGridBits(const DatasetGridInfo& grid);

/// A constraint in core form with what keys the plan cache: its meaning (the normalised constraint,
/// the dataset's content, the budget), not the request's bytes.
struct ResolvedConstraint {
  std::optional<PathConstraint> path;
  std::optional<PoseConstraint> poses;
  std::string key;
  std::size_t size = 0;  ///< points or poses (logs)
};
StatusOr<ResolvedConstraint> ResolveConstraint(const v1::SynthesizeRequest& req, const ServingDataset& ds,
                                               double budget_ms);

/// What a steering command did (SynthSession::Steer).
struct SteerOutcome {
  std::uint32_t takes_over_at = 0;  ///< output index of the new plan's first frame
  double search_ms = 0;
};

/// How a session is driven.
struct SessionMode {
  /// Stream while planning (SynthesizeRequest.live): a path plan's header goes out after its first
  /// horizon, the rest arrives in PlanUpdate messages. Pose plans and cached plans are whole anyway.
  bool live = false;
  /// Drive: always live (steering can extend any plan), and `range` is ignored.
  bool drive = false;
};

class SynthSession {
 public:
  /// Validates the request against the dataset and plans (live: the first horizon only). Errors carry
  /// gRPC-compatible codes.
  static StatusOr<std::unique_ptr<SynthSession>> Create(std::shared_ptr<const ServingDataset> ds,
                                                        const v1::SynthesizeRequest& req, EncodedFrameCache* cache,
                                                        const SessionLimits& limits, PlanCache* plans = nullptr,
                                                        const std::atomic<bool>* cancel = nullptr,
                                                        SessionMode mode = {});
  const v1::Header& header() const { return header_; }
  /// Every frame of the stream has been produced (live: the plan is complete and all its frames sent).
  bool done() const;
  /// A frame can be produced now (live: one is decided and not yet sent).
  bool frame_ready() const;
  /// The next frame message. OUT_OF_RANGE when done; UNAVAILABLE when live and not yet decided.
  StatusOr<v1::Frame> Next();
  std::uint32_t frames_sent() const { return sent_; }
  std::size_t constraint_size() const { return constraint_size_; }

  // Live sessions. Planning calls (PlanMore, Steer) come one at a time (the caller serialises them);
  // they may run while another thread calls Next().
  bool live() const { return live_; }
  /// Frames decided but not yet sent; and whether more will be decided.
  std::uint32_t frames_ahead() const;
  /// Output index of the next frame Next() produces.
  std::uint32_t next_index() const;
  bool complete() const;
  /// Plans and commits the next horizon; the PlanUpdate that describes it (to send before its frames).
  StatusOr<v1::PlanUpdate> PlanMore();
  /// Applies a Drive command: replans from the first step boundary at least `margin` frames after the
  /// last frame produced. On error the current plan goes on unchanged. `update` receives the PlanUpdate
  /// of the new plan.
  StatusOr<SteerOutcome> Steer(const v1::DriveRequest& cmd, std::uint32_t margin, v1::PlanUpdate* update);
  /// Frames below `frames` may be sent: the caller has queued the update that describes them (so a
  /// client always has the plan of a frame before the frame). Live sessions start with the header's.
  void Release(std::uint32_t frames);

 private:
  SynthSession() = default;
  /// A frame of this stream in its local coordinates (what LocalFrameIdOf names), with its grid once
  /// computed: the temporal grid's delta needs the previous frames' grids, computed again only when
  /// those frames came from the cache.
  struct LocalFrame {
    std::uint64_t id = kNoFrame;
    bool blended = false;
    std::uint32_t source = 0;
    long long edge = -1;
    std::uint32_t step = 0;
    double yaw = 0, x = 0, z = 0;  ///< placement
    bool keyframe = false;
    bool has_grid = false;
    std::vector<std::int32_t> grid;
  };
  Status SetEncoding(const v1::SynthesizeRequest& req, const SessionLimits& limits);
  void FillHeader(const Plan& plan);
  /// Under mutex_: the PlanUpdate for the plan as it stands (trajectory from the first frame not yet
  /// described).
  v1::PlanUpdate UpdateLocked(std::uint32_t replaced_from);
  /// Under mutex_: the stream's plan becomes `plan` (same frames up to the cursor); its trajectory from
  /// frame `from` on is `tail`.
  Status SpliceLocked(Plan plan, std::uint32_t from, const std::vector<Eigen::Vector2d>& tail);
  StatusOr<FramePositions> Positions(const LocalFrame& f) const;
  StatusOr<std::shared_ptr<const CachedFrame>> Cached(const FrameCacheKey& key,
                                                      const std::function<StatusOr<CachedFrame>()>& encode);
  Status EncodeSequential(const LocalFrame& f, v1::Frame* out);
  Status EncodeTemporal(LocalFrame f, v1::Frame* out);
  Status Grid(LocalFrame& f) const;

  std::shared_ptr<const ServingDataset> ds_;
  EncodedFrameCache* cache_ = nullptr;
  PlanCache* plans_ = nullptr;
  std::optional<MotionStream> stream_;
  v1::Header header_;
  int bits_ = 14;
  bool temporal_ = false;
  bool omit_topology_ = false;  ///< the request's topology_hash is the dataset's
  double grid_step_ = 0;
  std::uint32_t keyframe_interval_ = 30;
  LocalFrame history_[2];  ///< [0] the previous frame sent, [1] the one before
  int history_size_ = 0;
  std::uint32_t since_keyframe_ = 0;  ///< frames sent since the last keyframe
  std::uint32_t first_ = 0, count_ = 0, sent_ = 0;
  std::size_t constraint_size_ = 0;

  // Live state. mutex_ guards the stream's plan and cursor, segment_starts_, trajectory_, complete_.
  bool live_ = false;
  mutable std::mutex mutex_;
  std::vector<std::uint32_t> segment_starts_;  ///< output indices, increasing
  std::optional<PathPlanner> planner_;         ///< the current generation's path planner (none: pose plan)
  Plan generation_plan_;                       ///< pose generations: their plan (figures for updates)
  std::vector<Eigen::Vector2d> trajectory_;    ///< root (x, z) of every decided frame
  std::uint32_t described_ = 0;                ///< frames whose trajectory an update or the header carried
  std::uint32_t generation_ = 0;               ///< the command whose plan runs (0: the opening request)
  std::uint32_t generation_start_ = 0;         ///< output index where that plan's frame 0 is
  bool complete_ = true;
  bool steered_ = false;
  std::uint32_t released_ = std::numeric_limits<std::uint32_t>::max();  ///< frames that may be sent
  std::string plan_key_;  ///< the plan cache's key of the opening request (live: put when complete)
  const std::atomic<bool>* cancel_ = nullptr;
  SearchOptions search_;
};

/// The constraint of a request in core form (exposed for tests).
StatusOr<PathConstraint> PathFromProto(const v1::PathConstraint& p);
StatusOr<PoseConstraint> PosesFromProto(const v1::PoseConstraint& p, const Dataset& ds);

}  // namespace essgraph::server
