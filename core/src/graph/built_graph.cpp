#include "essgraph/graph/built_graph.h"

#include <algorithm>
#include <string>

#include "essgraph/util/file_util.h"

namespace essgraph {

std::vector<WarpStep> BuiltGraph::EdgeWarp(std::size_t k) const {
  std::vector<WarpStep> out;
  const GraphEdge& e = graph.edges[k];
  const EdgeDetail& d = details[k];
  if (d.kind != EdgeKind::kTransition) return out;
  const std::uint32_t j0 = e.v + 1 - d.l_dst;
  for (std::uint32_t s = 0; s < d.warp_len; ++s) {
    const auto& pq = warp[d.warp_begin + s];
    out.push_back({e.u + pq[0], j0 + pq[1]});
  }
  return out;
}

long long BuiltGraph::FindEdge(std::uint32_t u, std::uint32_t v) const {
  if (u >= graph.n || graph.out_begin.size() != graph.n + 1) return -1;
  const auto b = graph.edges.begin() + graph.out_begin[u], e = graph.edges.begin() + graph.out_begin[u + 1];
  auto it = std::lower_bound(b, e, v, [](const GraphEdge& x, std::uint32_t t) { return x.v < t; });
  return it != e && it->v == v ? it - graph.edges.begin() : -1;
}

std::uint64_t GraphContentHash(const BuiltGraph& g) {
  Hash64Stream h(g.dataset_hash);
  auto add = [&h](const auto& value) { h.update(&value, sizeof value); };
  for (const double x : {g.params.alpha_relative, g.params.alpha, g.params.distance_scale}) add(x);
  for (const std::uint32_t x : {g.params.l_min, g.params.l_max, g.graph.n}) add(x);
  h.update(g.clip_frames.data(), g.clip_frames.size() * sizeof(std::uint32_t));
  for (std::size_t k = 0; k < g.graph.edges.size(); ++k) {
    const GraphEdge& e = g.graph.edges[k];
    add(e.u);
    add(e.v);
    add(e.cost);
    const EdgeDetail d = k < g.details.size() ? g.details[k] : EdgeDetail{};
    for (const std::uint32_t x :
         {std::uint32_t(d.kind), std::uint32_t(d.l_src), std::uint32_t(d.l_dst), d.warp_begin, d.warp_len})
      add(x);
  }
  h.update(g.warp.data(), g.warp.size() * 2);
  h.update(g.graph.dist.v.data(), g.graph.dist.v.size() * sizeof(float));
  h.update(g.graph.next.data(), g.graph.next.size() * sizeof(std::uint32_t));
  return h.finish();
}

Status CheckGraphMatches(const BuiltGraph& g, std::uint64_t dataset_hash, const std::vector<std::uint32_t>& clip_frames,
                         const GraphParams& params) {
  if (g.dataset_hash != dataset_hash)
    return FailedPreconditionError("stale graph: built for dataset content " + HexU64(g.dataset_hash) +
                                   ", this dataset is " + HexU64(dataset_hash));
  if (g.clip_frames != clip_frames) return FailedPreconditionError("stale graph: the clips' frame counts differ");
  if (g.params.l_min != params.l_min || g.params.l_max != params.l_max ||
      g.params.alpha_relative != params.alpha_relative)
    return FailedPreconditionError(
        "graph was built with l_min " + std::to_string(g.params.l_min) + ", l_max " + std::to_string(g.params.l_max) +
        ", alpha " + std::to_string(g.params.alpha_relative) + "; asked for " + std::to_string(params.l_min) + ", " +
        std::to_string(params.l_max) + ", " + std::to_string(params.alpha_relative));
  return Status::Ok();
}

}  // namespace essgraph
