// Linear-blend-skinning weights of the generated body, from the distances to the bone cones.
#include "body_internal.h"

namespace essgraph::body_detail {

/// Per vertex, weights decaying with the distance to each bone's capsule surface, among the nearest
/// bone and its parent and children; the 4 largest kept and renormalised.
void ComputeSkinWeights(const Skeleton& skel, const std::vector<RoundCone>& cones, const std::vector<double>& rj,
                        double sigma_frac, double min_sigma, SkinnedMesh& mesh) {
  const std::uint32_t nb = skel.size();
  const auto children = ChildrenOf(skel);
  std::vector<std::vector<int>> neighbours(nb);
  for (std::uint32_t b = 0; b < nb; ++b) {
    neighbours[b].push_back(static_cast<int>(b));
    if (skel.joints[b].parent >= 0) neighbours[b].push_back(skel.joints[b].parent);
    for (int c : children[b]) neighbours[b].push_back(c);
  }
  const Eigen::Index nv = mesh.rest.rows();
  mesh.influence_bone.assign(nv, {0, 0, 0, 0});
  mesh.influence_weight.assign(nv, {0, 0, 0, 0});
  std::vector<double> dist(nb);
  std::vector<std::pair<double, int>> cand;
  for (Eigen::Index v = 0; v < nv; ++v) {
    const Vector3d p = mesh.rest.row(v).transpose();
    std::fill(dist.begin(), dist.end(), std::numeric_limits<double>::infinity());
    for (const RoundCone& c : cones) dist[c.owner] = std::min(dist[c.owner], c.Distance(p));
    const int nearest = static_cast<int>(std::min_element(dist.begin(), dist.end()) - dist.begin());
    const double sigma = std::max(sigma_frac * rj[nearest], min_sigma);
    cand.clear();
    for (int b : neighbours[nearest]) {
      const double x = (dist[b] - dist[nearest]) / sigma;
      cand.emplace_back(std::exp(-x * x), b);
    }
    std::stable_sort(cand.begin(), cand.end(), [](const auto& l, const auto& r) { return l.first > r.first; });
    const std::size_t keep = std::min<std::size_t>(cand.size(), SkinnedMesh::kMaxInfluences);
    double sum = 0;
    for (std::size_t k = 0; k < keep; ++k)
      if (cand[k].first >= 1e-3 * cand[0].first) sum += cand[k].first;
    for (std::size_t k = 0; k < keep; ++k) {
      if (cand[k].first < 1e-3 * cand[0].first) continue;
      mesh.influence_bone[v][k] = static_cast<std::uint16_t>(cand[k].second);
      mesh.influence_weight[v][k] = static_cast<float>(cand[k].first / sum);
    }
  }
}

}  // namespace essgraph::body_detail
