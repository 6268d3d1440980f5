#include "essgraph/synth/resolve_constraints.h"

#include <filesystem>
#include <limits>
#include <set>

namespace essgraph {

Status ValidatePath(const PathConstraint& path, const Dataset& ds) {
  std::set<std::string> labels;
  for (const Clip& c : ds.clips) labels.insert(c.labels.begin(), c.labels.end());
  for (const BehaviourInterval& b : path.behaviours)
    if (!labels.count(b.label)) {
      std::string have;
      for (const auto& l : labels) have += (have.empty() ? "" : ", ") + l;
      return InvalidArgumentError("path: behaviour '" + b.label + "' is not in dataset '" + ds.name +
                                  "' (labels: " + have + ")");
    }
  return Status::Ok();
}

Status ResolvePoses(PoseConstraint& poses, const Dataset& ds, const std::string& base_dir) {
  const std::uint32_t n = ds.num_frames();
  std::vector<PoseFeatures> frame_features;
  for (std::size_t i = 0; i < poses.poses.size(); ++i) {
    PoseTarget& t = poses.poses[i];
    const std::string w = "poses: poses[" + std::to_string(i) + "]";
    if (t.frame >= 0) {
      if (t.frame >= n)
        return InvalidArgumentError(w + ".frame " + std::to_string(t.frame) + " is out of range (dataset has " +
                                    std::to_string(n) + " frames)");
      continue;
    }
    std::filesystem::path file = t.mesh;
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    ESSGRAPH_ASSIGN_OR_RETURN(MeshFile mesh, ReadMeshFile(file));
    StatusOr<std::uint32_t> nearest = NearestFrame(ds, mesh, frame_features);
    if (!nearest.ok()) return nearest.status().WithContext(w + ".mesh " + file.string());
    t.frame = *nearest;
  }
  return Status::Ok();
}

StatusOr<std::uint32_t> NearestFrame(const Dataset& ds, const MeshFile& mesh,
                                     std::vector<PoseFeatures>& frame_features) {
  if (mesh.positions.rows() != ds.num_vertices() ||
      !(TriangulateFaces(mesh.faces, static_cast<std::uint32_t>(mesh.positions.rows())) == ds.topology))
    return InvalidArgumentError("does not have the dataset's topology (" + std::to_string(ds.num_vertices()) +
                                " vertices, same faces)");
  const std::uint32_t n = ds.num_frames();
  if (frame_features.empty())
    for (std::uint32_t f = 0; f < n; ++f)
      frame_features.push_back(ComputePoseFeatures(ds.topology, ds.frame(FrameId(f))));
  const PoseFeatures q = ComputePoseFeatures(ds.topology, FrameView(mesh.positions.data(), mesh.positions.rows(), 3));
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t frame = 0;
  for (std::uint32_t f = 0; f < n; ++f) {
    const double d = PoseDistance(q, frame_features[f]);
    if (d < best) best = d, frame = f;
  }
  return frame;
}

}  // namespace essgraph
