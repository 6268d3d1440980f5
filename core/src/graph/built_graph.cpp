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
