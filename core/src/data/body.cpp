// Generated body: implicit surface around the bones, marching tetrahedra, relaxation, skin weights.
// See body.h for the method.
#include "essgraph/data/body.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <numbers>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_map>
#include <utility>

namespace essgraph {
namespace {

using Eigen::Vector3d;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// ------------------------------------------------------------------------------------------------
// Skeleton structure and default radii.

/// Children of every joint, in joint order.
std::vector<std::vector<int>> ChildrenOf(const Skeleton& skel) {
  std::vector<std::vector<int>> ch(skel.size());
  for (std::uint32_t j = 0; j < skel.size(); ++j)
    if (skel.joints[j].parent >= 0) ch[skel.joints[j].parent].push_back(static_cast<int>(j));
  return ch;
}

bool HasEndSite(const Joint& j) { return j.end_site.squaredNorm() > 0.0; }

/// Body part of a joint, from its name; the bone that starts at the joint has this part's thickness.
enum class Part {
  kPelvis,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kShoulder,
  kUpperArm,
  kLowerArm,
  kHand,
  kFinger,
  kUpperLeg,
  kLowerLeg,
  kFoot,
  kToe,
  kUnknown
};

std::string Lower(const std::string& s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool ContainsAny(const std::string& s, std::initializer_list<const char*> words) {
  for (const char* w : words)
    if (s.find(w) != std::string::npos) return true;
  return false;
}

/// Classifies a joint name (BVH conventions of CMU, Bandai-Namco, Mixamo and essgraph's own).
/// "hip" is ambiguous: CMU's LHipJoint is the pelvis side, other rigs call the thigh joint "Hip";
/// a short bone (under 12% of the stature) or the root makes it pelvis.
Part ClassifyName(const std::string& name, bool is_root, double bone_length, double stature) {
  const std::string n = Lower(name);
  if (ContainsAny(n, {"index", "middle", "ring", "pinky", "thumb", "finger"})) return Part::kFinger;
  if (ContainsAny(n, {"toe"})) return Part::kToe;
  if (ContainsAny(n, {"foot", "ankle"})) return Part::kFoot;
  if (ContainsAny(n, {"hand", "wrist", "palm"})) return Part::kHand;
  if (ContainsAny(n, {"forearm", "lowerarm", "lower_arm", "elbow"})) return Part::kLowerArm;
  if (ContainsAny(n, {"upperarm", "upper_arm", "humerus", "arm"})) return Part::kUpperArm;
  if (ContainsAny(n, {"shoulder", "clavicle", "collar"})) return Part::kShoulder;
  if (ContainsAny(n, {"upleg", "upperleg", "upper_leg", "thigh"})) return Part::kUpperLeg;
  if (ContainsAny(n, {"lowerleg", "lower_leg", "leg", "shin", "calf", "knee"})) return Part::kLowerLeg;
  if (ContainsAny(n, {"head", "skull"})) return Part::kHead;
  if (ContainsAny(n, {"neck"})) return Part::kNeck;
  if (ContainsAny(n, {"chest", "thorax", "spine1", "spine2", "spine3", "upperback"})) return Part::kChest;
  if (ContainsAny(n, {"spine", "back", "abdomen", "waist", "torso", "belly"})) return Part::kSpine;
  if (ContainsAny(n, {"hip", "pelvis"})) {
    if (is_root || bone_length < 0.12 * stature) return Part::kPelvis;
    return Part::kUpperLeg;
  }
  if (is_root) return Part::kPelvis;
  return Part::kUnknown;
}

/// Radius at the joint and at its end site, as fractions of the stature (a 1.75 m adult's build).
struct PartRadius {
  double joint, end;
};
PartRadius RadiusOf(Part p) {
  switch (p) {
    case Part::kPelvis:
      return {0.060, 0.050};
    case Part::kSpine:
      return {0.057, 0.050};
    case Part::kChest:
      return {0.064, 0.050};
    case Part::kNeck:
      return {0.029, 0.029};
    case Part::kHead:
      return {0.047, 0.052};
    case Part::kShoulder:
      return {0.034, 0.030};
    case Part::kUpperArm:
      return {0.029, 0.025};
    case Part::kLowerArm:
      return {0.023, 0.019};
    case Part::kHand:
      return {0.018, 0.016};
    case Part::kFinger:
      return {0.008, 0.007};
    case Part::kUpperLeg:
      return {0.047, 0.033};
    case Part::kLowerLeg:
      return {0.031, 0.025};
    case Part::kFoot:
      return {0.021, 0.018};
    case Part::kToe:
      return {0.016, 0.012};
    case Part::kUnknown:
      break;
  }
  return {0.0, 0.0};
}

/// Rest-pose global position of every joint.
std::vector<Vector3d> RestPositionsOf(const Skeleton& skel) {
  const std::vector<Eigen::Isometry3d> g = RestPoseGlobals(skel);
  std::vector<Vector3d> p(g.size());
  for (std::size_t j = 0; j < g.size(); ++j) p[j] = g[j].translation();
  return p;
}

/// Longest bone from a joint (to a child or its end site), metres.
double LongestBone(const Skeleton& skel, const std::vector<std::vector<int>>& children, int j) {
  double len = skel.joints[j].end_site.norm();
  for (int c : children[j]) len = std::max(len, skel.joints[c].offset.norm());
  return len;
}

/// Number of leaves (end effectors) below each joint, itself included when it is a leaf.
std::vector<int> LeafCounts(const Skeleton& skel, const std::vector<std::vector<int>>& children) {
  std::vector<int> n(skel.size(), 0);
  for (int j = static_cast<int>(skel.size()) - 1; j >= 0; --j) {
    if (children[j].empty()) n[j] = 1;
    for (int c : children[j]) n[j] += n[c];
  }
  return n;
}

/// Body part of every joint (parents first, so a "shoulder" below a collar becomes the upper arm).
std::vector<Part> ClassifyJoints(const Skeleton& skel, const std::vector<std::vector<int>>& children, double stature) {
  std::vector<Part> parts(skel.size(), Part::kUnknown);
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    const double bone = LongestBone(skel, children, static_cast<int>(j));
    const int parent = skel.joints[j].parent;
    Part part = ClassifyName(skel.joints[j].name, parent < 0, bone, stature);
    // CMU's cgspeed rigs name the upper-arm joint "LeftShoulder" below a "LeftCollar".
    if (part == Part::kShoulder && parent >= 0 && parts[parent] == Part::kShoulder) part = Part::kUpperArm;
    parts[j] = part;
  }
  return parts;
}

/// A root that only carries the trajectory (Bandai's joint_Root on the floor under Hips): one child,
/// and either the child is the pelvis or the root is named like a reference node. Its bone to the
/// pelvis would be a pillar between the legs, so it gets no geometry.
bool IsCarrierRoot(const Skeleton& skel, const std::vector<std::vector<int>>& children) {
  if (children[0].size() != 1 || HasEndSite(skel.joints[0])) return false;
  const std::string root = Lower(skel.joints[0].name), child = Lower(skel.joints[children[0][0]].name);
  return ContainsAny(child, {"hip", "pelvis"}) ||
         ContainsAny(root, {"root", "reference", "world", "origin", "master", "trajectory"});
}

Status CheckSkeleton(const Skeleton& skel) {
  if (skel.size() == 0) return InvalidArgumentError("skeleton has no joints");
  if (skel.size() > 30000) return InvalidArgumentError("skeleton has more than 30000 joints");
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    const Joint& jt = skel.joints[j];
    if (jt.parent >= static_cast<int>(j) || (j > 0 && jt.parent < 0))
      return InvalidArgumentError("joint " + std::to_string(j) + " '" + jt.name + "' has parent " +
                                  std::to_string(jt.parent) + " (joints must be in topological order, one root)");
    if (!jt.offset.allFinite() || !jt.end_site.allFinite())
      return InvalidArgumentError("joint '" + jt.name + "' has a non-finite offset");
  }
  if (skel.joints[0].parent != -1) return InvalidArgumentError("joint 0 must be the root");
  return Status::Ok();
}

// ------------------------------------------------------------------------------------------------
// The implicit body: smooth union of round cones.

/// A tapered capsule: the convex hull of a sphere of radius ra at a and one of radius rb at b.
struct RoundCone {
  Vector3d a, b;
  double ra = 0, rb = 0;
  int owner = 0;  ///< joint whose bone this is
  // Precomputed (see Prepare): exact signed distance, after Inigo Quilez's round cone.
  Vector3d ba = Vector3d::Zero();
  double l2 = 0, rr = 0, a2 = 0, il2 = 0;
  bool sphere = false;  ///< degenerate: one sphere contains the other (or a == b)
  Vector3d c = Vector3d::Zero();
  double rs = 0;

  void Prepare() {
    ba = b - a;
    l2 = ba.squaredNorm();
    rr = ra - rb;
    a2 = l2 - rr * rr;
    sphere = !(a2 > 1e-12 * std::max(1.0, l2)) || l2 < 1e-14;
    if (sphere) {
      c = ra >= rb ? a : b;
      rs = std::max(ra, rb);
    } else {
      il2 = 1.0 / l2;
    }
  }

  double Distance(const Vector3d& p) const {
    if (sphere) return (p - c).norm() - rs;
    const Vector3d pa = p - a;
    const double y = pa.dot(ba);
    const double z = y - l2;
    const double x2 = (pa * l2 - ba * y).squaredNorm();
    const double y2 = y * y * l2;
    const double z2 = z * z * l2;
    const double k = Sign(rr) * rr * rr * x2;
    if (Sign(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
    if (Sign(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
    return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
  }

  static double Sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
};

/// The bones of a pose (global joint transforms g) as round cones: joint -> each child, joint -> end
/// site (shortened by its radius so the surface ends at the end site), a sphere for a lone joint.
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

/// F(p) = smooth minimum of the cones' signed distances (negative inside), folded over the cones in
/// order with the cubic polynomial smin(a, b) = min(a, b) - k/6 * max(k - |a - b|, 0)^3 / k^3, which
/// is C2, touches the union only where two cones are within k of each other (fillets in armpits and
/// crotch), and swells a joint between two collinear bones by only k/6.
/// Local evaluation: a cone farther than min_i d_i + k from a point does not change F there, so
/// relaxation and projection work on the subset returned by Nearby().
class BodyField {
 public:
  using Subset = std::vector<std::uint16_t>;

  BodyField(std::vector<RoundCone> cones, double blend) : cones_(std::move(cones)), k_(blend) {
    all_.resize(cones_.size());
    std::iota(all_.begin(), all_.end(), std::uint16_t{0});
  }

  double operator()(const Vector3d& p) const { return Eval(p, all_); }

  double Eval(const Vector3d& p, const Subset& which) const {
    double m = std::numeric_limits<double>::infinity();
    for (const std::uint16_t i : which) {
      const double d = cones_[i].Distance(p);
      const double h = std::max(k_ - std::abs(m - d), 0.0) / k_;
      m = std::min(m, d) - h * h * h * k_ / 6.0;
    }
    return m;
  }

  /// The cones that matter anywhere within radius of p, in cone order: the others are at least 1.5 k
  /// farther than the nearest there, so leaving them out of the fold changes F by nothing (or, when
  /// several far cones blend among themselves first, by a negligible amount).
  void Nearby(const Vector3d& p, double radius, Subset& out) const {
    out.clear();
    double m = std::numeric_limits<double>::infinity();
    for (const RoundCone& c : cones_) m = std::min(m, c.Distance(p));
    for (std::size_t i = 0; i < cones_.size(); ++i)
      if (cones_[i].Distance(p) < m + 2 * radius + 1.5 * k_) out.push_back(static_cast<std::uint16_t>(i));
  }

  /// Forward-difference gradient with step eps, given f = F(p).
  Vector3d Gradient(const Vector3d& p, double f, double eps, const Subset& which) const {
    Vector3d g;
    for (int a = 0; a < 3; ++a) {
      Vector3d q = p;
      q[a] += eps;
      g[a] = (Eval(q, which) - f) / eps;
    }
    return g;
  }
  Vector3d Gradient(const Vector3d& p, double eps, const Subset& which) const {
    return Gradient(p, Eval(p, which), eps, which);
  }

  /// Newton steps along the gradient towards F = 0 (each step at most 4 eps long).
  Vector3d Project(Vector3d p, double eps, int steps, const Subset& which) const {
    for (int s = 0; s < steps; ++s) {
      const double f = Eval(p, which);
      const Vector3d g = Gradient(p, f, eps, which);
      const double g2 = g.squaredNorm();
      if (!(g2 > 1e-12)) break;
      Vector3d step = f / g2 * g;
      const double n = step.norm();
      if (n > 4 * eps) step *= 4 * eps / n;
      p -= step;
    }
    return p;
  }

  const std::vector<RoundCone>& cones() const { return cones_; }
  double blend() const { return k_; }

 private:
  std::vector<RoundCone> cones_;
  Subset all_;
  double k_;
};

// ------------------------------------------------------------------------------------------------
// Marching tetrahedra on the Freudenthal subdivision.

struct TriMesh {
  std::vector<Vector3d> pos;
  std::vector<Triangle> tri;
};

/// Samples the field on a regular grid covering the cones and extracts the zero set by marching
/// tetrahedra (6 tetrahedra per cube around the main diagonal, consistent across cubes), sharing
/// the vertex of every crossed grid edge. Triangles face towards increasing F (outwards).
StatusOr<TriMesh> MarchingTetrahedra(const BodyField& field, double h) {
  Vector3d lo = Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const RoundCone& c : field.cones()) {
    const double r = std::max(c.ra, c.rb);
    lo = lo.cwiseMin(c.a - Vector3d::Constant(r)).cwiseMin(c.b - Vector3d::Constant(r));
    hi = hi.cwiseMax(c.a + Vector3d::Constant(r)).cwiseMax(c.b + Vector3d::Constant(r));
  }
  const double margin = 2 * field.blend() + 2.5 * h;
  lo -= Vector3d::Constant(margin);
  hi += Vector3d::Constant(margin);
  const Eigen::Vector3i n = ((hi - lo) / h).array().ceil().cast<int>() + 1;
  const double total = double(n.x()) * n.y() * n.z();
  if (total > 2e7)
    return ResourceExhaustedError("body grid would have " + std::to_string(total) +
                                  " points (over 2e7): ask for fewer triangles or a smaller oversample");
  const int nx = n.x(), ny = n.y(), nz = n.z();
  auto index = [&](int i, int j, int k) { return (std::int64_t(k) * ny + j) * nx + i; };
  auto point = [&](std::int64_t g) {
    const int i = int(g % nx), j = int((g / nx) % ny), k = int(g / (std::int64_t(nx) * ny));
    return Vector3d(lo.x() + i * h, lo.y() + j * h, lo.z() + k * h);
  };

  std::vector<double> f(static_cast<std::size_t>(total));
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double v = field(Vector3d(lo.x() + i * h, lo.y() + j * h, lo.z() + k * h));
        if (std::abs(v) < 1e-9 * h) v = 1e-9 * h;  // no grid value exactly on the surface
        f[index(i, j, k)] = v;
      }

  TriMesh mesh;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_vertex;
  edge_vertex.reserve(static_cast<std::size_t>(total / 8));
  auto crossing = [&](std::int64_t ga, std::int64_t gb) -> std::uint32_t {
    if (ga > gb) std::swap(ga, gb);
    const std::uint64_t key = std::uint64_t(ga) * std::uint64_t(total) + std::uint64_t(gb);
    auto [it, inserted] = edge_vertex.try_emplace(key, static_cast<std::uint32_t>(mesh.pos.size()));
    if (inserted) {
      const double fa = f[ga], fb = f[gb];
      const double t = fa / (fa - fb);
      mesh.pos.push_back(point(ga) + t * (point(gb) - point(ga)));
    }
    return it->second;
  };
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, const Vector3d& grad) {
    const Vector3d nrm = (mesh.pos[b] - mesh.pos[a]).cross(mesh.pos[c] - mesh.pos[a]);
    if (nrm.dot(grad) >= 0)
      mesh.tri.push_back({a, b, c});
    else
      mesh.tri.push_back({a, c, b});
  };

  // Corners of a cube by bits (x = 1, y = 2, z = 4); the 6 tetrahedra 0 -> e_a -> e_a+e_b -> 7.
  static constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                      {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        std::int64_t g[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          g[c] = index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          (f[g[c]] < 0 ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (const auto& tet : kTets) {
          std::int64_t v[4];
          double fv[4];
          int inside[4], outside[4], ni = 0, no = 0;
          for (int q = 0; q < 4; ++q) {
            v[q] = g[tet[q]];
            fv[q] = f[v[q]];
            if (fv[q] < 0)
              inside[ni++] = q;
            else
              outside[no++] = q;
          }
          if (ni == 0 || no == 0) continue;
          // Gradient of the linear interpolant (the path 0 -> 1 -> 2 -> 3 steps one axis at a time).
          Vector3d grad;
          for (int q = 0; q < 3; ++q) {
            const int axis_bit = tet[q + 1] ^ tet[q];
            const int axis = axis_bit == 1 ? 0 : (axis_bit == 2 ? 1 : 2);
            grad[axis] = fv[q + 1] - fv[q];
          }
          if (ni == 1 || no == 1) {
            const int lone = ni == 1 ? inside[0] : outside[0];
            const int* others = ni == 1 ? outside : inside;
            emit(crossing(v[lone], v[others[0]]), crossing(v[lone], v[others[1]]), crossing(v[lone], v[others[2]]),
                 grad);
          } else {
            // Quad ac, ad, bd, bc (a, b inside; c, d outside), split by its shorter diagonal.
            const std::uint32_t ac = crossing(v[inside[0]], v[outside[0]]);
            const std::uint32_t ad = crossing(v[inside[0]], v[outside[1]]);
            const std::uint32_t bd = crossing(v[inside[1]], v[outside[1]]);
            const std::uint32_t bc = crossing(v[inside[1]], v[outside[0]]);
            if ((mesh.pos[ac] - mesh.pos[bd]).squaredNorm() <= (mesh.pos[ad] - mesh.pos[bc]).squaredNorm()) {
              emit(ac, ad, bd, grad);
              emit(ac, bd, bc, grad);
            } else {
              emit(ad, bd, bc, grad);
              emit(ad, bc, ac, grad);
            }
          }
        }
      }
  return mesh;
}

// ------------------------------------------------------------------------------------------------
// Half-edge connectivity, edge flips and tangential relaxation.

/// Half-edge 3t+k of triangle t runs from corner k to corner k+1. Closed manifold meshes only.
class HalfEdges {
 public:
  /// Pairs every half-edge with its opposite. Fails on boundary, non-manifold or inconsistently
  /// oriented edges, naming the first one found.
  static StatusOr<HalfEdges> Build(std::uint32_t num_vertices, const std::vector<Triangle>& tri);

  std::uint32_t from(std::uint32_t h) const { return tri_[h / 3][h % 3]; }
  std::uint32_t to(std::uint32_t h) const { return tri_[h / 3][(h % 3 + 1) % 3]; }
  static std::uint32_t next(std::uint32_t h) { return h - h % 3 + (h % 3 + 1) % 3; }
  static std::uint32_t prev(std::uint32_t h) { return h - h % 3 + (h % 3 + 2) % 3; }
  std::uint32_t opp(std::uint32_t h) const { return opp_[h]; }
  std::uint32_t out(std::uint32_t v) const { return out_[v]; }
  /// Next outgoing half-edge around from(h) (clockwise seen from outside).
  std::uint32_t rotate(std::uint32_t h) const { return opp_[prev(h)]; }
  std::uint32_t num_half_edges() const { return static_cast<std::uint32_t>(opp_.size()); }
  const std::vector<Triangle>& triangles() const { return tri_; }

  int Valence(std::uint32_t v) const {
    int n = 0;
    std::uint32_t h = out_[v];
    do {
      ++n;
      h = rotate(h);
    } while (h != out_[v] && n < 100000);
    return n;
  }
  bool HasEdge(std::uint32_t u, std::uint32_t w) const {
    std::uint32_t h = out_[u];
    int guard = 0;
    do {
      if (to(h) == w) return true;
      h = rotate(h);
    } while (h != out_[u] && ++guard < 100000);
    return false;
  }
  template <class F>
  void ForEachNeighbour(std::uint32_t v, F&& fn) const {
    std::uint32_t h = out_[v];
    int guard = 0;
    do {
      fn(to(h));
      h = rotate(h);
    } while (h != out_[v] && ++guard < 100000);
  }

  /// Replaces the edge of h (a->b, triangles abc and bad) by c-d: triangles cad and dbc.
  void Flip(std::uint32_t h) {
    const std::uint32_t g = opp_[h];
    const std::uint32_t t1 = h / 3, t2 = g / 3;
    const std::uint32_t a = from(h), b = to(h), c = to(next(h)), d = to(next(g));
    const std::uint32_t o_bc = opp_[next(h)], o_ca = opp_[prev(h)];
    const std::uint32_t o_ad = opp_[next(g)], o_db = opp_[prev(g)];
    tri_[t1] = {c, a, d};
    tri_[t2] = {d, b, c};
    Link(3 * t1 + 0, o_ca);
    Link(3 * t1 + 1, o_ad);
    Link(3 * t1 + 2, 3 * t2 + 2);
    Link(3 * t2 + 0, o_db);
    Link(3 * t2 + 1, o_bc);
    out_[a] = 3 * t1 + 1;
    out_[b] = 3 * t2 + 1;
    out_[c] = 3 * t1 + 0;
    out_[d] = 3 * t2 + 0;
  }

 private:
  void Link(std::uint32_t x, std::uint32_t y) {
    opp_[x] = y;
    opp_[y] = x;
  }
  std::vector<Triangle> tri_;
  std::vector<std::uint32_t> opp_;
  std::vector<std::uint32_t> out_;
};

StatusOr<HalfEdges> HalfEdges::Build(std::uint32_t num_vertices, const std::vector<Triangle>& tri) {
  HalfEdges he;
  he.tri_ = tri;
  const std::uint32_t nh = static_cast<std::uint32_t>(tri.size() * 3);
  he.opp_.assign(nh, kNone);
  he.out_.assign(num_vertices, kNone);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(nh);
  for (std::uint32_t h = 0; h < nh; ++h) {
    const std::uint32_t u = he.from(h), w = he.to(h);
    keyed[h] = {(std::uint64_t(std::min(u, w)) << 32) | std::max(u, w), h};
    if (he.out_[u] == kNone) he.out_[u] = h;
  }
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t i = 0; i < keyed.size();) {
    std::size_t j = i;
    while (j < keyed.size() && keyed[j].first == keyed[i].first) ++j;
    const std::uint32_t u = std::uint32_t(keyed[i].first >> 32), w = std::uint32_t(keyed[i].first);
    const std::string edge = "edge " + std::to_string(u) + "-" + std::to_string(w);
    if (j - i == 1) return FailedPreconditionError(edge + " is on a boundary (in one triangle only)");
    if (j - i > 2)
      return FailedPreconditionError(edge + " is non-manifold (in " + std::to_string(j - i) + " triangles)");
    const std::uint32_t h1 = keyed[i].second, h2 = keyed[i + 1].second;
    if (he.from(h1) == he.from(h2))
      return FailedPreconditionError(edge + " has inconsistently oriented triangles " + std::to_string(h1 / 3) +
                                     " and " + std::to_string(h2 / 3));
    he.Link(h1, h2);
    i = j;
  }
  return he;
}

/// Sum over vertices of (valence - 6)^2 for the four vertices of a flip, before and after.
bool FlipImprovesValence(int va, int vb, int vc, int vd) {
  auto sq = [](int x) { return (x - 6) * (x - 6); };
  const int before = sq(va) + sq(vb) + sq(vc) + sq(vd);
  const int after = sq(va - 1) + sq(vb - 1) + sq(vc + 1) + sq(vd + 1);
  return after < before;
}

/// Smallest angle (radians) of triangle pqr.
double MinAngle(const Vector3d& p, const Vector3d& q, const Vector3d& r) {
  auto angle = [](const Vector3d& o, const Vector3d& x, const Vector3d& y) {
    const Vector3d u = x - o, w = y - o;
    return std::atan2(u.cross(w).norm(), u.dot(w));
  };
  return std::min({angle(p, q, r), angle(q, r, p), angle(r, p, q)});
}

enum class FlipRule { kValence, kMinAngle };

/// One pass over all edges in index order. A flip must keep the two triangles nearly coplanar and
/// unfolded, must not create an existing edge or a vertex of valence < 3, and must either reduce the
/// valence deviation (kValence) or increase the smaller minimum angle of the pair (kMinAngle).
int FlipPass(HalfEdges& he, const std::vector<Vector3d>& pos, FlipRule rule) {
  int flips = 0;
  std::vector<int> valence(pos.size());
  for (std::uint32_t v = 0; v < pos.size(); ++v) valence[v] = he.Valence(v);
  for (std::uint32_t h = 0; h < he.num_half_edges(); ++h) {
    const std::uint32_t g = he.opp(h);
    if (g < h) continue;
    const std::uint32_t a = he.from(h), b = he.to(h), c = he.to(HalfEdges::next(h)), d = he.to(HalfEdges::next(g));
    if (c == d || valence[a] <= 3 || valence[b] <= 3) continue;
    const Vector3d &pa = pos[a], &pb = pos[b], &pc = pos[c], &pd = pos[d];
    const Vector3d n1 = (pb - pa).cross(pc - pa).normalized(), n2 = (pa - pb).cross(pd - pb).normalized();
    const Vector3d m1 = (pa - pc).cross(pd - pc).normalized(), m2 = (pb - pd).cross(pc - pd).normalized();
    if (!(n1.dot(n2) > 0.8) || !(m1.dot(m2) > 0.8) || !(m1.dot(n1 + n2) > 0) || !(m2.dot(n1 + n2) > 0)) continue;
    bool wanted = false;
    if (rule == FlipRule::kValence) {
      wanted = FlipImprovesValence(valence[a], valence[b], valence[c], valence[d]);
    } else {
      const double before = std::min(MinAngle(pa, pb, pc), MinAngle(pb, pa, pd));
      const double after = std::min(MinAngle(pc, pa, pd), MinAngle(pd, pb, pc));
      wanted = after > before + 1e-6;
    }
    if (!wanted || he.HasEdge(c, d)) continue;
    he.Flip(h);
    --valence[a];
    --valence[b];
    ++valence[c];
    ++valence[d];
    ++flips;
  }
  return flips;
}

/// Gauss-Seidel pass in vertex order: moves every vertex towards the centroid of its neighbours
/// within the tangent plane of the iso-surface (lambda of the way; normal = field gradient), then
/// newton_steps back onto F = 0. A move is kept only if every triangle around the vertex still faces
/// along the surface normal there (no folds).
void RelaxPass(const HalfEdges& he, const BodyField& field, double h, double lambda, int newton_steps,
               std::vector<Vector3d>& pos) {
  const double eps = 0.05 * h;
  BodyField::Subset near;
  for (std::uint32_t v = 0; v < pos.size(); ++v) {
    Vector3d c = Vector3d::Zero();
    int n = 0;
    he.ForEachNeighbour(v, [&](std::uint32_t w) {
      c += pos[w];
      ++n;
    });
    c /= n;
    field.Nearby(pos[v], 1.5 * h, near);
    const Vector3d nrm = field.Gradient(pos[v], eps, near).normalized();
    Vector3d d = c - pos[v];
    d -= nrm * nrm.dot(d);
    const Vector3d moved = field.Project(pos[v] + lambda * d, eps, newton_steps, near);
    if (!moved.allFinite()) continue;
    const Vector3d old = pos[v];
    pos[v] = moved;
    bool folded = false;
    std::uint32_t hv = he.out(v);
    do {
      const Triangle& t = he.triangles()[hv / 3];
      const Vector3d tn = (pos[t[1]] - pos[t[0]]).cross(pos[t[2]] - pos[t[0]]);
      if (!(tn.dot(nrm) > 0.2 * tn.norm())) folded = true;
      hv = he.rotate(hv);
    } while (hv != he.out(v) && !folded);
    if (folded) pos[v] = old;
  }
}

// ------------------------------------------------------------------------------------------------
// Decimation: shortest edge first, to the midpoint on the surface.

/// Collapses edges, shortest first, each to its midpoint projected onto F = 0, until at most target
/// triangles remain. Every collapse keeps a closed 2-manifold of the same genus (link condition,
/// valence >= 3) and is skipped if a surrounding triangle would turn by more than ~70 degrees or
/// degenerate. Deterministic: ties are broken by vertex index.
class Decimator {
 public:
  Decimator(TriMesh& mesh, const BodyField& field, double h) : m_(mesh), field_(field), h_(h) {
    vt_.resize(m_.pos.size());
    for (std::uint32_t t = 0; t < m_.tri.size(); ++t)
      for (std::uint32_t v : m_.tri[t]) vt_[v].push_back(t);
    tri_alive_.assign(m_.tri.size(), 1);
    vert_alive_.assign(m_.pos.size(), 1);
    stamp_.assign(m_.pos.size(), 0);
    for (const Triangle& t : m_.tri)
      for (int k = 0; k < 3; ++k)
        if (t[k] < t[(k + 1) % 3]) Push(t[k], t[(k + 1) % 3]);
  }

  /// Collapses an edge (the shortest that may go) of every triangle for which bad(triangle) holds,
  /// a few rounds.
  template <class Bad>
  void CollapseWhere(const Bad& bad) {
    for (int round = 0; round < 3; ++round) {
      int done = 0;
      for (std::uint32_t t = 0; t < m_.tri.size(); ++t) {
        if (!tri_alive_[t]) continue;
        const Triangle tr = m_.tri[t];
        if (!bad(m_.pos[tr[0]], m_.pos[tr[1]], m_.pos[tr[2]])) continue;
        std::array<std::pair<double, int>, 3> edges;
        for (int k = 0; k < 3; ++k) edges[k] = {(m_.pos[tr[k]] - m_.pos[tr[(k + 1) % 3]]).squaredNorm(), k};
        std::sort(edges.begin(), edges.end());
        for (const auto& [len2, k] : edges) {
          if (Collapse(std::min(tr[k], tr[(k + 1) % 3]), std::max(tr[k], tr[(k + 1) % 3]))) {
            ++done;
            break;
          }
        }
      }
      if (done == 0) break;
    }
    Compact();
  }

  void Run(std::size_t target) {
    std::size_t alive = m_.tri.size();
    while (alive > target && !queue_.empty()) {
      const Entry e = queue_.top();
      queue_.pop();
      if (!vert_alive_[e.a] || !vert_alive_[e.b] || stamp_[e.a] != e.sa || stamp_[e.b] != e.sb) continue;
      if (Collapse(e.a, e.b)) alive -= 2;
    }
    Compact();
  }

 private:
  struct Entry {
    double len2;
    std::uint32_t a, b, sa, sb;
    bool operator<(const Entry& o) const {  // priority_queue is a max-heap: invert
      if (len2 != o.len2) return len2 > o.len2;
      if (a != o.a) return a > o.a;
      return b > o.b;
    }
  };

  void Push(std::uint32_t a, std::uint32_t b) {
    queue_.push({(m_.pos[a] - m_.pos[b]).squaredNorm(), a, b, stamp_[a], stamp_[b]});
  }

  /// Sorted distinct neighbours of v.
  void Ring(std::uint32_t v, std::vector<std::uint32_t>& out) const {
    out.clear();
    for (std::uint32_t t : vt_[v])
      for (std::uint32_t w : m_.tri[t])
        if (w != v) out.push_back(w);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  bool Collapse(std::uint32_t a, std::uint32_t b) {
    Ring(a, ring_a_);
    Ring(b, ring_b_);
    shared_.clear();
    std::set_intersection(ring_a_.begin(), ring_a_.end(), ring_b_.begin(), ring_b_.end(), std::back_inserter(shared_));
    // The two triangles on the edge, and the link condition: a and b share exactly their apexes.
    std::uint32_t edge_tris[2], n_edge = 0;
    for (std::uint32_t t : vt_[a]) {
      const Triangle& tr = m_.tri[t];
      if (tr[0] == b || tr[1] == b || tr[2] == b) {
        if (n_edge == 2) return false;
        edge_tris[n_edge++] = t;
      }
    }
    if (n_edge != 2 || shared_.size() != 2) return false;
    for (std::uint32_t c : shared_)
      if (vt_[c].size() <= 3) return false;                  // would drop to valence 2
    if (ring_a_.size() + ring_b_.size() <= 6) return false;  // a tetrahedron cannot shrink further

    BodyField::Subset near;
    Vector3d p = 0.5 * (m_.pos[a] + m_.pos[b]);
    field_.Nearby(p, h_, near);
    p = field_.Project(p, 0.05 * h_, 2, near);
    if (!p.allFinite()) return false;
    // No surrounding triangle may flip or degenerate.
    for (std::uint32_t v : {a, b})
      for (std::uint32_t t : vt_[v]) {
        if (t == edge_tris[0] || t == edge_tris[1]) continue;
        const Triangle& tr = m_.tri[t];
        Vector3d q[3];
        for (int k = 0; k < 3; ++k) q[k] = (tr[k] == a || tr[k] == b) ? p : m_.pos[tr[k]];
        const Vector3d before = (m_.pos[tr[1]] - m_.pos[tr[0]]).cross(m_.pos[tr[2]] - m_.pos[tr[0]]);
        const Vector3d after = (q[1] - q[0]).cross(q[2] - q[0]);
        if (!(after.dot(before) > 0.35 * after.norm() * before.norm())) return false;
        if (!(MinAngle(q[0], q[1], q[2]) > 0.05)) return false;
      }

    for (std::uint32_t t : {edge_tris[0], edge_tris[1]}) {
      tri_alive_[t] = 0;
      for (std::uint32_t v : m_.tri[t]) std::erase(vt_[v], t);
    }
    for (std::uint32_t t : vt_[a]) {
      for (std::uint32_t& v : m_.tri[t])
        if (v == a) v = b;
      vt_[b].push_back(t);
    }
    vt_[a].clear();
    vert_alive_[a] = 0;
    m_.pos[b] = p;
    ++stamp_[b];
    Ring(b, ring_b_);
    for (std::uint32_t w : ring_b_) Push(std::min(b, w), std::max(b, w));
    return true;
  }

  void Compact() {
    std::vector<std::uint32_t> remap(m_.pos.size(), kNone);
    std::vector<Vector3d> pos;
    for (std::uint32_t v = 0; v < m_.pos.size(); ++v)
      if (vert_alive_[v] && !vt_[v].empty()) {
        remap[v] = static_cast<std::uint32_t>(pos.size());
        pos.push_back(m_.pos[v]);
      }
    std::vector<Triangle> tri;
    for (std::uint32_t t = 0; t < m_.tri.size(); ++t)
      if (tri_alive_[t]) tri.push_back({remap[m_.tri[t][0]], remap[m_.tri[t][1]], remap[m_.tri[t][2]]});
    m_.pos = std::move(pos);
    m_.tri = std::move(tri);
  }

  TriMesh& m_;
  const BodyField& field_;
  double h_;
  std::vector<std::vector<std::uint32_t>> vt_;
  std::vector<char> tri_alive_, vert_alive_;
  std::vector<std::uint32_t> stamp_;
  std::priority_queue<Entry> queue_;
  std::vector<std::uint32_t> ring_a_, ring_b_, shared_;
};

// ------------------------------------------------------------------------------------------------
// Surface checks.

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::uint32_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t Find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(std::uint32_t a, std::uint32_t b) { parent[Find(a)] = Find(b); }
};

// ------------------------------------------------------------------------------------------------
// Skinning weights.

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

/// A triangle facing away from the surface: its normal against the mean of the field normals at its
/// three corners (a triangle across a narrow crease faces along the crease's bisector, which is fine).
bool IsFolded(const BodyField& field, double h, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  BodyField::Subset near;
  Vector3d mean = Vector3d::Zero();
  for (const Vector3d* p : {&a, &b, &c}) {
    field.Nearby(*p, h, near);
    mean += field.Gradient(*p, 0.05 * h, near).normalized();
  }
  return !((b - a).cross(c - a).dot(mean) > 0);
}

int CountFolded(const TriMesh& m, const BodyField& field, double h) {
  int bad = 0;
  for (const Triangle& t : m.tri) bad += IsFolded(field, h, m.pos[t[0]], m.pos[t[1]], m.pos[t[2]]) ? 1 : 0;
  return bad;
}

RestPositions ToMatrix(const std::vector<Vector3d>& pos) {
  RestPositions m(static_cast<Eigen::Index>(pos.size()), 3);
  for (std::size_t i = 0; i < pos.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = pos[i].transpose();
  return m;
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

/// Grid spacing for polygonisation: a coarse trial measures the surface area and how many triangles
/// marching tetrahedra make per cell, then the spacing is set for oversample * target triangles.
template <class ConesFor>
StatusOr<double> ChooseGridSpacing(const ConesFor& cones_for, double blend, const BodyOptions& opt) {
  const double area_guess = ConeAreaEstimate(cones_for(0).first);
  const double h_trial = std::sqrt(3.0 * area_guess / opt.target_triangles) * 2.5;
  const BodyField trial_field(cones_for(h_trial).first, blend);
  ESSGRAPH_ASSIGN_OR_RETURN(const TriMesh trial, MarchingTetrahedra(trial_field, h_trial));
  double area = 0;
  for (const Triangle& t : trial.tri)
    area += 0.5 * (trial.pos[t[1]] - trial.pos[t[0]]).cross(trial.pos[t[2]] - trial.pos[t[0]]).norm();
  if (trial.tri.empty() || !(area > 0)) return InternalError("body trial polygonisation is empty");
  const double per_cell = trial.tri.size() * h_trial * h_trial / area;  // triangles per h^2 of surface
  return std::sqrt(per_cell * area / (opt.oversample * opt.target_triangles));
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Public API.

double EstimateStature(const Skeleton& skel) {
  if (skel.size() == 0) return 0;
  const auto children = ChildrenOf(skel);
  // Longest leaf-to-leaf path: for each joint, the two deepest downward branches.
  std::vector<double> down(skel.size(), 0.0);
  double best = 0;
  for (int j = static_cast<int>(skel.size()) - 1; j >= 0; --j) {
    double first = skel.joints[j].end_site.norm(), second = 0;
    for (int c : children[j]) {
      const double branch = down[c] + skel.joints[c].offset.norm();
      if (branch > first) {
        second = first;
        first = branch;
      } else if (branch > second) {
        second = branch;
      }
    }
    down[j] = first;
    if (j == 0 && IsCarrierRoot(skel, children)) continue;  // its bone to the pelvis is not body
    best = std::max(best, first + second);
  }
  return best / 1.4;
}

BoneRadii DefaultBoneRadii(const Skeleton& skel, const BodyOptions& opt) {
  const double stature = opt.stature > 0 ? opt.stature : EstimateStature(skel);
  const auto children = ChildrenOf(skel);
  const std::vector<int> leaves = LeafCounts(skel, children);
  const std::vector<Part> parts = ClassifyJoints(skel, children, stature);
  BoneRadii r;
  r.joint.resize(skel.size());
  r.end.resize(skel.size());
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    PartRadius pr = RadiusOf(parts[j]);
    if (parts[j] == Part::kUnknown) {
      // Unknown names: trunk-like if three or more end effectors hang below, else a limb whose
      // thickness follows its length.
      if (leaves[j] >= 3) {
        pr = {0.05, 0.045};
      } else {
        const double bone = LongestBone(skel, children, static_cast<int>(j));
        const double frac = std::clamp(0.15 * bone / std::max(stature, 1e-9), 0.008, 0.035);
        pr = {frac, 0.8 * frac};
      }
    }
    r.joint[j] = pr.joint * stature * opt.radius_scale;
    r.end[j] = pr.end * stature * opt.radius_scale;
    if (j == 0 && IsCarrierRoot(skel, children)) r.joint[j] = r.end[j] = 0;
    if (j < opt.joint_radius.size() && opt.joint_radius[j] > 0) r.joint[j] = opt.joint_radius[j];
    if (j < opt.end_radius.size() && opt.end_radius[j] > 0) r.end[j] = opt.end_radius[j];
  }
  return r;
}

std::vector<Eigen::Isometry3d> SkinningTransforms(const Skeleton& skel, std::span<const LocalPose> pose) {
  std::vector<Eigen::Isometry3d> g = ForwardKinematics(skel, pose);
  const std::vector<Eigen::Isometry3d> rest = RestPoseGlobals(skel);
  for (std::size_t j = 0; j < g.size(); ++j) g[j] = g[j] * rest[j].inverse(Eigen::Isometry);
  return g;
}

StatusOr<SurfaceStats> CheckClosedSurface(const Topology& topology, const RestPositions& positions) {
  const std::uint32_t nv = topology.num_vertices;
  if (positions.rows() != Eigen::Index(nv))
    return InvalidArgumentError("surface has " + std::to_string(positions.rows()) + " positions for " +
                                std::to_string(nv) + " vertices");
  if (topology.triangles.empty()) return FailedPreconditionError("surface has no triangles");
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    const Triangle& tri = topology.triangles[t];
    for (std::uint32_t v : tri)
      if (v >= nv)
        return InvalidArgumentError("triangle " + std::to_string(t) + " references vertex " + std::to_string(v));
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
      return FailedPreconditionError("triangle " + std::to_string(t) + " repeats a vertex");
  }
  ESSGRAPH_ASSIGN_OR_RETURN(const HalfEdges he, HalfEdges::Build(nv, topology.triangles));
  SurfaceStats s;
  s.vertices = nv;
  s.triangles = topology.num_triangles();
  s.edges = he.num_half_edges() / 2;
  // Every vertex used, and its triangles form one fan (no pinched vertices).
  std::vector<int> outgoing(nv, 0);
  for (std::uint32_t h = 0; h < he.num_half_edges(); ++h) ++outgoing[he.from(h)];
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (outgoing[v] == 0) return FailedPreconditionError("vertex " + std::to_string(v) + " is in no triangle");
    if (he.Valence(v) != outgoing[v])
      return FailedPreconditionError("vertex " + std::to_string(v) + " is non-manifold (its " +
                                     std::to_string(outgoing[v]) + " triangles form more than one fan)");
  }
  UnionFind uf(nv);
  for (const Triangle& t : topology.triangles) {
    uf.Join(t[0], t[1]);
    uf.Join(t[1], t[2]);
  }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (uf.Find(v) == v) ++s.components;
  s.euler = int(s.vertices) - int(s.edges) + int(s.triangles);
  s.min_area = std::numeric_limits<double>::infinity();
  s.min_angle_deg = 180;
  for (const Triangle& t : topology.triangles) {
    const Vector3d a = positions.row(t[0]).transpose(), b = positions.row(t[1]).transpose(),
                   c = positions.row(t[2]).transpose();
    s.volume += a.dot(b.cross(c)) / 6.0;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    s.area += area;
    s.min_area = std::min(s.min_area, area);
    s.min_angle_deg = std::min(s.min_angle_deg, MinAngle(a, b, c) * 180.0 / std::numbers::pi);
  }
  s.mean_area = s.area / s.triangles;
  return s;
}

StatusOr<SurfaceStats> ValidateClosedGenus0Surface(const Topology& topology, const RestPositions& positions,
                                                   double min_area_ratio) {
  ESSGRAPH_ASSIGN_OR_RETURN(SurfaceStats s, CheckClosedSurface(topology, positions));
  if (s.components != 1)
    return FailedPreconditionError("surface has " + std::to_string(s.components) + " connected components");
  if (s.euler != 2)
    return FailedPreconditionError("surface has Euler characteristic " + std::to_string(s.euler) + " (genus " +
                                   std::to_string((2 - s.euler) / 2) + "), expected 2 (genus 0)");
  if (!(s.volume > 0))
    return FailedPreconditionError("surface encloses signed volume " + std::to_string(s.volume) +
                                   " m^3: triangles do not face outwards");
  if (!(s.min_area >= min_area_ratio * s.mean_area))
    return FailedPreconditionError("smallest triangle has area " + std::to_string(s.min_area) + " m^2, below " +
                                   std::to_string(min_area_ratio) + " of the mean " + std::to_string(s.mean_area));
  return s;
}

namespace {

/// Turns the fine marching-tetrahedra mesh into the final one, keeping its topology: decimation to
/// the target count, edge flips with tangential relaxation, then collapsing what relaxation could
/// not fix (triangles under 20% of the mean area, triangles folded across narrow creases) and a
/// short polish. Returns the mean edge length, the scale used for relaxation.
StatusOr<double> Remesh(const BodyField& field, double grid_h, double area, const BodyOptions& opt, TriMesh& mesh) {
  Decimator(mesh, field, grid_h).Run(static_cast<std::size_t>(opt.target_triangles));
  const double edge = std::sqrt(4.0 * area / std::max<std::size_t>(mesh.tri.size(), 1) / std::sqrt(3.0));
  const double hr = std::max(edge, grid_h);
  ESSGRAPH_ASSIGN_OR_RETURN(HalfEdges he, HalfEdges::Build(static_cast<std::uint32_t>(mesh.pos.size()), mesh.tri));
  for (int it = 0; it < opt.relax_iterations; ++it) {
    FlipPass(he, mesh.pos, it + 2 < opt.relax_iterations ? FlipRule::kValence : FlipRule::kMinAngle);
    RelaxPass(he, field, hr, 0.6, 1, mesh.pos);
  }
  if (opt.relax_iterations > 0) FlipPass(he, mesh.pos, FlipRule::kMinAngle);
  mesh.tri = he.triangles();

  double mean_area = 0;
  for (const Triangle& t : mesh.tri)
    mean_area += 0.5 * (mesh.pos[t[1]] - mesh.pos[t[0]]).cross(mesh.pos[t[2]] - mesh.pos[t[0]]).norm();
  mean_area /= std::max<std::size_t>(mesh.tri.size(), 1);
  Decimator(mesh, field, grid_h).CollapseWhere([&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
    return 0.5 * (b - a).cross(c - a).norm() < 0.2 * mean_area;
  });
  ESSGRAPH_ASSIGN_OR_RETURN(he, HalfEdges::Build(static_cast<std::uint32_t>(mesh.pos.size()), mesh.tri));
  for (int it = 0; it < 3; ++it) {
    FlipPass(he, mesh.pos, FlipRule::kMinAngle);
    RelaxPass(he, field, hr, 0.5, 1, mesh.pos);
  }
  RelaxPass(he, field, hr, 0.0, 3, mesh.pos);  // settle onto the surface
  mesh.tri = he.triangles();

  if (CountFolded(mesh, field, hr) > 0) {
    Decimator(mesh, field, grid_h).CollapseWhere([&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
      return IsFolded(field, hr, a, b, c);
    });
    ESSGRAPH_ASSIGN_OR_RETURN(he, HalfEdges::Build(static_cast<std::uint32_t>(mesh.pos.size()), mesh.tri));
    RelaxPass(he, field, hr, 0.3, 2, mesh.pos);
    mesh.tri = he.triangles();
  }
  return hr;
}

/// Builds the body around the pose with global joint transforms g (rest or bind pose): the attempt
/// loop of polygonise, check topology, decimate, relax, validate, weigh. Vertices and weights are
/// in the coordinates of that pose.
StatusOr<SkinnedMesh> BodyAroundPose(const Skeleton& skel, const std::vector<Eigen::Isometry3d>& globals,
                                     const BoneRadii& base, double scale_len, const BodyOptions& opt) {
  Status last = InternalError("no attempt made");
  for (int attempt = 0; attempt < opt.max_attempts; ++attempt) {
    // Retries resolve near-contacts better (finer grid) and open them (thinner bones, less blend).
    const double shrink = std::pow(0.9, attempt);
    const double refine = std::pow(0.8, attempt);
    const double blend = opt.blend * scale_len * shrink;
    auto cones_for = [&](double h) {
      std::vector<double> rj(base.joint), re(base.end);
      for (double& r : rj)
        if (r > 0) r = std::max(r * shrink, opt.min_radius_cells * h);
      for (double& r : re)
        if (r > 0) r = std::max(r * shrink, opt.min_radius_cells * h);
      return std::make_pair(BoneCones(skel, globals, rj, re), rj);
    };
    if (cones_for(0).first.empty()) return InvalidArgumentError("skeleton has no bone to build a body around");
    ESSGRAPH_ASSIGN_OR_RETURN(const double h, ChooseGridSpacing(cones_for, blend, opt));
    const double grid_h = h * refine;
    auto [cones, rj] = cones_for(grid_h);
    const BodyField field(cones, blend);
    ESSGRAPH_ASSIGN_OR_RETURN(TriMesh mesh, MarchingTetrahedra(field, grid_h));
    Topology topo;
    topo.num_vertices = static_cast<std::uint32_t>(mesh.pos.size());
    topo.triangles = mesh.tri;
    // Topology is fixed from here on (collapses and flips keep it): reject handles now.
    StatusOr<SurfaceStats> raw = CheckClosedSurface(topo, ToMatrix(mesh.pos));
    if (!raw.ok()) return InternalError("marching tetrahedra produced a broken surface: " + raw.status().message());
    if (raw->components != 1 || raw->euler != 2) {
      last = FailedPreconditionError("body surface has " + std::to_string(raw->components) +
                                     " components and Euler characteristic " + std::to_string(raw->euler) +
                                     " (limbs touching or too thin in the rest pose?)");
      continue;
    }
    ESSGRAPH_ASSIGN_OR_RETURN(const double hr, Remesh(field, grid_h, raw->area, opt, mesh));
    topo.num_vertices = static_cast<std::uint32_t>(mesh.pos.size());
    topo.triangles = mesh.tri;

    if (const int inverted = CountFolded(mesh, field, hr); inverted > 0) {
      last = FailedPreconditionError("body surface has " + std::to_string(inverted) +
                                     " folded triangles after relaxation");
      continue;
    }
    SkinnedMesh body;
    body.rest = ToMatrix(mesh.pos);
    StatusOr<SurfaceStats> stats = ValidateClosedGenus0Surface(topo, body.rest, opt.min_area_ratio);
    if (!stats.ok()) {
      last = stats.status();
      continue;
    }
    body.topology = std::move(topo);
    for (const Joint& j : skel.joints) body.bones.push_back(j.name);
    ComputeSkinWeights(skel, cones, rj, opt.skin_sigma, hr, body);
    ESSGRAPH_RETURN_IF_ERROR(ValidateSkinnedMesh(body));
    return body;
  }
  return last.WithContext("generating the body (" + std::to_string(opt.max_attempts) + " attempts)");
}

/// Bind pose for a rest pose whose arms touch the body: every upper arm turned to point away from
/// the trunk, 45 degrees below horizontal (up = from the root towards the head). Identity elsewhere.
std::vector<Eigen::Quaterniond> ArmsOutBindRotations(const Skeleton& skel, double stature) {
  const auto children = ChildrenOf(skel);
  const std::vector<Part> parts = ClassifyJoints(skel, children, stature);
  const std::vector<Vector3d> pos = RestPositionsOf(skel);
  std::vector<Eigen::Quaterniond> rot(skel.size(), Eigen::Quaterniond::Identity());
  Vector3d up = Vector3d::UnitY();
  for (std::uint32_t j = 0; j < skel.size(); ++j)
    if (parts[j] == Part::kHead && (pos[j] - pos[0]).norm() > 1e-9) {
      up = (pos[j] - pos[0]).normalized();
      break;
    }
  const double c = std::cos(std::numbers::pi / 4), s = std::sin(std::numbers::pi / 4);
  for (std::uint32_t j = 0; j < skel.size(); ++j) {
    const int parent = skel.joints[j].parent;
    if (parts[j] != Part::kUpperArm || (parent >= 0 && parts[parent] == Part::kUpperArm)) continue;
    if (children[j].size() != 1) continue;
    int trunk = parent;
    while (trunk >= 0 && parts[trunk] != Part::kChest && parts[trunk] != Part::kSpine &&
           parts[trunk] != Part::kPelvis && parts[trunk] != Part::kNeck)
      trunk = skel.joints[trunk].parent;
    if (trunk < 0) continue;
    Vector3d out = pos[j] - pos[trunk];
    out -= up * up.dot(out);
    const Vector3d bone = pos[children[j][0]] - pos[j];
    if (out.norm() < 1e-6 || bone.norm() < 1e-6) continue;
    const Vector3d target = c * out.normalized() - s * up;
    rot[j] = Eigen::Quaterniond::FromTwoVectors(bone.normalized(), target);
  }
  return rot;
}

}  // namespace

StatusOr<SkinnedMesh> GenerateBody(const Skeleton& skel, const BodyOptions& opt) {
  ESSGRAPH_RETURN_IF_ERROR(CheckSkeleton(skel));
  if (opt.target_triangles < 100 || opt.target_triangles > 2000000)
    return InvalidArgumentError("target_triangles must be in [100, 2000000], got " +
                                std::to_string(opt.target_triangles));
  if (!(opt.blend > 0) || !(opt.radius_scale > 0) || !(opt.skin_sigma > 0) || !(opt.oversample >= 1) ||
      opt.max_attempts < 1)
    return InvalidArgumentError(
        "body options: blend, radius_scale and skin_sigma must be positive, oversample >= 1, max_attempts >= 1");
  for (const auto* v : {&opt.joint_radius, &opt.end_radius})
    if (!v->empty() && v->size() != skel.size())
      return InvalidArgumentError("per-joint radii have " + std::to_string(v->size()) + " entries for " +
                                  std::to_string(skel.size()) + " joints");
  if (!opt.bind_rotations.empty() && opt.bind_rotations.size() != skel.size())
    return InvalidArgumentError("bind_rotations has " + std::to_string(opt.bind_rotations.size()) + " entries for " +
                                std::to_string(skel.size()) + " joints");
  const double stature = opt.stature > 0 ? opt.stature : EstimateStature(skel);
  const BoneRadii base = DefaultBoneRadii(skel, opt);
  double max_radius = 0;
  for (double r : base.joint) max_radius = std::max(max_radius, r);
  const double scale_len = stature > 0 ? stature : 2.0 * max_radius;  // a single-joint blob has no stature
  if (!(scale_len > 0)) return InvalidArgumentError("skeleton has no extent and no radii to build a body from");

  const std::vector<Eigen::Isometry3d> rest = RestPoseGlobals(skel);
  auto bind_globals = [&](const std::vector<Eigen::Quaterniond>& rot) {
    std::vector<LocalPose> local(skel.size());
    for (std::uint32_t j = 0; j < skel.size(); ++j) {
      local[j].translation = skel.joints[j].offset;
      local[j].rotation = rot[j].normalized();
    }
    return ForwardKinematics(skel, local);
  };
  std::vector<Eigen::Isometry3d> bind = opt.bind_rotations.empty() ? rest : bind_globals(opt.bind_rotations);
  StatusOr<SkinnedMesh> body = BodyAroundPose(skel, bind, base, scale_len, opt);
  if (!body.ok() && opt.bind_rotations.empty() && opt.auto_arms_out &&
      body.status().code() == StatusCode::kFailedPrecondition) {
    const std::vector<Eigen::Quaterniond> arms = ArmsOutBindRotations(skel, scale_len);
    bool any = false;
    for (const auto& q : arms) any = any || q.angularDistance(Eigen::Quaterniond::Identity()) > 1e-6;
    if (any) {
      bind = bind_globals(arms);
      StatusOr<SkinnedMesh> retry = BodyAroundPose(skel, bind, base, scale_len, opt);
      if (retry.ok()) body = std::move(retry);
    }
  }
  if (!body.ok()) return body.status();
  // Built around a bind pose: skin it back to the rest pose, which becomes the mesh's rest.
  bool moved = false;
  for (std::size_t j = 0; j < rest.size(); ++j) moved = moved || !bind[j].isApprox(rest[j], 1e-12);
  if (moved) {
    std::vector<Eigen::Isometry3d> to_rest(rest.size());
    for (std::size_t j = 0; j < rest.size(); ++j) to_rest[j] = rest[j] * bind[j].inverse(Eigen::Isometry);
    for (Eigen::Index v = 0; v < body->rest.rows(); ++v) {
      const Vector3d x = body->rest.row(v).transpose();
      Vector3d y = Vector3d::Zero();
      for (int k = 0; k < SkinnedMesh::kMaxInfluences; ++k)
        y += double(body->influence_weight[v][k]) * (to_rest[body->influence_bone[v][k]] * x);
      body->rest.row(v) = y.transpose();
    }
    StatusOr<SurfaceStats> st = ValidateClosedGenus0Surface(body->topology, body->rest, opt.min_area_ratio);
    if (!st.ok()) return st.status().WithContext("body skinned from its bind pose back to the rest pose");
  }
  return body;
}

}  // namespace essgraph
