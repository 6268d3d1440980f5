#include "essgraph/synth/plan.h"

#include <string>

namespace essgraph {

double BlendWeight(std::uint32_t t, std::uint32_t L) {
  const double x = L == 0 ? 1.0 : double(t) / L;
  return x * x * (3 - 2 * x);
}

void AppendRootTrajectory(const BuiltGraph& g, const SynthesisIndex& idx, std::span<const PlanStep> steps,
                          FloorMotion& w, std::vector<Eigen::Vector2d>& out, std::vector<std::uint32_t>* clips) {
  for (const PlanStep& s : steps) {
    if (s.kind == StepKind::kOriginal) {
      w = w.then(idx.successor_motion[s.from]);
      out.push_back(w.apply(idx.root[s.to]));
      if (clips) clips->push_back(idx.clip_of[s.to]);
      continue;
    }
    const FloorMotion target = w.then(idx.edge_motion[s.edge]);
    const std::vector<WarpStep> warp = g.EdgeWarp(static_cast<std::size_t>(s.edge));
    const auto L = static_cast<std::uint32_t>(warp.size());
    for (std::uint32_t t = 1; t <= L; ++t) {
      const double lam = BlendWeight(t, L);
      out.push_back((1 - lam) * w.apply(idx.root[warp[t - 1].src]) + lam * target.apply(idx.root[warp[t - 1].dst]));
      if (clips) clips->push_back(idx.clip_of[lam < 0.5 ? warp[t - 1].src : warp[t - 1].dst]);
    }
    w = target;
  }
}

std::vector<Eigen::Vector2d> PlanRootTrajectory(const BuiltGraph& g, const SynthesisIndex& idx, const Plan& plan,
                                                std::vector<std::uint32_t>* clip_per_frame) {
  std::vector<Eigen::Vector2d> out;
  if (clip_per_frame) clip_per_frame->clear();
  FloorMotion w = plan.start_motion;
  out.push_back(w.apply(idx.root[plan.start]));
  if (clip_per_frame) clip_per_frame->push_back(idx.clip_of[plan.start]);
  AppendRootTrajectory(g, idx, plan.steps, w, out, clip_per_frame);
  return out;
}

PlanPrefix PlanPrefixAt(const SynthesisIndex& idx, const Plan& plan, std::uint32_t min_frames) {
  PlanPrefix p;
  p.node = plan.start;
  p.w = plan.start_motion;
  for (const PlanStep& s : plan.steps) {
    if (p.frames >= min_frames) break;
    p.w = p.w.then(s.kind == StepKind::kOriginal ? idx.successor_motion[s.from] : idx.edge_motion[s.edge]);
    p.node = s.to;
    p.frames += s.frames;
    ++p.steps;
  }
  return p;
}

void SummarisePlan(const Dataset& ds, const BuiltGraph& g, Plan& plan) {
  plan.segments.clear();
  plan.cost_absolute = 0;
  const double scale = g.params.distance_scale > 0 ? g.params.distance_scale : 1.0;
  auto clip_of = [&](std::uint32_t f) { return ds.locate(FrameId(f)).clip.value; };
  auto label_of = [&](std::uint32_t c) { return ds.clips[c].labels.empty() ? std::string() : ds.clips[c].labels[0]; };
  auto segment = [&](StepKind kind, std::uint32_t first, std::uint32_t last, std::uint32_t frames,
                     std::uint32_t index) {
    PlanSegment seg;
    seg.kind = kind;
    seg.clip = ds.clips[clip_of(last)].name;
    seg.label = label_of(clip_of(last));
    seg.first_frame = first;
    seg.last_frame = last;
    seg.frames = frames;
    seg.start_index = index;
    plan.segments.push_back(seg);
  };
  segment(StepKind::kOriginal, plan.start, plan.start, 1, 0);
  plan.frames = 1;  // index of the next output frame
  for (const PlanStep& st : plan.steps) {
    if (st.kind == StepKind::kTransition) {
      plan.cost_absolute += g.graph.edges[st.edge].cost;
      segment(StepKind::kTransition, st.from, st.to, st.frames, plan.frames);
      plan.frames += st.frames;
      continue;
    }
    plan.cost_absolute += g.params.alpha;
    PlanSegment& last = plan.segments.back();
    if (last.kind == StepKind::kOriginal && clip_of(st.to) == clip_of(last.last_frame)) {
      last.last_frame = st.to;
      ++last.frames;
    } else {
      segment(StepKind::kOriginal, st.to, st.to, 1, plan.frames);
    }
    ++plan.frames;
  }
  plan.cost = plan.cost_absolute / scale;
}

}  // namespace essgraph
