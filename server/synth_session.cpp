#include "synth_session.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "codec/frame_codec.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/metric/pose_distance.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/resolve_constraints.h"

namespace essgraph::server {

std::size_t FrameCacheKeyHash::operator()(const FrameCacheKey& k) const {
  std::uint64_t h = k.dataset * 0x9E3779B97F4A7C15ULL;
  for (std::uint64_t v : {std::uint64_t(k.kind) << 8 | k.bits, k.frame, k.prev, k.prev2})
    h = (h ^ v) * 0xBF58476D1CE4E5B9ULL ^ (h >> 29);
  return static_cast<std::size_t>(h);
}

std::uint64_t LocalFrameIdOf(bool blended, std::uint32_t source, long long edge, std::uint32_t step) {
  // Originals: the global frame id (< 2^32). Blends: top bit set, edge above 24 bits of step.
  if (!blended) return source;
  return (std::uint64_t(1) << 63) | (std::uint64_t(edge) << 24) | (step & 0xFFFFFFu);
}

std::shared_ptr<const CachedFrame> EncodedFrameCache::Get(const FrameCacheKey& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = index_.find(key);
  if (it == index_.end()) {
    ++misses_;
    return nullptr;
  }
  lru_.splice(lru_.begin(), lru_, it->second);
  ++hits_;
  return it->second->second;
}

void EncodedFrameCache::Put(const FrameCacheKey& key, std::shared_ptr<const CachedFrame> frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index_.count(key) || frame->draco.size() > budget_) return;
  lru_.emplace_front(key, frame);
  index_[key] = lru_.begin();
  bytes_ += frame->draco.size();
  while (bytes_ > budget_ && !lru_.empty()) {
    bytes_ -= lru_.back().second->draco.size();
    index_.erase(lru_.back().first);
    lru_.pop_back();
  }
}

std::size_t EncodedFrameCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

std::shared_ptr<const Plan> PlanCache::Get(const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = index_.find(key);
  if (it == index_.end()) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second);
  ++hits_;
  return it->second->second;
}

void PlanCache::Put(const std::string& key, std::shared_ptr<const Plan> plan) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index_.count(key) || capacity_ == 0) return;
  lru_.emplace_front(key, std::move(plan));
  index_[key] = lru_.begin();
  while (lru_.size() > capacity_) {
    index_.erase(lru_.back().first);
    lru_.pop_back();
  }
}

namespace {

std::span<const float> Span(const FramePositions& p) { return {p.data(), static_cast<std::size_t>(p.size())}; }

StatusOr<CachedFrame> Encoded(const essgraph::Status& st, const codec::EncodedFrame& enc, int order = 0) {
  if (!st.ok()) return st;
  return CachedFrame{std::string(enc.bytes.begin(), enc.bytes.end()), static_cast<std::uint32_t>(order)};
}

}  // namespace

DatasetGridInfo DatasetGrid(const ServingDataset& ds) {
  // Once per dataset content (a few ms over every frame); bounded by the datasets a server serves.
  static std::mutex mutex;
  static std::unordered_map<std::uint64_t, DatasetGridInfo> memo;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = memo.find(ds.content_hash); it != memo.end()) return it->second;
  }
  DatasetGridInfo g;
  for (std::uint32_t f = 0; f < ds.dataset.num_frames(); ++f) {
    const FrameView v = ds.dataset.frame(FrameId(f));
    const std::span<const float> xyz(v.data(), static_cast<std::size_t>(v.size()));
    g.extent_m = std::max(g.extent_m, codec::QuantisationRange(xyz));
    for (float x : xyz) g.max_abs_m = std::max(g.max_abs_m, double(std::abs(x)));
  }
  std::lock_guard<std::mutex> lock(mutex);
  memo.emplace(ds.content_hash, g);
  return g;
}

int MaxGridBits(const DatasetGridInfo& g) {
  if (!(g.extent_m > 0)) return 0;
  int bits = 0;
  while (bits < codec::kMaxQuantisationBits &&
         2 * g.max_abs_m / codec::GridStep(g.extent_m, bits + 1) <= double(codec::kMaxGridValue))
    ++bits;
  return bits;
}

StatusOr<PathConstraint> PathFromProto(const v1::PathConstraint& p) {
  // Rebuild the documented JSON's semantics field for field, then reuse its validation.
  PathConstraint c;
  if (p.points_size() > 0 && p.points_xyz_size() > 0)
    return InvalidArgumentError("path: give points or points_xyz, not both");
  const std::size_t n = p.points_size() > 0 ? p.points_size() : p.points_xyz_size() / 3;
  if (p.points_xyz_size() % 3) return InvalidArgumentError("path: points_xyz length must be a multiple of 3");
  if (n < 2) return InvalidArgumentError("path: 'points' needs at least 2 points, got " + std::to_string(n));
  if (n > kMaxPathPoints)
    return InvalidArgumentError("path: " + std::to_string(n) + " points, at most " + std::to_string(kMaxPathPoints) +
                                " are accepted");
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d v = p.points_size() > 0
                            ? Eigen::Vector3d(p.points(i).x(), p.points(i).y(), p.points(i).z())
                            : Eigen::Vector3d(p.points_xyz(3 * i), p.points_xyz(3 * i + 1), p.points_xyz(3 * i + 2));
    if (!v.allFinite()) return InvalidArgumentError("path: points[" + std::to_string(i) + "] is not finite");
    c.points.push_back(v);
  }
  const double L = c.length();
  if (!(L > 1e-6)) return InvalidArgumentError("path: the points have no horizontal extent");
  if (L > kMaxPathLengthM) return InvalidArgumentError("path: longer than " + std::to_string(kMaxPathLengthM) + " m");
  if (p.behaviours_size() > static_cast<int>(kMaxBehaviours)) return InvalidArgumentError("path: too many behaviours");
  for (int i = 0; i < p.behaviours_size(); ++i) {
    const auto& b = p.behaviours(i);
    const std::string w = "path: behaviours[" + std::to_string(i) + "]";
    if (b.label().empty()) return InvalidArgumentError(w + " needs a non-empty 'label'");
    BehaviourInterval bi{b.label(), b.from_m(), b.to_m() > 0 ? b.to_m() : L};
    if (!std::isfinite(bi.from_m) || !std::isfinite(bi.to_m) || bi.from_m < 0 || bi.to_m <= bi.from_m)
      return InvalidArgumentError(w + ": need 0 <= from_m < to_m");
    c.behaviours.push_back(bi);
  }
  c.speed_mps = p.speed_mps();
  if (!std::isfinite(c.speed_mps) || c.speed_mps < 0 || c.speed_mps > 20)
    return InvalidArgumentError("path: speed_mps must be in [0, 20]");
  return c;
}

StatusOr<PoseConstraint> PosesFromProto(const v1::PoseConstraint& p, const Dataset& ds) {
  PoseConstraint c;
  c.tolerance_s = p.has_tolerance_s() ? p.tolerance_s() : 0.1;
  if (!std::isfinite(c.tolerance_s) || c.tolerance_s < 0 || c.tolerance_s > 60)
    return InvalidArgumentError("poses: tolerance_s must be in [0, 60]");
  if (p.poses_size() == 0) return InvalidArgumentError("poses: 'poses' is empty");
  if (p.poses_size() > static_cast<int>(kMaxPoses)) return InvalidArgumentError("poses: too many poses");
  const std::uint32_t n = ds.num_frames();
  std::vector<PoseFeatures> features;
  for (int i = 0; i < p.poses_size(); ++i) {
    const auto& t = p.poses(i);
    const std::string w = "poses: poses[" + std::to_string(i) + "]";
    PoseTarget pt;
    pt.time_s = t.time_s();
    if (!std::isfinite(pt.time_s) || pt.time_s < 0 || pt.time_s > kMaxDurationS)
      return InvalidArgumentError(w + ".time_s out of range");
    if (!c.poses.empty() && pt.time_s <= c.poses.back().time_s)
      return InvalidArgumentError(w + ".time_s must be later than the previous pose's");
    if (t.has_mesh()) {
      // Matched to the nearest frame: write the bytes to a private temporary file for the loaders.
      const std::string ext = t.mesh().format() == v1::MESH_FORMAT_PLY   ? ".ply"
                              : t.mesh().format() == v1::MESH_FORMAT_OFF ? ".off"
                                                                         : ".obj";
      std::random_device rd;
      const auto tmp = std::filesystem::temp_directory_path() / ("essgraph-pose-" + std::to_string(rd()) + ext);
      { std::ofstream(tmp, std::ios::binary) << t.mesh().content(); }
      auto mesh = ReadMeshFile(tmp);
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      if (!mesh.ok()) return InvalidArgumentError(w + ".mesh (" + t.mesh().name() + "): " + mesh.status().message());
      StatusOr<std::uint32_t> nearest = NearestFrame(ds, *mesh, features);
      if (!nearest.ok()) return nearest.status().WithContext(w + ".mesh");
      pt.frame = *nearest;
    } else if (t.target_case() == v1::PoseTarget::kFrame) {
      if (t.frame() < 0 || t.frame() >= n)
        return InvalidArgumentError(w + ".frame " + std::to_string(t.frame()) + " out of range (dataset has " +
                                    std::to_string(n) + " frames)");
      pt.frame = t.frame();
    } else {
      return InvalidArgumentError(w + " needs a frame or a mesh");
    }
    c.poses.push_back(pt);
  }
  return c;
}

StatusOr<std::unique_ptr<SynthSession>> SynthSession::Create(std::shared_ptr<const ServingDataset> ds,
                                                             const v1::SynthesizeRequest& req, EncodedFrameCache* cache,
                                                             const SessionLimits& limits, PlanCache* plans,
                                                             const std::atomic<bool>* cancel) {
  std::unique_ptr<SynthSession> s(new SynthSession());
  s->ds_ = ds;
  s->cache_ = cache;
  s->bits_ = req.encoding().quantization_bits() == 0 ? 14 : static_cast<int>(req.encoding().quantization_bits());
  // Capped at 20: Draco's entropy coder slows down sharply above ~20 bits (22 s a frame at 30 bits),
  // so more would let one request take a core for minutes; 20 bits is 1 um on a 2 m character.
  if (s->bits_ < 1 || s->bits_ > kMaxServedBits)
    return InvalidArgumentError("encoding.quantization_bits must be in 1.." + std::to_string(kMaxServedBits));
  const v1::FrameEncoding asked = req.encoding().encoding();
  if (asked == v1::FRAME_ENCODING_EDGEBREAKER)
    return InvalidArgumentError(
        "encoding: EDGEBREAKER reorders vertices; frames are sent with TEMPORAL_GRID or SEQUENTIAL_POINT_CLOUD only");
  if (req.encoding().keyframe_interval() > 3600)
    return InvalidArgumentError("encoding.keyframe_interval must be in 0..3600 frames");
  // Everything but an explicit SEQUENTIAL_POINT_CLOUD (UNSPECIFIED, TEMPORAL_GRID, values this server
  // does not know) gets the temporal grid when the dataset fits it at these bits.
  if (asked != v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD) {
    const DatasetGridInfo grid = DatasetGrid(*ds);
    const int max_bits = MaxGridBits(grid);
    if (s->bits_ <= max_bits) {
      s->temporal_ = true;
      s->grid_step_ = codec::GridStep(grid.extent_m, s->bits_);
      s->keyframe_interval_ = req.encoding().keyframe_interval() > 0 ? req.encoding().keyframe_interval()
                                                                     : std::max(1u, limits.default_keyframe_interval);
    } else if (asked == v1::FRAME_ENCODING_TEMPORAL_GRID) {
      return InvalidArgumentError("encoding: TEMPORAL_GRID holds this dataset at up to " + std::to_string(max_bits) +
                                  " quantization_bits, not " + std::to_string(s->bits_) +
                                  " (the int32 grid would overflow); use fewer bits or SEQUENTIAL_POINT_CLOUD");
    }
  }
  // A work budget (deterministic: the same request, the same plan, whatever the load; the plan cache
  // and essgraph synth agree), with the wall clock only as a backstop.
  SearchOptions so =
      SearchOptionsForBudget(req.search_budget_ms() > 0 ? std::min<double>(req.search_budget_ms(), limits.max_budget_ms)
                                                        : limits.default_budget_ms);
  so.cancel = cancel;
  StatusOr<Plan> plan = InternalError("no plan");
  std::optional<PathConstraint> path;
  std::string key;
  if (plans) {
    v1::SynthesizeRequest k = req;
    k.clear_encoding();
    k.clear_range();
    k.set_dataset(std::to_string(ds->content_hash));
    k.SerializeToString(&key);
    if (auto cached = plans->Get(key)) plan = *cached;
  }
  if (plan.ok()) {
    s->constraint_size_ = req.has_path() ? std::max(req.path().points_size(), req.path().points_xyz_size() / 3)
                                         : req.poses().poses_size();
  } else if (req.has_path()) {
    ESSGRAPH_ASSIGN_OR_RETURN(path, PathFromProto(req.path()));
    s->constraint_size_ = path->points.size();
    plan = PlanPath(ds->dataset, ds->graph, ds->index, *path, so);
  } else if (req.has_poses()) {
    ESSGRAPH_ASSIGN_OR_RETURN(PoseConstraint poses, PosesFromProto(req.poses(), ds->dataset));
    s->constraint_size_ = poses.poses.size();
    plan = PlanPoses(ds->dataset, ds->graph, ds->index, poses, so);
  } else {
    return InvalidArgumentError("request has no constraint: set 'path' or 'poses'");
  }
  if (!plan.ok()) return plan.status();
  if (plans && !key.empty()) plans->Put(key, std::make_shared<const Plan>(*plan));
  const std::uint32_t total = plan->frames;
  s->first_ = req.has_range() ? std::min(req.range().first(), total) : 0;
  s->count_ = total - s->first_;
  if (req.has_range() && req.range().count() > 0) s->count_ = std::min(s->count_, req.range().count());
  // Header.
  v1::Header& h = s->header_;
  const Topology& topo = ds->dataset.topology;
  h.mutable_triangles()->Reserve(static_cast<int>(topo.triangles.size() * 3));
  for (const Triangle& t : topo.triangles)
    for (std::uint32_t v : t) h.add_triangles(v);
  h.set_vertex_count(topo.num_vertices);
  h.set_fps(ds->index.fps);
  h.set_frame_count(s->count_);
  h.set_plan_frames(total);
  h.set_first_index(s->first_);
  for (const PlanSegment& seg : plan->segments) {
    auto* ps = h.add_segments();
    ps->set_kind(seg.kind == StepKind::kOriginal ? v1::SEGMENT_KIND_ORIGINAL : v1::SEGMENT_KIND_TRANSITION);
    ps->set_clip(seg.clip);
    ps->set_label(seg.label);
    ps->set_first_frame(seg.first_frame);
    ps->set_last_frame(seg.last_frame);
    ps->set_frames(seg.frames);
    ps->set_start_index(seg.start_index);
  }
  h.set_cost(plan->cost);
  h.set_cost_absolute(plan->cost_absolute);
  h.set_path_error_mean_m(plan->path_error_mean_m);
  h.set_path_error_max_m(plan->path_error_max_m);
  h.set_path_remaining_m(plan->path_remaining_m);
  h.set_label_mismatch_frames(plan->label_mismatch_frames);
  for (double e : plan->timing_error_frames) h.add_timing_error_frames(e);
  h.set_timing_error_max_frames(plan->timing_error_max_frames);
  h.set_optimal(plan->optimal);
  h.set_search_ms(plan->search_ms);
  h.set_expansions(plan->expansions);
  h.set_dataset(ds->dataset.name);
  h.set_content_hash(ds->content_hash);
  h.mutable_encoding()->set_quantization_bits(s->bits_);
  if (s->temporal_) {
    h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_TEMPORAL_GRID);
    h.mutable_encoding()->set_keyframe_interval(s->keyframe_interval_);
    h.set_grid_step_m(s->grid_step_);
  } else {
    h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  }
  for (const PlanSegment& seg : plan->segments) s->segment_starts_.push_back(seg.start_index);
  for (const Eigen::Vector2d& p : PlanRootTrajectory(ds->graph, ds->index, *plan)) {
    h.add_root_trajectory_xz(static_cast<float>(p.x()));
    h.add_root_trajectory_xz(static_cast<float>(p.y()));
  }
  ESSGRAPH_ASSIGN_OR_RETURN(MotionStream stream,
                            MotionStream::Create(ds->dataset, ds->graph, ds->index, *ds->interpolation, *plan));
  s->stream_.emplace(std::move(stream));
  ESSGRAPH_RETURN_IF_ERROR(s->stream_->SkipTo(s->first_));
  return s;
}

StatusOr<v1::Frame> SynthSession::Next() {
  if (done()) return OutOfRangeError("all frames sent");
  ESSGRAPH_ASSIGN_OR_RETURN(StreamFrame f, stream_->Next(/*positions=*/false));
  v1::Frame out;
  out.set_index(f.index);
  out.set_source_frame(f.source);
  out.set_blended(f.blended);
  out.set_blend_weight(static_cast<float>(f.blend_weight));
  auto* pl = out.mutable_placement();
  pl->set_yaw_rad(f.placement.yaw());
  pl->set_x_m(f.placement.t.x());
  pl->set_z_m(f.placement.t.y());
  // Original frames travel in their clip's own coordinates, blended frames in their target clip's: both
  // are independent of the plan, so their encodings are cached (FrameCacheKey).
  LocalFrame local;
  local.id = LocalFrameIdOf(f.blended, f.source, f.edge, f.step);
  local.blended = f.blended;
  local.source = f.source;
  local.edge = f.edge;
  local.step = f.step;
  local.yaw = pl->yaw_rad();
  local.x = pl->x_m();
  local.z = pl->z_m();
  if (temporal_) {
    ESSGRAPH_RETURN_IF_ERROR(EncodeTemporal(std::move(local), f.index, &out));
  } else {
    ESSGRAPH_RETURN_IF_ERROR(EncodeSequential(local, &out));
  }
  ++sent_;
  return out;
}

StatusOr<FramePositions> SynthSession::Positions(const LocalFrame& f) const {
  if (!f.blended) return FramePositions(ds_->dataset.frame(FrameId(f.source)));
  return TransitionFrameLocal(ds_->dataset, ds_->graph, ds_->index, *ds_->interpolation,
                              static_cast<std::size_t>(f.edge), f.step);
}

StatusOr<std::shared_ptr<const CachedFrame>> SynthSession::Cached(
    const FrameCacheKey& key, const std::function<StatusOr<CachedFrame>()>& encode) {
  std::shared_ptr<const CachedFrame> frame = cache_ ? cache_->Get(key) : nullptr;
  if (frame) return frame;
  ESSGRAPH_ASSIGN_OR_RETURN(CachedFrame enc, encode());
  frame = std::make_shared<const CachedFrame>(std::move(enc));
  if (cache_) cache_->Put(key, frame);
  return frame;
}

Status SynthSession::EncodeSequential(const LocalFrame& f, v1::Frame* out) {
  const FrameCacheKey key{ds_->content_hash, FrameCacheKind::kSequential, static_cast<std::uint8_t>(bits_), f.id};
  ESSGRAPH_ASSIGN_OR_RETURN(auto frame, Cached(key, [&]() -> StatusOr<CachedFrame> {
                              ESSGRAPH_ASSIGN_OR_RETURN(FramePositions local, Positions(f));
                              codec::EncodeOptions o;
                              o.quantization_bits = bits_;
                              codec::EncodedFrame enc;
                              const essgraph::Status st = codec::EncodePositions(
                                  Span(local), static_cast<std::uint32_t>(local.rows()), o, &enc);
                              return Encoded(st, enc);
                            }));
  out->set_draco(frame->draco);
  return Status::Ok();
}

Status SynthSession::Grid(LocalFrame& f) const {
  if (f.has_grid) return Status::Ok();
  ESSGRAPH_ASSIGN_OR_RETURN(FramePositions local, Positions(f));
  if (essgraph::Status st = codec::QuantiseToGrid(Span(local), grid_step_, &f.grid); !st.ok()) return st;
  f.has_grid = true;
  return Status::Ok();
}

Status SynthSession::EncodeTemporal(LocalFrame f, std::uint32_t index, v1::Frame* out) {
  // Keyframes: the stream's first frame (ranges), a segment start, a change of local coordinates (the
  // placement differs: junctions, cyclic wraps), and keyframe_interval_ frames after the last one.
  // Everything else is a delta within one segment in one local frame, which keeps its cache key a
  // function of the frame (see FrameCacheKey). Second order only when the previous frame is a delta
  // too: then both predecessors are in this frame's local coordinates.
  const LocalFrame& prev = history_[0];
  const bool moved = history_size_ == 0 || prev.yaw != f.yaw || prev.x != f.x || prev.z != f.z;
  const bool segment_start = std::binary_search(segment_starts_.begin(), segment_starts_.end(), index);
  f.keyframe = moved || segment_start || since_keyframe_ >= keyframe_interval_;
  const bool second = !f.keyframe && history_size_ >= 2 && !prev.keyframe;
  FrameCacheKey key{ds_->content_hash, f.keyframe ? FrameCacheKind::kGridKeyframe : FrameCacheKind::kGridDelta,
                    static_cast<std::uint8_t>(bits_), f.id};
  if (!f.keyframe) {
    key.prev = prev.id;
    key.prev2 = second ? history_[1].id : kNoFrame;
  }
  const auto nv = static_cast<std::uint32_t>(ds_->dataset.num_vertices());
  ESSGRAPH_ASSIGN_OR_RETURN(auto frame, Cached(key, [&]() -> StatusOr<CachedFrame> {
                              ESSGRAPH_RETURN_IF_ERROR(Grid(f));
                              codec::EncodedFrame enc;
                              if (f.keyframe) return Encoded(codec::EncodeKeyframe(f.grid, nv, {}, &enc), enc);
                              ESSGRAPH_RETURN_IF_ERROR(Grid(history_[0]));
                              if (second) ESSGRAPH_RETURN_IF_ERROR(Grid(history_[1]));
                              int order = 1;
                              const essgraph::Status st =
                                  codec::EncodeDelta(f.grid, history_[0].grid,
                                                     second ? std::span<const std::int32_t>(history_[1].grid)
                                                            : std::span<const std::int32_t>(),
                                                     nv, {}, &enc, &order);
                              return Encoded(st, enc, order);
                            }));
  out->set_draco(frame->draco);
  out->set_keyframe(f.keyframe);
  out->set_delta_order(f.keyframe ? 0 : frame->delta_order);
  since_keyframe_ = f.keyframe ? 1 : since_keyframe_ + 1;
  history_[1] = std::move(history_[0]);
  history_[0] = std::move(f);
  history_size_ = std::min(history_size_ + 1, 2);
  return Status::Ok();
}

}  // namespace essgraph::server
