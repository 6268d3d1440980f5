// The 4D data model: one character = one fixed triangle topology + clips of per-frame vertex positions.
// Everything stored here is in metres with Y up (loaders convert); positions are float32, frame-major.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/util/ids.h"

namespace essgraph {

using Triangle = std::array<std::uint32_t, 3>;

/// Connectivity only, shared by every frame of a dataset.
struct Topology {
  std::uint32_t num_vertices = 0;
  std::vector<Triangle> triangles;  ///< counter-clockwise seen from outside

  std::uint32_t num_triangles() const { return static_cast<std::uint32_t>(triangles.size()); }
  bool operator==(const Topology&) const = default;
};

/// Positions of one frame, #V by 3, row-major float (a view into a clip's storage).
using FrameView = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>>;
using MutableFrameView = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>>;
/// Owned positions of one frame, #V by 3.
using FramePositions = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// A sequence of frames of one behaviour (or several) at a fixed frame rate.
struct Clip {
  std::string name;
  double fps = 30.0;
  std::vector<std::string> labels;  ///< behaviour labels: walk, run, jump, turn_left, idle, ...
  bool cyclic = false;              ///< last frame continues into the first
  std::uint32_t num_vertices = 0;
  std::uint32_t num_frames = 0;
  std::vector<float> positions;  ///< num_frames * num_vertices * 3, frame-major, metres

  FrameView frame(std::uint32_t f) const {
    return FrameView(positions.data() + std::size_t(f) * num_vertices * 3, num_vertices, 3);
  }
  MutableFrameView frame(std::uint32_t f) {
    return MutableFrameView(positions.data() + std::size_t(f) * num_vertices * 3, num_vertices, 3);
  }
  /// Appends one frame (#V by 3). \pre rows == num_vertices (set num_vertices first).
  void append_frame(const FramePositions& p);
  double duration_s() const { return fps > 0 ? num_frames / fps : 0.0; }
  bool has_label(const std::string& label) const;
};

/// One character. Frames are numbered across clips in clip order (FrameId).
struct Dataset {
  std::string name;
  Topology topology;
  std::vector<Clip> clips;
  /// Where the data came from and how it was normalised (informational; data is already metres, Y up).
  std::string source;
  std::string source_units = "m";
  std::string source_up = "y";

  std::uint32_t num_frames() const;
  std::vector<std::uint32_t> clip_frame_counts() const;  ///< num_frames of each clip, in clip order
  std::uint32_t num_vertices() const { return topology.num_vertices; }
  FrameId first_frame(ClipId c) const;
  ClipFrame locate(FrameId f) const;  ///< \pre f < num_frames()
  FrameView frame(FrameId f) const;
  FrameView frame(ClipFrame f) const { return clips[f.clip.value].frame(f.frame); }
  const Clip* find_clip(const std::string& name) const;
};

/// Checks that every clip matches the topology (vertex count, storage size), every coordinate is
/// finite, every triangle index is in range, no triangle repeats a vertex, and the first frame has no
/// degenerate (near-zero area) triangle. Returns the first problem found, naming clip/frame/triangle.
Status ValidateDataset(const Dataset& ds);

/// Per-frame root position: the mean of the vertex positions (metres). Used for trajectories.
Eigen::Vector3d FrameCentroid(const FrameView& f);
/// Axis-aligned bounds over all frames of all clips: {min, max}.
std::array<Eigen::Vector3d, 2> BoundingBox(const Dataset& ds);

/// Units and axes. Scale factor to metres for "m", "cm", "mm", "dm", "in", "ft"; error otherwise.
StatusOr<double> UnitsToMetres(const std::string& units);
/// Rotation taking the given up axis ("y", "z", "-z", "x", ...) to +Y (a proper rotation, det +1).
StatusOr<Eigen::Matrix3d> UpAxisToYUp(const std::string& up);
/// Applies scale then rotation to every position of every clip, in place.
void NormaliseInPlace(Dataset& ds, double scale, const Eigen::Matrix3d& rotation);

}  // namespace essgraph

namespace essgraph {

/// Connectivity facts a user checks first: is the surface closed and manifold, and of which genus.
struct TopologyReport {
  std::uint32_t vertices = 0, triangles = 0, edges = 0;
  std::uint32_t boundary_edges = 0;      ///< used by exactly one triangle
  std::uint32_t non_manifold_edges = 0;  ///< used by three or more triangles
  std::uint32_t inconsistent_edges = 0;  ///< used twice in the same direction (orientation flips)
  std::uint32_t unreferenced_vertices = 0;
  std::uint32_t components = 0;  ///< connected components of the triangle graph
  int euler_characteristic = 0;  ///< V - E + F over referenced vertices
  bool watertight() const { return boundary_edges == 0 && non_manifold_edges == 0; }
};
TopologyReport AnalyseTopology(const Topology& topo);

/// Hash of what the method depends on: topology, every position, and each clip's frame count, rate
/// and cyclic flag (not names or labels). Part of every cache key derived from a dataset.
std::uint64_t DatasetContentHash(const Dataset& ds);

}  // namespace essgraph
