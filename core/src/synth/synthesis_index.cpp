#include "essgraph/synth/synthesis_index.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <set>

#include "essgraph/metric/pose_distance.h"

namespace essgraph {

FloorMotion FloorMotion::FromYaw(double yaw, const Eigen::Vector2d& t) {
  FloorMotion m;
  m.c = std::cos(yaw);
  m.s = std::sin(yaw);
  m.t = t;
  return m;
}

FloorMotion FloorMotion::then(const FloorMotion& in) const {
  FloorMotion m;
  m.c = c * in.c - s * in.s;
  m.s = s * in.c + c * in.s;
  m.t = rotate(in.t) + t;
  return m;
}

double FloorMotion::yaw() const { return std::atan2(s, c); }

int SynthesisIndex::label_index(const std::string& l) const {
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == l) return static_cast<int>(i);
  return -1;
}

namespace {

FloorMotion FromAlignment(const RigidAlignment& a) { return FloorMotion::FromYaw(a.yaw, a.translation); }

}  // namespace

void PlantedThroughBlend(const SynthesisIndex& idx, const std::vector<WarpStep>& warp, std::vector<std::uint32_t>& out,
                         std::vector<std::uint32_t>& scratch) {
  out.clear();
  if (warp.empty()) return;
  out = idx.contacts[warp[0].src];
  for (const WarpStep& w : warp)
    for (std::uint32_t f : {w.src, w.dst}) {
      scratch.clear();
      std::set_intersection(out.begin(), out.end(), idx.contacts[f].begin(), idx.contacts[f].end(),
                            std::back_inserter(scratch));
      out.swap(scratch);
    }
}

StatusOr<SynthesisIndex> BuildSynthesisIndex(const Dataset& ds, const BuiltGraph& g, bool align_planted_feet) {
  SynthesisIndex x;
  x.n = ds.num_frames();
  if (g.graph.n != x.n)
    return FailedPreconditionError("graph has " + std::to_string(g.graph.n) + " nodes, dataset '" + ds.name + "' has " +
                                   std::to_string(x.n) + " frames");
  x.distance_scale = g.params.distance_scale > 0 ? g.params.distance_scale : 1.0;
  x.fps = ds.clips.empty() ? 30 : ds.clips[0].fps;
  x.root.resize(x.n);
  x.root_height.resize(x.n);
  x.velocity.resize(x.n);
  x.clip_of.resize(x.n);
  x.successor.assign(x.n, kNoNode);
  x.successor_motion.assign(x.n, FloorMotion{});
  std::uint32_t first = 0;
  for (std::uint32_t c = 0; c < ds.clips.size(); ++c) {
    const Clip& clip = ds.clips[c];
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      const Eigen::Vector3d p = FrameCentroid(clip.frame(f));
      x.root[first + f] = {p.x(), p.z()};
      x.root_height[first + f] = p.y();
      x.clip_of[first + f] = c;
    }
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      const std::uint32_t a = first + (f > 0 ? f - 1 : f), b = first + (f + 1 < clip.num_frames ? f + 1 : f);
      x.velocity[first + f] =
          b > a ? Eigen::Vector2d((x.root[b] - x.root[a]) / double(b - a)) : Eigen::Vector2d::Zero();
      x.max_speed = std::max(x.max_speed, x.velocity[first + f].norm());
      if (f + 1 < clip.num_frames) x.successor[first + f] = first + f + 1;
    }
    if (clip.cyclic && clip.num_frames >= 2) {
      const std::uint32_t last = first + clip.num_frames - 1;
      x.successor[last] = first;
      // First frame placed one step ahead of the last: align it onto the last, then step forward.
      FloorMotion m = FromAlignment(AlignOnFloor(clip.frame(clip.num_frames - 1), clip.frame(0)));
      m.t += x.root[last] - x.root[last - 1];
      x.successor_motion[last] = m;
    }
    first += clip.num_frames;
  }
  // Planted vertices per frame.
  x.contacts.assign(x.n, {});
  first = 0;
  for (const Clip& clip : ds.clips) {
    float floor = std::numeric_limits<float>::infinity();
    for (std::size_t i = 1; i < clip.positions.size(); i += 3) floor = std::min(floor, clip.positions[i]);
    const double max_step = kContactSpeed / clip.fps;
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      const FrameView cur = clip.frame(f);
      const FrameView nb = clip.frame(f + 1 < clip.num_frames ? f + 1 : (f > 0 ? f - 1 : f));
      for (std::uint32_t v = 0; v < clip.num_vertices; ++v) {
        if (cur(v, 1) > floor + kContactHeight) continue;
        const double step = Eigen::Vector2d(cur(v, 0) - nb(v, 0), cur(v, 2) - nb(v, 2)).norm();
        if (step <= max_step) x.contacts[first + f].push_back(v);
      }
    }
    first += clip.num_frames;
  }
  x.edge_motion.resize(g.graph.edges.size());
  std::vector<FloorMean> means(x.n);  // once per frame, not per edge (half of the alignments' work)
  for (std::uint32_t f = 0; f < x.n; ++f) means[f] = WeightedFloorMean(ds.frame(FrameId(f)));
  std::vector<std::uint32_t> planted, tmp;
  for (std::size_t k = 0; k < g.graph.edges.size(); ++k) {
    const GraphEdge& e = g.graph.edges[k];
    if (g.details[k].kind == EdgeKind::kTransition) {
      const std::uint32_t j0 = e.v + 1 - g.details[k].l_dst;
      x.edge_motion[k] =
          FromAlignment(AlignOnFloor(ds.frame(FrameId(e.u)), ds.frame(FrameId(j0)), means[e.u], means[j0]));
      if (!align_planted_feet) continue;
      // Foot-aware junction: vertices planted in every blended frame of both clips (a foot on the floor
      // through the whole blend) are made to coincide by moving the target clip on the floor (the yaw is
      // kept): the blend then has nothing to slide from, and the foot stays where it was put down.
      const std::vector<WarpStep> warp = g.EdgeWarp(k);
      PlantedThroughBlend(x, warp, planted, tmp);
      if (planted.size() < kMinPlantedVertices) continue;
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      for (const WarpStep& w : warp) {
        const FrameView a = ds.frame(FrameId(w.src)), b = ds.frame(FrameId(w.dst));
        for (std::uint32_t v : planted)
          d += Eigen::Vector2d(a(v, 0), a(v, 2)) - x.edge_motion[k].apply(Eigen::Vector2d(b(v, 0), b(v, 2)));
      }
      x.edge_motion[k].t += d / double(warp.size() * planted.size());
    } else {
      x.edge_motion[k] = x.successor_motion[e.u];
    }
  }
  x.trapped.assign(x.n, 0);
  // Trapped, backwards over each clip: trapped if no transition leaves f and the successor is an end or trapped.
  for (std::uint32_t f = x.n; f-- > 0;) {
    bool exits = false;
    for (std::uint32_t k = g.graph.out_begin[f]; k < g.graph.out_begin[f + 1] && !exits; ++k)
      exits = g.details[k].kind == EdgeKind::kTransition;
    const std::uint32_t next = x.successor[f];
    x.trapped[f] = !exits && (next == kNoNode || (next > f && x.trapped[next]));
  }
  // Standing starts and ends of moving clips (mean root speed at least kMovingSpeed): the frames
  // before the root first reaches half the clip's mean speed, and after it last does. A plan that
  // transitions into them loses speed, and when it is off the path, standing still is what a greedy
  // descent prefers to walking the wrong way: on the Bandai graph plans looped in walk01's standing
  // start for the rest of the path (16 -> 21 -> 25 -> 30 -> ... at 25 ms).
  x.standing.assign(x.n, 0);
  for (std::uint32_t c = 0, first = 0; c < ds.clips.size(); first += ds.clips[c].num_frames, ++c) {
    const std::uint32_t nf = ds.clips[c].num_frames;
    double mean = 0;
    for (std::uint32_t f = 0; f < nf; ++f) mean += x.velocity[first + f].norm() / nf;
    if (ds.clips[c].cyclic || mean * x.fps < kMovingSpeed) continue;
    auto fast = [&](std::uint32_t f) { return x.velocity[first + f].norm() >= 0.5 * mean; };
    for (std::uint32_t f = 0; f < nf && !fast(f); ++f) x.standing[first + f] = 1;
    for (std::uint32_t f = nf; f-- > 0 && !fast(f);) x.standing[first + f] = 1;
  }
  x.ahead.resize(std::size_t(x.n) * kLookAheadSteps);
  for (std::uint32_t f = 0; f < x.n; ++f) {
    FloorMotion m;
    std::uint32_t at = f, k = 0;
    for (std::uint32_t j = 0; j < kLookAheadSteps; ++j) {
      const std::uint32_t want = (j + 1) * kLookAheadStride;
      for (; k < want && x.successor[at] != kNoNode; ++k) {
        m = m.then(x.successor_motion[at]);
        at = x.successor[at];
      }
      x.ahead[std::size_t(f) * kLookAheadSteps + j] = m.apply(x.root[at]) + double(want - k) * m.rotate(x.velocity[at]);
    }
  }
  std::set<std::string> labels;
  for (const Clip& c : ds.clips) labels.insert(c.labels.begin(), c.labels.end());
  x.labels.assign(labels.begin(), labels.end());
  x.clip_has_label.assign(x.labels.size(), std::vector<bool>(ds.clips.size(), false));
  x.dist_to_label.assign(x.labels.size(), std::vector<float>(x.n, kInfCost));
  x.label_speed.assign(x.labels.size(), 0.0);
  for (std::size_t l = 0; l < x.labels.size(); ++l) {
    for (std::uint32_t c = 0; c < ds.clips.size(); ++c) x.clip_has_label[l][c] = ds.clips[c].has_label(x.labels[l]);
    double speed = 0;
    std::uint32_t count = 0;
    for (std::uint32_t u = 0; u < x.n; ++u)
      if (x.clip_has_label[l][x.clip_of[u]]) speed += x.velocity[u].norm(), ++count;
    x.label_speed[l] = count ? speed / count : 0;
    for (std::uint32_t u = 0; u < x.n; ++u) {
      float best = kInfCost;
      if (x.clip_has_label[l][x.clip_of[u]]) {
        best = 0;
      } else {
        const float* row = g.graph.dist.row(u);
        for (std::uint32_t v = 0; v < x.n; ++v)
          if (x.clip_has_label[l][x.clip_of[v]]) best = std::min(best, row[v]);
      }
      x.dist_to_label[l][u] = best < kInfCost ? static_cast<float>(best / x.distance_scale) : kInfCost;
    }
  }
  return x;
}

}  // namespace essgraph
