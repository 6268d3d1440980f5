// Internal: the parsed manifest, handed to the loader of its kind of clips.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "essgraph/data/dataset.h"
#include "essgraph/data/dataset_loader.h"

namespace essgraph {

struct ManifestClip {
  std::string name;
  std::filesystem::path source;  ///< folder/glob of frames, or a BVH file
  bool is_bvh = false;
  double fps = 30.0;
  std::vector<std::string> labels;
  bool cyclic = false;
  long long first_frame = 0;
  long long last_frame = -1;  ///< inclusive; -1: to the end
};

struct ManifestSpec {
  std::filesystem::path path;
  std::string name;
  std::string units;  ///< empty: m (meshes) / auto (BVH)
  std::string up;
  double fps = 30.0;
  std::filesystem::path makehuman;  ///< empty: generated body
  std::vector<ManifestClip> clips;
};

StatusOr<Dataset> LoadMeshManifest(const ManifestSpec& spec);
StatusOr<Dataset> LoadBvhManifest(const ManifestSpec& spec);  // bvh_dataset.cpp
StatusOr<Dataset> LoadBuiltin(const LoadOptions& opt);        // bvh_dataset.cpp

}  // namespace essgraph
