// Loading a dataset from whatever the user has: a manifest, a folder of frames, a BVH file, a binary
// dataset file, or the built-in character.
//
// Manifest (JSON), paths relative to the manifest's folder:
//   {
//     "name": "horse",                    // optional, default: the manifest's file stem
//     "units": "m",                       // m | dm | cm | mm | in | ft (default m; BVH: "auto" guesses)
//     "up": "y",                          // x | y | z | -x | -y | -z (default y)
//     "fps": 30,                          // default frame rate of the clips (BVH: resampling target)
//     "template": "generated",            // BVH only: "generated" (default) or {"makehuman": "dir"}
//     "clips": [
//       {"name": "gallop", "frames": "horse-gallop", "labels": ["gallop"], "cyclic": true},
//       {"name": "poses", "frames": "horse-poses/*.obj", "fps": 10, "labels": ["pose"]},
//       {"name": "walk", "bvh": "walk.bvh", "labels": ["walk"], "first_frame": 0, "last_frame": 120}
//     ]
//   }
// A clip has either "frames" (a folder or a glob of OBJ/PLY/OFF files, natural order) or "bvh"; all clips
// of one dataset share one topology (mesh clips: identical connectivity; BVH clips: one template).
#pragma once

#include <filesystem>
#include <string>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

struct LoadOptions {
  double fps = 30.0;                         ///< frame rate of a plain folder; BVH resampling target
  std::string units;                         ///< override (empty: manifest's, else "m"; BVH: auto)
  std::string up;                            ///< override (empty: manifest's, else "y")
  std::filesystem::path makehuman_template;  ///< BVH: skin onto this MakeHuman folder, else the generated body
  std::string name;                          ///< override the dataset name
  std::vector<std::string> labels;           ///< labels of a single clip loaded from a folder or BVH file
};

/// `spec` is "builtin", a manifest (.json), a binary dataset file (.esd), a BVH file (.bvh) or a folder
/// of frame files (one clip). The result is validated (ValidateDataset) and in metres, Y up.
StatusOr<Dataset> LoadDataset(const std::string& spec, const LoadOptions& opt = {});

StatusOr<Dataset> LoadManifest(const std::filesystem::path& manifest, const LoadOptions& opt = {});

}  // namespace essgraph
