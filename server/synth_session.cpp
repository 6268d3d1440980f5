#include "synth_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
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
  if (it == index_.end()) {
    ++misses_;
    return nullptr;
  }
  lru_.splice(lru_.begin(), lru_, it->second);
  ++hits_;
  return it->second->second;
}

std::size_t PlanCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lru_.size();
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
      if (!mesh.ok()) {
        // The loaders name the file they read: the client's name, not this server's temporary path.
        std::string why = mesh.status().message();
        const std::string name = t.mesh().name().empty() ? "mesh" : t.mesh().name();
        for (std::size_t at; (at = why.find(tmp.string())) != std::string::npos;)
          why.replace(at, tmp.string().size(), name);
        return InvalidArgumentError(w + ".mesh (" + name + "): " + why);
      }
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

namespace {

void AppendBytes(std::string& key, const void* p, std::size_t n) { key.append(static_cast<const char*>(p), n); }
template <typename T>
void AppendValue(std::string& key, const T& v) {
  AppendBytes(key, &v, sizeof v);
}
void AppendString(std::string& key, const std::string& v) {
  AppendValue(key, v.size());
  key += v;
}

void FillSegments(const Plan& plan, google::protobuf::RepeatedPtrField<v1::PlanSegment>* out) {
  for (const PlanSegment& seg : plan.segments) {
    auto* ps = out->Add();
    ps->set_kind(seg.kind == StepKind::kOriginal ? v1::SEGMENT_KIND_ORIGINAL : v1::SEGMENT_KIND_TRANSITION);
    ps->set_clip(seg.clip);
    ps->set_label(seg.label);
    ps->set_first_frame(seg.first_frame);
    ps->set_last_frame(seg.last_frame);
    ps->set_frames(seg.frames);
    ps->set_start_index(seg.start_index);
  }
}

/// The plan's figures, in a Header or a PlanUpdate (the same field names): the cost of `whole` (the
/// stream's plan), the search's figures of `gen` (the plan generation running).
template <typename M>
void FillFigures(const Plan& whole, const Plan& gen, M* m) {
  m->set_cost(whole.cost);
  m->set_cost_absolute(whole.cost_absolute);
  m->set_path_error_mean_m(gen.path_error_mean_m);
  m->set_path_error_max_m(gen.path_error_max_m);
  m->set_path_remaining_m(gen.path_remaining_m);
  m->set_label_mismatch_frames(gen.label_mismatch_frames);
  m->set_optimal(gen.optimal);
  m->set_search_ms(gen.search_ms);
  m->set_expansions(gen.expansions);
  m->set_cut(gen.cut);
}

/// The rest of `path` from arc length s on, with `label` over all of it (a behaviour command).
PathConstraint RestOfPath(const PathConstraint& path, double s, const std::string& label) {
  PathConstraint rest;
  const Eigen::Vector2d p0 = path.point_at(s);
  rest.points.emplace_back(p0.x(), 0.0, p0.y());
  double cum = 0;
  for (std::size_t i = 1; i < path.points.size(); ++i) {
    const Eigen::Vector3d& a = path.points[i - 1];
    const Eigen::Vector3d& b = path.points[i];
    cum += Eigen::Vector2d(b.x() - a.x(), b.z() - a.z()).norm();
    if (cum > s + 1e-6) rest.points.push_back(b);
  }
  if (rest.points.size() < 2) {  // at the end already: a short stretch straight on
    Eigen::Vector2d tangent;
    path.point_at(path.length(), &tangent);
    rest.points.emplace_back(p0.x() + 0.5 * tangent.x(), 0.0, p0.y() + 0.5 * tangent.y());
  }
  rest.speed_mps = path.speed_mps;
  rest.behaviours.push_back({label, 0.0, rest.length()});
  return rest;
}

}  // namespace

StatusOr<ResolvedConstraint> ResolveConstraint(const v1::SynthesizeRequest& req, const ServingDataset& ds,
                                               double budget_ms) {
  ResolvedConstraint r;
  AppendValue(r.key, ds.content_hash);
  AppendValue(r.key, budget_ms);
  if (req.has_path()) {
    ESSGRAPH_ASSIGN_OR_RETURN(PathConstraint path, PathFromProto(req.path()));
    r.size = path.points.size();
    r.key += 'P';
    AppendValue(r.key, path.points.size());
    for (const Eigen::Vector3d& p : path.points) AppendBytes(r.key, p.data(), 3 * sizeof(double));
    AppendValue(r.key, path.behaviours.size());
    for (const BehaviourInterval& b : path.behaviours) {
      AppendString(r.key, b.label);
      AppendValue(r.key, b.from_m);
      AppendValue(r.key, b.to_m);
    }
    AppendValue(r.key, path.speed_mps);
    r.path = std::move(path);
  } else if (req.has_poses()) {
    ESSGRAPH_ASSIGN_OR_RETURN(PoseConstraint poses, PosesFromProto(req.poses(), ds.dataset));
    r.size = poses.poses.size();
    r.key += 'Q';
    AppendValue(r.key, poses.tolerance_s);
    for (const PoseTarget& t : poses.poses) {
      AppendValue(r.key, t.frame);
      AppendValue(r.key, t.time_s);
    }
    r.poses = std::move(poses);
  } else {
    return InvalidArgumentError("request has no constraint: set 'path' or 'poses'");
  }
  return r;
}

Status SynthSession::SetEncoding(const v1::SynthesizeRequest& req, const SessionLimits& limits) {
  bits_ = req.encoding().quantization_bits() == 0 ? 14 : static_cast<int>(req.encoding().quantization_bits());
  // Capped at 20: Draco's entropy coder slows down sharply above ~20 bits (22 s a frame at 30 bits),
  // so more would let one request take a core for minutes; 20 bits is 1 um on a 2 m character.
  if (bits_ < 1 || bits_ > kMaxServedBits)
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
    const DatasetGridInfo grid = DatasetGrid(*ds_);
    const int max_bits = MaxGridBits(grid);
    if (bits_ <= max_bits) {
      temporal_ = true;
      grid_step_ = codec::GridStep(grid.extent_m, bits_);
      keyframe_interval_ = req.encoding().keyframe_interval() > 0 ? req.encoding().keyframe_interval()
                                                                  : std::max(1u, limits.default_keyframe_interval);
    } else if (asked == v1::FRAME_ENCODING_TEMPORAL_GRID) {
      return InvalidArgumentError("encoding: TEMPORAL_GRID holds this dataset at up to " + std::to_string(max_bits) +
                                  " quantization_bits, not " + std::to_string(bits_) +
                                  " (the int32 grid would overflow); use fewer bits or SEQUENTIAL_POINT_CLOUD");
    }
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<SynthSession>> SynthSession::Create(std::shared_ptr<const ServingDataset> ds,
                                                             const v1::SynthesizeRequest& req, EncodedFrameCache* cache,
                                                             const SessionLimits& limits, PlanCache* plans,
                                                             const std::atomic<bool>* cancel, SessionMode mode) {
  std::unique_ptr<SynthSession> s(new SynthSession());
  s->ds_ = ds;
  s->cache_ = cache;
  s->plans_ = plans;
  s->cancel_ = cancel;
  ESSGRAPH_RETURN_IF_ERROR(s->SetEncoding(req, limits));
  s->omit_topology_ = req.topology_hash() != 0 && req.topology_hash() == ds->content_hash;
  // A work budget (deterministic: the same request, the same plan, whatever the load; the plan cache
  // and essgraph synth agree), with the wall clock only as a backstop.
  const double budget_ms = req.search_budget_ms() > 0 ? std::min<double>(req.search_budget_ms(), limits.max_budget_ms)
                                                      : limits.default_budget_ms;
  s->search_ = SearchOptionsForBudget(budget_ms);
  s->search_.cancel = cancel;
  ESSGRAPH_ASSIGN_OR_RETURN(ResolvedConstraint c, ResolveConstraint(req, *ds, budget_ms));
  s->constraint_size_ = c.size;
  std::shared_ptr<const Plan> cached = plans ? plans->Get(c.key) : nullptr;
  Plan plan;
  if (cached) {
    plan = *cached;
  } else if (c.path && (mode.live || mode.drive)) {
    ESSGRAPH_ASSIGN_OR_RETURN(PathPlanner planner,
                              PathPlanner::Create(ds->dataset, ds->graph, ds->index, *c.path, s->search_));
    ESSGRAPH_RETURN_IF_ERROR(planner.Step());
    plan = planner.plan();
    s->trajectory_ = planner.trajectory();
    s->complete_ = planner.done();
    s->planner_.emplace(std::move(planner));
    s->plan_key_ = c.key;
    s->live_ = true;
  } else {
    StatusOr<Plan> p = c.path ? PlanPath(ds->dataset, ds->graph, ds->index, *c.path, s->search_)
                              : PlanPoses(ds->dataset, ds->graph, ds->index, *c.poses, s->search_);
    if (!p.ok()) return p.status();
    plan = std::move(*p);
    if (plans) plans->Put(c.key, std::make_shared<const Plan>(plan));
  }
  if (mode.drive) s->live_ = true;
  if (!s->live_ || s->trajectory_.empty()) s->trajectory_ = PlanRootTrajectory(ds->graph, ds->index, plan);
  if (!s->planner_) s->generation_plan_ = plan;
  const std::uint32_t total = plan.frames;
  if (s->live_) {
    s->first_ = 0;
    s->count_ = 0;
  } else {
    s->first_ = req.has_range() ? std::min(req.range().first(), total) : 0;
    s->count_ = total - s->first_;
    if (req.has_range() && req.range().count() > 0) s->count_ = std::min(s->count_, req.range().count());
  }
  s->FillHeader(plan);
  for (const PlanSegment& seg : plan.segments) s->segment_starts_.push_back(seg.start_index);
  ESSGRAPH_ASSIGN_OR_RETURN(MotionStream stream,
                            MotionStream::Create(ds->dataset, ds->graph, ds->index, *ds->interpolation, plan));
  s->stream_.emplace(std::move(stream));
  ESSGRAPH_RETURN_IF_ERROR(s->stream_->SkipTo(s->first_));
  if (s->live_) s->released_ = plan.frames;
  return s;
}

void SynthSession::FillHeader(const Plan& plan) {
  v1::Header& h = header_;
  const Topology& topo = ds_->dataset.topology;
  if (omit_topology_) {
    h.set_topology_omitted(true);
  } else {
    h.mutable_triangles()->Reserve(static_cast<int>(topo.triangles.size() * 3));
    for (const Triangle& t : topo.triangles)
      for (std::uint32_t v : t) h.add_triangles(v);
  }
  h.set_vertex_count(topo.num_vertices);
  h.set_fps(ds_->index.fps);
  h.set_frame_count(count_);
  h.set_plan_frames(live_ ? 0 : plan.frames);
  h.set_first_index(first_);
  h.set_live(live_);
  h.set_planned_frames(plan.frames);
  FillSegments(plan, h.mutable_segments());
  FillFigures(plan, plan, &h);
  for (double e : plan.timing_error_frames) h.add_timing_error_frames(e);
  h.set_timing_error_max_frames(plan.timing_error_max_frames);
  h.set_dataset(ds_->dataset.name);
  h.set_content_hash(ds_->content_hash);
  h.mutable_encoding()->set_quantization_bits(bits_);
  if (temporal_) {
    h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_TEMPORAL_GRID);
    h.mutable_encoding()->set_keyframe_interval(keyframe_interval_);
    h.set_grid_step_m(grid_step_);
  } else {
    h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  }
  for (const Eigen::Vector2d& p : trajectory_) {
    h.add_root_trajectory_xz(static_cast<float>(p.x()));
    h.add_root_trajectory_xz(static_cast<float>(p.y()));
  }
  described_ = static_cast<std::uint32_t>(trajectory_.size());
}

bool SynthSession::done() const {
  if (!live_) return sent_ >= count_;
  std::lock_guard<std::mutex> lock(mutex_);
  return complete_ && stream_->done();
}

bool SynthSession::frame_ready() const {
  if (!live_) return sent_ < count_;
  std::lock_guard<std::mutex> lock(mutex_);
  return stream_->next_index() < std::min(stream_->size(), released_);
}

void SynthSession::Release(std::uint32_t frames) {
  std::lock_guard<std::mutex> lock(mutex_);
  released_ = frames;
}

std::uint32_t SynthSession::frames_ahead() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stream_->size() - stream_->next_index();
}

std::uint32_t SynthSession::next_index() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stream_->next_index();
}

bool SynthSession::complete() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return complete_;
}

v1::PlanUpdate SynthSession::UpdateLocked(std::uint32_t replaced_from) {
  v1::PlanUpdate u;
  const Plan& whole = stream_->plan();
  const Plan& gen = planner_ ? planner_->plan() : generation_plan_;
  u.set_planned_frames(whole.frames);
  u.set_complete(complete_);
  FillSegments(whole, u.mutable_segments());
  u.set_trajectory_first(described_);
  for (std::size_t k = described_; k < trajectory_.size(); ++k) {
    u.add_root_trajectory_xz(static_cast<float>(trajectory_[k].x()));
    u.add_root_trajectory_xz(static_cast<float>(trajectory_[k].y()));
  }
  described_ = static_cast<std::uint32_t>(trajectory_.size());
  FillFigures(whole, gen, &u);
  u.set_replaced_from(replaced_from);
  u.set_generation(generation_);
  return u;
}

Status SynthSession::SpliceLocked(Plan plan, std::uint32_t from, const std::vector<Eigen::Vector2d>& tail) {
  SummarisePlan(ds_->dataset, ds_->graph, plan);
  ESSGRAPH_RETURN_IF_ERROR(stream_->SetPlan(std::move(plan)));
  segment_starts_.clear();
  for (const PlanSegment& seg : stream_->plan().segments) segment_starts_.push_back(seg.start_index);
  trajectory_.resize(from);
  trajectory_.insert(trajectory_.end(), tail.begin(), tail.end());
  described_ = std::min<std::uint32_t>(described_, from);
  return Status::Ok();
}

StatusOr<v1::PlanUpdate> SynthSession::PlanMore() {
  if (!planner_) return FailedPreconditionError("no plan in progress");
  const std::size_t before = planner_->plan().steps.size();
  ESSGRAPH_RETURN_IF_ERROR(planner_->Step());
  const Plan& gen = planner_->plan();
  std::lock_guard<std::mutex> lock(mutex_);
  // The stream's plan: what it had (earlier generations included) plus this horizon's steps.
  Plan whole = stream_->plan();
  whole.steps.insert(whole.steps.end(), gen.steps.begin() + static_cast<std::ptrdiff_t>(before), gen.steps.end());
  const std::uint32_t from = stream_->size();
  const std::vector<Eigen::Vector2d>& traj = planner_->trajectory();
  // The planner's frame j is output frame generation_start_ + j; its new frames start at `from`.
  const std::vector<Eigen::Vector2d> tail(traj.begin() + static_cast<std::ptrdiff_t>(from - generation_start_),
                                          traj.end());
  complete_ = planner_->done();
  ESSGRAPH_RETURN_IF_ERROR(SpliceLocked(std::move(whole), from, tail));
  // The opening request's plan, complete and not steered, is the whole search's (with its figures).
  if (complete_ && !steered_ && plans_ && !plan_key_.empty())
    plans_->Put(plan_key_, std::make_shared<const Plan>(planner_->plan()));
  return UpdateLocked(0);
}

StatusOr<SteerOutcome> SynthSession::Steer(const v1::DriveRequest& cmd, std::uint32_t margin, v1::PlanUpdate* update) {
  using SteerClock = std::chrono::steady_clock;
  const auto t0 = SteerClock::now();
  const Dataset& dataset = ds_->dataset;
  const SynthesisIndex& idx = ds_->index;
  // Validate first: a refused command leaves the plan as it is.
  std::optional<PathConstraint> path;
  std::optional<PoseConstraint> poses;
  switch (cmd.command_case()) {
    case v1::DriveRequest::kPath: {
      ESSGRAPH_ASSIGN_OR_RETURN(PathConstraint p, PathFromProto(cmd.path()));
      ESSGRAPH_RETURN_IF_ERROR(ValidatePath(p, dataset));
      path = std::move(p);
      break;
    }
    case v1::DriveRequest::kBehaviour:
      if (idx.label_index(cmd.behaviour()) < 0)
        return InvalidArgumentError("behaviour: '" + cmd.behaviour() + "' is not a label of dataset '" + dataset.name +
                                    "'");
      if (!planner_) return FailedPreconditionError("behaviour: the current plan follows no path (send a path)");
      break;
    case v1::DriveRequest::kPoses: {
      ESSGRAPH_ASSIGN_OR_RETURN(PoseConstraint p, PosesFromProto(cmd.poses(), dataset));
      poses = std::move(p);
      break;
    }
    case v1::DriveRequest::kStop:
      break;
    case v1::DriveRequest::kStart:
      return InvalidArgumentError("start: a stream has one start (the first message)");
    default:
      return InvalidArgumentError("command: set one of path, behaviour, poses, stop");
  }
  // Where the new plan takes over: the first step boundary `margin` frames past the frame produced last.
  PlanPrefix cut;
  Plan old;
  std::uint32_t old_released = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    old = stream_->plan();
    cut = PlanPrefixAt(idx, old, stream_->next_index() + margin);
    if (cmd.command_case() == v1::DriveRequest::kBehaviour)
      path = RestOfPath(planner_->path(), planner_->progress_at(cut.frames - 1 - generation_start_), cmd.behaviour());
    // Frames past the cut are no longer decided: the writer waits there until the new plan is spliced
    // and its update queued (Release).
    old_released = released_;
    released_ = std::min(released_, cut.frames);
    Plan kept = old;
    kept.steps.resize(cut.steps);
    ESSGRAPH_RETURN_IF_ERROR(SpliceLocked(std::move(kept), cut.frames, {}));
  }
  const PlanContinuation from{cut.node, cut.w};
  std::optional<PathPlanner> planner;
  Plan gen;
  Status st = Status::Ok();
  if (path) {
    StatusOr<PathPlanner> p = PathPlanner::Create(dataset, ds_->graph, idx, *path, search_, from);
    if (p.ok()) st = p->Step();
    if (!p.ok()) st = p.status();
    if (st.ok()) {
      gen = p->plan();
      planner.emplace(std::move(*p));
    }
  } else {
    if (!poses) {
      // Stop: the nearest frame (by graph distance) of a clip labelled idle or stand, within a second.
      std::uint32_t best = kNoNode;
      double best_d = std::numeric_limits<double>::infinity();
      for (const char* label : {"idle", "stand"}) {
        const int l = idx.label_index(label);
        if (l < 0) continue;
        for (std::uint32_t f = 0; f < idx.n; ++f)
          if (idx.clip_has_label[l][idx.clip_of[f]] && ds_->graph.graph.dist(cut.node, f) < best_d)
            best_d = ds_->graph.graph.dist(cut.node, f), best = f;
      }
      poses.emplace();
      poses->tolerance_s = 1.0;
      if (best != kNoNode && best != cut.node) poses->poses.push_back({static_cast<long long>(best), "", 0.0});
    }
    if (poses->poses.empty()) {
      gen = Plan{};
      gen.start = cut.node;
      SummarisePlan(dataset, ds_->graph, gen);
    } else {
      StatusOr<Plan> p = PlanPoses(dataset, ds_->graph, idx, *poses, search_, cut.node);
      if (p.ok()) gen = std::move(*p);
      st = p.status();
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!st.ok()) {
    // Put the old plan back: the writer has not passed the cut.
    released_ = old_released;
    const std::vector<Eigen::Vector2d> tail = PlanRootTrajectory(ds_->graph, idx, old);
    ESSGRAPH_RETURN_IF_ERROR(SpliceLocked(
        old, cut.frames,
        std::vector<Eigen::Vector2d>(tail.begin() + std::min<std::ptrdiff_t>(cut.frames, tail.size()), tail.end())));
    return st;
  }
  Plan whole = old;
  whole.steps.resize(cut.steps);
  whole.steps.insert(whole.steps.end(), gen.steps.begin(), gen.steps.end());
  gen.start_motion = cut.w;
  std::vector<Eigen::Vector2d> traj = planner ? planner->trajectory() : PlanRootTrajectory(ds_->graph, idx, gen);
  traj.erase(traj.begin());  // its frame 0 is the cut's last frame
  generation_ = cmd.command_id();
  generation_start_ = cut.frames - 1;
  steered_ = true;
  complete_ = planner ? planner->done() : true;
  planner_ = std::move(planner);
  generation_plan_ = gen;
  ESSGRAPH_RETURN_IF_ERROR(SpliceLocked(std::move(whole), cut.frames, traj));
  *update = UpdateLocked(cut.frames);
  SteerOutcome out;
  out.takes_over_at = cut.frames;
  out.search_ms = std::chrono::duration<double, std::milli>(SteerClock::now() - t0).count();
  return out;
}

StatusOr<v1::Frame> SynthSession::Next() {
  if (done()) return OutOfRangeError("all frames sent");
  StreamFrame f;
  bool segment_start = false;
  {
    std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
    if (live_) lock.lock();
    if (stream_->done() || (live_ && stream_->next_index() >= released_))
      return UnavailableError("frame not decided yet");
    ESSGRAPH_ASSIGN_OR_RETURN(f, stream_->Next(/*positions=*/false));
    segment_start = std::binary_search(segment_starts_.begin(), segment_starts_.end(), f.index);
  }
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
  local.keyframe = segment_start;
  if (temporal_) {
    ESSGRAPH_RETURN_IF_ERROR(EncodeTemporal(std::move(local), &out));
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

Status SynthSession::EncodeTemporal(LocalFrame f, v1::Frame* out) {
  // Keyframes: the stream's first frame (ranges), a segment start, a change of local coordinates (the
  // placement differs: junctions, cyclic wraps), and keyframe_interval_ frames after the last one.
  // Everything else is a delta within one segment in one local frame, which keeps its cache key a
  // function of the frame (see FrameCacheKey). Second order only when the previous frame is a delta
  // too: then both predecessors are in this frame's local coordinates.
  const LocalFrame& prev = history_[0];
  const bool moved = history_size_ == 0 || prev.yaw != f.yaw || prev.x != f.x || prev.z != f.z;
  f.keyframe = moved || f.keyframe || since_keyframe_ >= keyframe_interval_;  // f.keyframe: a segment start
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
