// The bones of a pose as round cones, the surfaces the body field blends.
#include <numbers>

#include "body_internal.h"

namespace essgraph::body_detail {

std::vector<RoundCone> BoneCones(const Skeleton& skel, const std::vector<Eigen::Isometry3d>& g,
                                 const std::vector<double>& rj, const std::vector<double>& re) {
  const auto children = ChildrenOf(skel);
  // Direction of the bone into joint a, in world coordinates (zero for a zero offset).
  auto incoming = [&](int a) -> Vector3d {
    const int p = skel.joints[a].parent;
    return p < 0 ? skel.joints[a].offset : Vector3d(g[p].linear() * skel.joints[a].offset);
  };
  std::vector<RoundCone> cones;
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    if (!(rj[j] > 0)) continue;  // no geometry (a carrier root)
    const Vector3d pj = g[j].translation();
    for (int c : children[j]) {
      RoundCone rc;
      rc.a = pj;
      rc.b = g[c].translation();
      rc.ra = rj[j];
      rc.rb = rj[c];
      rc.owner = static_cast<int>(j);
      cones.push_back(rc);
    }
    const Joint& jt = skel.joints[j];
    // A leaf without end site (Bandai's zero end sites) gets one of twice its end radius along the
    // incoming bone, so that heads, hands and toes have some extent beyond the last joint.
    Vector3d end_site = g[j].linear() * jt.end_site;
    if (!HasEndSite(jt) && children[j].empty()) {
      for (int a = static_cast<int>(j); a >= 0 && end_site.squaredNorm() == 0.0; a = skel.joints[a].parent)
        if (skel.joints[a].offset.squaredNorm() > 0) end_site = 2 * re[j] * incoming(a).normalized();
    }
    if (end_site.squaredNorm() > 0) {
      const double len = end_site.norm();
      const Vector3d dir = end_site / len;
      RoundCone rc;
      rc.a = pj;
      rc.b = pj + dir * (len - std::min(re[j], 0.5 * len));
      rc.ra = rj[j];
      rc.rb = re[j];
      rc.owner = static_cast<int>(j);
      cones.push_back(rc);
    } else if (children[j].empty()) {  // a lone joint: a sphere
      RoundCone rc;
      rc.a = rc.b = pj;
      rc.ra = rc.rb = rj[j];
      rc.owner = static_cast<int>(j);
      cones.push_back(rc);
    }
  }
  for (RoundCone& rc : cones) rc.Prepare();
  return cones;
}

/// Grid-free estimate of the surface area of the cones (overlaps counted twice), m^2.
double ConeAreaEstimate(const std::vector<RoundCone>& cones) {
  double area = 0;
  for (const RoundCone& c : cones) {
    const double len = (c.b - c.a).norm();
    area += std::numbers::pi * (c.ra + c.rb) * len + 2 * std::numbers::pi * (c.ra * c.ra + c.rb * c.rb) / 2;
  }
  return area;
}

}  // namespace essgraph::body_detail
