#include "essgraph/synth/motion_stream.h"

#include <algorithm>
#include <iterator>

namespace essgraph {

FramePositions PlaceFrame(const FrameView& f, const FloorMotion& m) {
  FramePositions out(f.rows(), 3);
  for (Eigen::Index v = 0; v < f.rows(); ++v) {
    const Eigen::Vector2d p = m.apply(Eigen::Vector2d(f(v, 0), f(v, 2)));
    out(v, 0) = static_cast<float>(p.x());
    out(v, 1) = f(v, 1);
    out(v, 2) = static_cast<float>(p.y());
  }
  return out;
}

StatusOr<MotionStream> MotionStream::Create(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                            const InterpolationContext& ctx, Plan plan, const StreamOptions& opt) {
  if (idx.n != ds.num_frames() || g.graph.n != idx.n)
    return FailedPreconditionError("stream: graph does not match the dataset");
  if (ctx.num_vertices() != ds.num_vertices())
    return FailedPreconditionError("stream: interpolation context of another topology");
  if (plan.start >= idx.n) return InvalidArgumentError("stream: plan starts at frame " + std::to_string(plan.start));
  for (const PlanStep& s : plan.steps)
    if (s.from >= idx.n || s.to >= idx.n ||
        (s.kind == StepKind::kTransition && (s.edge < 0 || s.edge >= (long long)g.graph.edges.size())))
      return InvalidArgumentError("stream: plan step out of range");
  MotionStream m(ds, g, idx, ctx, std::move(plan), opt);
  m.w_ = m.plan_.start_motion;
  return m;
}

Status MotionStream::SetPlan(Plan plan) {
  // Steps started: those before the cursor, and the transition the cursor is inside.
  const std::size_t started = step_ + (in_step_ > 0 ? 1 : 0);
  if (plan.start != plan_.start || plan.steps.size() < started ||
      !std::equal(plan_.steps.begin(), plan_.steps.begin() + static_cast<std::ptrdiff_t>(started), plan.steps.begin(),
                  [](const PlanStep& a, const PlanStep& b) {
                    return a.kind == b.kind && a.from == b.from && a.to == b.to && a.edge == b.edge;
                  }))
    return InvalidArgumentError("stream: the new plan changes frames already produced");
  for (const PlanStep& s : plan.steps)
    if (s.from >= idx_->n || s.to >= idx_->n ||
        (s.kind == StepKind::kTransition && (s.edge < 0 || s.edge >= (long long)g_->graph.edges.size())))
      return InvalidArgumentError("stream: plan step out of range");
  plan.start_motion = plan_.start_motion;
  plan_ = std::move(plan);
  return Status::Ok();
}

Status MotionStream::Advance(StreamFrame* out, bool positions) { return AdvanceImpl(out, positions); }

Status MotionStream::AdvanceImpl(StreamFrame* out, bool positions) {
  if (done()) return OutOfRangeError("stream: all " + std::to_string(plan_.frames) + " frames produced");
  const std::uint32_t index = next_index_++;
  if (index == 0) {
    if (out) {
      out->index = 0;
      out->source = plan_.start;
      out->blended = false;
      out->placement = w_;
      if (positions) out->positions = PlaceFrame(ds_->frame(FrameId(plan_.start)), w_);
    }
    return Status::Ok();
  }
  const PlanStep& s = plan_.steps[step_];
  if (s.kind == StepKind::kOriginal) {
    w_ = w_.then(idx_->successor_motion[s.from]);
    if (out) {
      out->index = index;
      out->source = s.to;
      out->blended = false;
      out->placement = w_;
      if (positions) out->positions = PlaceFrame(ds_->frame(FrameId(s.to)), w_);
    }
    ++step_;
    return Status::Ok();
  }
  const FloorMotion target = w_.then(idx_->edge_motion[s.edge]);
  if (in_step_ == 0) {
    warp_ = g_->EdgeWarp(static_cast<std::size_t>(s.edge));
    if (opt_.plant_feet) Anchor(target);
  }
  const auto L = static_cast<std::uint32_t>(warp_.size());
  const std::uint32_t t = ++in_step_;
  const double lam = BlendWeight(t, L);
  if (out) {
    out->index = index;
    out->source = warp_[t - 1].dst;
    out->blended = true;
    out->blend_weight = lam;
    out->placement = target;
    out->edge = s.edge;
    out->step = t;
  }
  if (out && positions) {
    const FramePositions a = PlaceFrame(ds_->frame(FrameId(warp_[t - 1].src)), w_);
    const FramePositions b = PlaceFrame(ds_->frame(FrameId(warp_[t - 1].dst)), target);
    if (t == L) {
      out->positions = b;  // the last blend frame is the target frame itself
    } else {
      const Eigen::Vector3d ca = a.cast<double>().colwise().mean().transpose(),
                            cb = b.cast<double>().colwise().mean().transpose();
      InterpolationOptions io;
      io.alignment = RigidAlignment{};  // b is already placed; blend in place
      io.centroid = (1 - lam) * ca + lam * cb;
      if (opt_.plant_feet) io.constraints = anchors_;
      auto r = InterpolatePosesWithAlignment(*ctx_, FrameView(a.data(), a.rows(), 3), FrameView(b.data(), b.rows(), 3),
                                             lam, io);
      if (!r.ok()) return r.status();
      out->positions = std::move(r->positions);
    }
  }
  if (t == L) {
    w_ = target;
    in_step_ = 0;
    ++step_;
  }
  return Status::Ok();
}

void MotionStream::Anchor(const FloorMotion& target) {
  // The foot on the floor through the whole blend (the junction was aligned on it: edge_motion), pinned
  // at the mean of where the two clips put each of its vertices over the blend: one target per vertex
  // for every blended frame, so nothing is released inside the blend, and the last frame (the target
  // frame itself) has the foot within the alignment's residual of it.
  std::vector<std::uint32_t> planted, scratch;
  PlantedThroughBlend(*idx_, warp_, planted, scratch);
  anchors_.clear();
  if (planted.size() < kMinPlantedVertices) return;
  for (std::uint32_t v : planted) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const WarpStep& w : warp_) {
      const FrameView a = ds_->frame(FrameId(w.src)), b = ds_->frame(FrameId(w.dst));
      const Eigen::Vector2d pa = w_.apply({a(v, 0), a(v, 2)}), pb = target.apply({b(v, 0), b(v, 2)});
      sum += Eigen::Vector3d(pa.x() + pb.x(), a(v, 1) + b(v, 1), pa.y() + pb.y());
    }
    anchors_.push_back({v, sum / (2.0 * double(warp_.size())), opt_.plant_weight});
  }
}

StatusOr<StreamFrame> MotionStream::Next(bool positions) {
  StreamFrame f;
  ESSGRAPH_RETURN_IF_ERROR(Advance(&f, positions));
  return f;
}

StatusOr<FramePositions> TransitionFrameLocal(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                              const InterpolationContext& ctx, std::size_t edge, std::uint32_t t) {
  if (edge >= g.graph.edges.size() || g.details[edge].kind != EdgeKind::kTransition)
    return InvalidArgumentError("not a transition edge: " + std::to_string(edge));
  const std::vector<WarpStep> warp = g.EdgeWarp(edge);
  const auto L = static_cast<std::uint32_t>(warp.size());
  if (t < 1 || t > L)
    return InvalidArgumentError("transition step " + std::to_string(t) + " outside 1.." + std::to_string(L));
  // In target coordinates the source clip sits at the inverse of the junction alignment.
  const FloorMotion m = idx.edge_motion[edge];
  FloorMotion inv;
  inv.c = m.c;
  inv.s = -m.s;
  inv.t = -inv.rotate(m.t);
  const FramePositions b = PlaceFrame(ds.frame(FrameId(warp[t - 1].dst)), FloorMotion{});
  if (t == L) return b;
  const FramePositions a = PlaceFrame(ds.frame(FrameId(warp[t - 1].src)), inv);
  const double lam = BlendWeight(t, L);
  const Eigen::Vector3d ca = a.cast<double>().colwise().mean().transpose(),
                        cb = b.cast<double>().colwise().mean().transpose();
  InterpolationOptions io;
  io.alignment = RigidAlignment{};
  io.centroid = (1 - lam) * ca + lam * cb;
  ESSGRAPH_ASSIGN_OR_RETURN(
      InterpolationResult r,
      InterpolatePosesWithAlignment(ctx, FrameView(a.data(), a.rows(), 3), FrameView(b.data(), b.rows(), 3), lam, io));
  return std::move(r.positions);
}

Status MotionStream::SkipTo(std::uint32_t index) {
  if (index < next_index_) return InvalidArgumentError("stream: cannot go back to frame " + std::to_string(index));
  if (index > plan_.frames) return OutOfRangeError("stream: frame " + std::to_string(index) + " beyond the end");
  while (next_index_ < index) ESSGRAPH_RETURN_IF_ERROR(Advance(nullptr));
  return Status::Ok();
}

}  // namespace essgraph
