// A body that essgraph generates itself around any skeleton: a smooth, closed, genus-0 triangle
// surface around the bones of the rest pose, with linear-blend-skinning weights from the bones.
//
// Method: every bone (joint -> child, joint -> end site) is a tapered capsule ("round cone") with a
// radius at each end; the body is the zero set of the smooth union (cubic smooth-min) of their signed
// distances, polygonised once by marching tetrahedra on the Freudenthal (Kuhn) 6-tetrahedra
// subdivision of a fine regular grid (watertight and manifold by construction, shared edge
// vertices), decimated to the wanted size by topology-preserving shortest-edge collapses, then
// improved by edge flips and tangential relaxation with reprojection onto the iso-surface, so that
// no rest triangle is degenerate (pose distances use per-triangle deformation gradients). Around
// 0.1-0.3 s for a humanoid at 8000 triangles (Release). The result is validated (closed, edge- and vertex-manifold, one
// component, Euler characteristic 2, positive volume, minimum triangle area) and an error explains any failure.
//
// Skinning: bone b of the SkinnedMesh is joint b of the skeleton; weights decay smoothly with the
// distance from a vertex to each bone's capsule, restricted to the nearest bone and its tree
// neighbours, four largest kept, renormalised. Skin frame t with SkinningTransforms(skel, pose_t).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/data/skeleton.h"

namespace essgraph {

/// Rest positions of a mesh, #V by 3, metres (the layout of SkinnedMesh::rest).
using RestPositions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct BodyOptions {
  /// Wanted triangle count: the result has at most this many (clean-up collapses of small or folded
  /// triangles usually leave 2-6% fewer).
  int target_triangles = 8000;
  /// Marching tetrahedra run on a grid fine enough for about oversample * target_triangles
  /// triangles, then shortest-edge collapses bring the count down: a fine grid resolves thin gaps
  /// (between legs, fingers) with the right topology.
  double oversample = 6.0;
  /// Body height used to scale the default radii, metres; <= 0 estimates it from the skeleton (the
  /// longest leaf-to-leaf bone path divided by 1.4, which is about right for humanoids).
  double stature = 0.0;
  /// Multiplies every default radius (not the explicit joint_radius / end_radius overrides).
  double radius_scale = 1.0;
  /// Optional per-joint radius at the joint, metres (size == skeleton size; entries <= 0 use the
  /// default from the joint's name or, for unknown names, its place in the tree).
  std::vector<double> joint_radius;
  /// Optional per-joint radius at the joint's end site, metres (same rules as joint_radius).
  std::vector<double> end_radius;
  /// Blend radius of the smooth union, as a fraction of the stature.
  double blend = 0.02;
  /// No capsule is thinner than this many grid cells (thin parts would otherwise fall apart).
  double min_radius_cells = 1.3;
  /// Edge-flip + tangential-relaxation passes after polygonisation.
  int relax_iterations = 10;
  /// Validation: every triangle's area is at least this fraction of the mean triangle area.
  double min_area_ratio = 0.02;
  /// Skinning falloff: w_b = exp(-((d_b - d_min) / sigma)^2), sigma = skin_sigma * radius of the
  /// nearest bone, with d_b the distance from the vertex to bone b's capsule surface.
  double skin_sigma = 0.6;
  /// Optional local rotation per joint (size == skeleton size) that turns the rest pose into the
  /// pose the surface is built around (bind pose); vertices are then skinned back to the rest pose,
  /// which stays the mesh's rest. Use it when limbs touch in the rest pose.
  std::vector<Eigen::Quaterniond> bind_rotations;
  /// If no genus-0 surface can be made around the rest pose (CMU's rest has the arms hanging
  /// against the thighs) and no bind_rotations are given, build around a bind pose with the upper
  /// arms turned to 45 degrees below horizontal, pointing away from the trunk.
  bool auto_arms_out = true;
  /// If the surface is not genus 0 (limbs touching in the rest pose make handles), try this many
  /// times in all, each retry on a 20% finer grid with radii and blend 10% thinner, before
  /// returning an error.
  int max_attempts = 3;
};

/// Generates the body around the rest pose of skel (metres; any orientation, any proportions).
/// Errors: kInvalidArgument for an empty or non-topological skeleton or bad options, kFailedPrecondition
/// when no valid closed genus-0 surface could be made (the message says which check failed).
StatusOr<SkinnedMesh> GenerateBody(const Skeleton& skel_in_metres, const BodyOptions& opt = {});

/// Radius at each joint and at each joint's end site that GenerateBody uses before the grid floor
/// (metres), indexed by joint. Useful to inspect or tweak, then pass back via the options.
struct BoneRadii {
  std::vector<double> joint;
  std::vector<double> end;
};
BoneRadii DefaultBoneRadii(const Skeleton& skel, const BodyOptions& opt = {});

/// Stature estimate used for default radii: longest leaf-to-leaf path along bones / 1.4.
double EstimateStature(const Skeleton& skel);

/// Skinning transform of every joint for a pose: G_b(pose) * G_b(rest)^-1. Feed to LinearBlendSkin
/// together with a SkinnedMesh from GenerateBody. \pre pose.size() == skel.size().
std::vector<Eigen::Isometry3d> SkinningTransforms(const Skeleton& skel, std::span<const LocalPose> pose);

/// What CheckClosedSurface measured.
struct SurfaceStats {
  std::uint32_t vertices = 0, edges = 0, triangles = 0;
  int components = 0;
  int euler = 0;             ///< V - E + F (2 for one sphere-like surface)
  double volume = 0;         ///< signed, m^3 (> 0 when triangles face outwards)
  double area = 0;           ///< total, m^2
  double min_area = 0;       ///< smallest triangle area, m^2
  double mean_area = 0;      ///< mean triangle area, m^2
  double min_angle_deg = 0;  ///< smallest triangle angle, degrees
};

/// Measures a triangle surface and checks that it is closed and manifold: every edge in exactly two
/// triangles with opposite directions (consistent orientation), each vertex's triangles one fan,
/// every vertex used. The genus / volume / area requirements are checked by
/// ValidateClosedGenus0Surface on the returned stats.
StatusOr<SurfaceStats> CheckClosedSurface(const Topology& topology, const RestPositions& positions);

/// CheckClosedSurface plus: one component, Euler characteristic 2, volume > 0, and no triangle with
/// area below min_area_ratio times the mean.
StatusOr<SurfaceStats> ValidateClosedGenus0Surface(const Topology& topology, const RestPositions& positions,
                                                   double min_area_ratio);

}  // namespace essgraph
