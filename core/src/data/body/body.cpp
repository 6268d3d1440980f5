// Generated body: the pipeline around the stages in this folder (see body_internal.h): polygonise,
// check topology, decimate, relax, validate, weigh, in attempts that refine the grid and thin the bones.
// See essgraph/data/body.h for the method.
#include "essgraph/data/body.h"

#include <cmath>
#include <string>

#include "body_internal.h"

namespace essgraph {

using namespace body_detail;

namespace {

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

/// Turns the fine marching-tetrahedra mesh into the final one, keeping its topology: decimation to
/// the target count, edge flips with tangential relaxation, then collapsing what relaxation could
/// not fix (triangles under 20% of the mean area, triangles folded across narrow creases) and a
/// short polish. Returns the mean edge length, the scale used for relaxation.
StatusOr<double> Remesh(const BodyField& field, double grid_h, double area, const BodyOptions& opt, TriMesh& mesh) {
  Decimate(mesh, field, grid_h, static_cast<std::size_t>(opt.target_triangles));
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
  CollapseWhere(mesh, field, grid_h, [&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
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
    CollapseWhere(mesh, field, grid_h, [&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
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

}  // namespace

std::vector<Eigen::Isometry3d> SkinningTransforms(const Skeleton& skel, std::span<const LocalPose> pose) {
  std::vector<Eigen::Isometry3d> g = ForwardKinematics(skel, pose);
  const std::vector<Eigen::Isometry3d> rest = RestPoseGlobals(skel);
  for (std::size_t j = 0; j < g.size(); ++j) g[j] = g[j] * rest[j].inverse(Eigen::Isometry);
  return g;
}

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
