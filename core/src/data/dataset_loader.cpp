#include "essgraph/data/dataset_loader.h"

#include <nlohmann/json.hpp>

#include "data/dataset_loader_internal.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/util/file_util.h"
#include "util/json_read.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Reads an optional field of a JSON object with a type check that names the field.
template <class T>
Status Field(const json& obj, const char* key, T& out, const std::string& where) {
  if (!obj.contains(key)) return Status::Ok();
  try {
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>)
      out = json_read::JsonNumber<T>(obj.at(key));  // range-checked: 1e39 is no frame number
    else
      out = obj.at(key).get<T>();
  } catch (const std::exception&) {
    return InvalidArgumentError(where + ": field '" + key + "' has the wrong type (" + obj.at(key).dump() + ")");
  }
  return Status::Ok();
}

Status Normalise(Dataset& ds, const std::string& units, const std::string& up) {
  ESSGRAPH_ASSIGN_OR_RETURN(const double scale, UnitsToMetres(units));
  ESSGRAPH_ASSIGN_OR_RETURN(const Eigen::Matrix3d rot, UpAxisToYUp(up));
  ds.source_units = units;
  ds.source_up = up;
  if (scale != 1.0 || !rot.isIdentity()) NormaliseInPlace(ds, scale, rot);
  return Status::Ok();
}

StatusOr<Dataset> LoadFolder(const fs::path& folder, const LoadOptions& opt) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::vector<fs::path> files, ListFrameFiles(folder));
  FrameFolderOptions fo;
  fo.clip_name = folder.filename().empty() ? folder.parent_path().filename().string() : folder.filename().string();
  fo.fps = opt.fps;
  fo.labels = opt.labels;
  ConnectivityReference ref;
  ESSGRAPH_ASSIGN_OR_RETURN(Clip clip, LoadFrameFiles(files, fo, ref));
  Dataset ds;
  ds.name = opt.name.empty() ? fo.clip_name : opt.name;
  ds.source = folder.string();
  ds.topology = std::move(ref.topology);
  ds.clips.push_back(std::move(clip));
  ESSGRAPH_RETURN_IF_ERROR(Normalise(ds, opt.units.empty() ? "m" : opt.units, opt.up.empty() ? "y" : opt.up));
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(ds).WithContext(folder.string()));
  return ds;
}

}  // namespace

StatusOr<Dataset> LoadManifest(const fs::path& manifest, const LoadOptions& opt) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::string text, ReadFileText(manifest));
  const std::string where = manifest.string();
  std::string syntax_error;
  std::optional<json> parsed = ParseJsonText(text, &syntax_error);
  if (!parsed) return InvalidArgumentError(where + ": " + syntax_error);
  json& j = *parsed;
  if (!j.is_object()) return InvalidArgumentError(where + ": expected a JSON object");
  ManifestSpec spec;
  spec.path = manifest;
  spec.name = manifest.stem().string();
  ESSGRAPH_RETURN_IF_ERROR(Field(j, "name", spec.name, where));
  ESSGRAPH_RETURN_IF_ERROR(Field(j, "units", spec.units, where));
  ESSGRAPH_RETURN_IF_ERROR(Field(j, "up", spec.up, where));
  ESSGRAPH_RETURN_IF_ERROR(Field(j, "fps", spec.fps, where));
  if (!opt.units.empty()) spec.units = opt.units;
  if (!opt.up.empty()) spec.up = opt.up;
  if (!opt.name.empty()) spec.name = opt.name;
  if (j.contains("template")) {
    const json& t = j["template"];
    if (t.is_string() && t.get<std::string>() == "generated") {
      spec.makehuman.clear();
    } else if (t.is_object() && t.contains("makehuman") && t["makehuman"].is_string()) {
      spec.makehuman = manifest.parent_path() / t["makehuman"].get<std::string>();
    } else {
      return InvalidArgumentError(where + ": 'template' must be \"generated\" or {\"makehuman\": \"folder\"}");
    }
  }
  if (!opt.makehuman_template.empty()) spec.makehuman = opt.makehuman_template;
  if (!j.contains("clips") || !j["clips"].is_array() || j["clips"].empty())
    return InvalidArgumentError(where + ": 'clips' must be a non-empty array");
  for (std::size_t i = 0; i < j["clips"].size(); ++i) {
    const json& jc = j["clips"][i];
    const std::string cw = where + ": clips[" + std::to_string(i) + "]";
    if (!jc.is_object()) return InvalidArgumentError(cw + ": expected an object");
    ManifestClip c;
    c.fps = spec.fps;
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "name", c.name, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "fps", c.fps, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "labels", c.labels, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "cyclic", c.cyclic, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "first_frame", c.first_frame, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "last_frame", c.last_frame, cw));
    std::string frames, bvh;
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "frames", frames, cw));
    ESSGRAPH_RETURN_IF_ERROR(Field(jc, "bvh", bvh, cw));
    if (frames.empty() == bvh.empty()) return InvalidArgumentError(cw + ": give exactly one of 'frames' or 'bvh'");
    c.is_bvh = !bvh.empty();
    c.source = manifest.parent_path() / (c.is_bvh ? bvh : frames);
    if (c.name.empty()) c.name = c.source.stem().string();
    if (c.labels.empty()) c.labels = {c.name};
    if (!(c.fps > 0)) return InvalidArgumentError(cw + ": 'fps' must be positive");
    if (c.first_frame < 0) return InvalidArgumentError(cw + ": 'first_frame' must not be negative");
    if (c.last_frame < -1) return InvalidArgumentError(cw + ": 'last_frame' must not be negative");
    spec.clips.push_back(std::move(c));
  }
  const bool any_bvh =
      std::any_of(spec.clips.begin(), spec.clips.end(), [](const ManifestClip& c) { return c.is_bvh; });
  const bool any_mesh =
      std::any_of(spec.clips.begin(), spec.clips.end(), [](const ManifestClip& c) { return !c.is_bvh; });
  if (any_bvh && any_mesh)
    return InvalidArgumentError(where + ": mixes mesh-frame clips and BVH clips (one topology per dataset)");
  StatusOr<Dataset> ds = any_bvh ? LoadBvhManifest(spec) : LoadMeshManifest(spec);
  if (!ds.ok()) return ds.status();
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(*ds).WithContext(where));
  return ds;
}

StatusOr<Dataset> LoadMeshManifest(const ManifestSpec& spec) {
  Dataset ds;
  ds.name = spec.name;
  ds.source = spec.path.string();
  ConnectivityReference ref;
  for (const ManifestClip& mc : spec.clips) {
    auto files = ListFrameFiles(mc.source);
    if (!files.ok()) return files.status().WithContext(spec.path.string() + ": clip '" + mc.name + "'");
    std::vector<fs::path> selected = std::move(*files);
    if (mc.first_frame > 0 || mc.last_frame >= 0) {
      const long long last = mc.last_frame >= 0 ? mc.last_frame : static_cast<long long>(selected.size()) - 1;
      if (mc.first_frame < 0 || mc.first_frame > last || last >= static_cast<long long>(selected.size()))
        return InvalidArgumentError(spec.path.string() + ": clip '" + mc.name + "': frame range " +
                                    std::to_string(mc.first_frame) + ".." + std::to_string(last) + " outside 0.." +
                                    std::to_string(selected.size() - 1));
      selected = std::vector<fs::path>(selected.begin() + mc.first_frame, selected.begin() + last + 1);
    }
    FrameFolderOptions fo{mc.name, mc.fps, mc.labels, mc.cyclic};
    ESSGRAPH_ASSIGN_OR_RETURN(Clip clip, LoadFrameFiles(selected, fo, ref));
    ds.clips.push_back(std::move(clip));
  }
  ds.topology = ref.topology;
  ESSGRAPH_RETURN_IF_ERROR(Normalise(ds, spec.units.empty() ? "m" : spec.units, spec.up.empty() ? "y" : spec.up));
  return ds;
}

StatusOr<Dataset> LoadDataset(const std::string& spec, const LoadOptions& opt) {
  if (spec == "builtin") return LoadBuiltin(opt);
  const fs::path path(spec);
  std::error_code ec;
  if (fs::is_directory(path, ec)) return LoadFolder(path, opt);
  const std::string ext = Lower(path.extension().string());
  if (!fs::exists(path, ec) && path.filename().string().find_first_of("*?") == std::string::npos)
    return NotFoundError("no such dataset: '" + spec +
                         "' (expected builtin, a manifest .json, a .esd file, a .bvh file or a folder of frames)");
  if (ext == ".json") return LoadManifest(path, opt);
  if (ext == ".esd") return ReadDatasetFile(path);
  if (ext == ".bvh") {
    ManifestSpec m;
    m.path = path;
    m.name = opt.name.empty() ? path.stem().string() : opt.name;
    m.units = opt.units.empty() ? "auto" : opt.units;
    m.fps = opt.fps;
    m.makehuman = opt.makehuman_template;
    ManifestClip c;
    c.name = path.stem().string();
    c.source = path;
    c.is_bvh = true;
    c.fps = opt.fps;
    c.labels = opt.labels.empty() ? std::vector<std::string>{c.name} : opt.labels;
    m.clips.push_back(c);
    ESSGRAPH_ASSIGN_OR_RETURN(Dataset ds, LoadBvhManifest(m));
    ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(ds).WithContext(spec));
    return ds;
  }
  if (path.filename().string().find_first_of("*?") != std::string::npos) return LoadFolder(path, opt);
  return InvalidArgumentError("cannot tell what '" + spec + "' is (expected builtin, .json, .esd, .bvh or a folder)");
}

}  // namespace essgraph
