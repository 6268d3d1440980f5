#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/util/file_util.h"
#include "render.h"

namespace essgraph::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

int g_exit_code = 0;

struct DatasetArgs {
  std::string spec;
  LoadOptions load;
};

StatusOr<Dataset> Load(const DatasetArgs& a) { return LoadDataset(a.spec, a.load); }

json InfoJson(const Dataset& ds) {
  const TopologyReport topo = AnalyseTopology(ds.topology);
  const auto [lo, hi] = BoundingBox(ds);
  json clips = json::array();
  double duration = 0;
  for (const Clip& c : ds.clips) {
    double path = 0;
    Eigen::Vector3d prev = FrameCentroid(c.frame(0));
    for (std::uint32_t f = 1; f < c.num_frames; ++f) {
      const Eigen::Vector3d p = FrameCentroid(c.frame(f));
      path += Eigen::Vector2d(p.x() - prev.x(), p.z() - prev.z()).norm();
      prev = p;
    }
    duration += c.duration_s();
    clips.push_back({{"name", c.name},
                     {"frames", c.num_frames},
                     {"fps", c.fps},
                     {"labels", c.labels},
                     {"cyclic", c.cyclic},
                     {"duration_s", c.duration_s()},
                     {"root_path_m", path}});
  }
  return {{"name", ds.name},
          {"source", ds.source},
          {"source_units", ds.source_units},
          {"source_up", ds.source_up},
          {"vertices", ds.num_vertices()},
          {"triangles", ds.topology.num_triangles()},
          {"frames", ds.num_frames()},
          {"duration_s", duration},
          {"bbox", {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}}},
          {"topology",
           {{"edges", topo.edges},
            {"boundary_edges", topo.boundary_edges},
            {"non_manifold_edges", topo.non_manifold_edges},
            {"inconsistent_orientation_edges", topo.inconsistent_edges},
            {"unreferenced_vertices", topo.unreferenced_vertices},
            {"components", topo.components},
            {"euler_characteristic", topo.euler_characteristic},
            {"watertight", topo.watertight()}}},
          {"content_hash", HexU64(DatasetContentHash(ds))},
          {"clips", clips}};
}

void PrintInfo(const json& j) {
  std::printf("dataset %s (%s)\n", j["name"].get<std::string>().c_str(), j["source"].get<std::string>().c_str());
  std::printf("  %u vertices, %u triangles, %u frames, %.2f s\n", j["vertices"].get<unsigned>(),
              j["triangles"].get<unsigned>(), j["frames"].get<unsigned>(), j["duration_s"].get<double>());
  const auto& b = j["bbox"];
  std::printf("  bounding box (m): [%.3f %.3f %.3f] .. [%.3f %.3f %.3f]  (source units %s, up %s)\n",
              b["min"][0].get<double>(), b["min"][1].get<double>(), b["min"][2].get<double>(),
              b["max"][0].get<double>(), b["max"][1].get<double>(), b["max"][2].get<double>(),
              j["source_units"].get<std::string>().c_str(), j["source_up"].get<std::string>().c_str());
  const auto& t = j["topology"];
  std::printf("  topology: %s, %u edges, %u boundary, %u non-manifold, %u components, Euler characteristic %d\n",
              t["watertight"].get<bool>() ? "watertight" : "open", t["edges"].get<unsigned>(),
              t["boundary_edges"].get<unsigned>(), t["non_manifold_edges"].get<unsigned>(),
              t["components"].get<unsigned>(), t["euler_characteristic"].get<int>());
  std::printf("  %-24s %7s %7s %8s %9s  %s\n", "clip", "frames", "fps", "seconds", "path (m)", "labels");
  for (const auto& c : j["clips"]) {
    std::string labels;
    for (const auto& l : c["labels"]) labels += (labels.empty() ? "" : ",") + l.get<std::string>();
    std::printf("  %-24s %7u %7.2f %8.2f %9.2f  %s%s\n", c["name"].get<std::string>().c_str(),
                c["frames"].get<unsigned>(), c["fps"].get<double>(), c["duration_s"].get<double>(),
                c["root_path_m"].get<double>(), labels.c_str(), c["cyclic"].get<bool>() ? " (cyclic)" : "");
  }
}

/// A one-line progress bar on stderr, only when stderr is a terminal.
class Progress {
 public:
  Progress(std::string what, std::size_t total) : what_(std::move(what)), total_(total), tty_(isatty(2)) {}
  void update(std::size_t done) {
    if (!tty_ || total_ == 0) return;
    const int width = 30, filled = static_cast<int>(width * done / total_);
    std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", what_.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), done, total_);
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  std::string what_;
  std::size_t total_;
  bool tty_;
};

void AddDatasetArg(CLI::App* cmd, DatasetArgs& a) {
  cmd->add_option("DATASET", a.spec,
                  "builtin, a manifest (.json), a dataset file (.esd), a BVH file (.bvh) or a folder of frame files")
      ->required();
  AddLoadOptions(cmd, a.load);
}

}  // namespace

void Fail(const Status& status) {
  std::fprintf(stderr, "essgraph: error: %s\n", status.ToString().c_str());
  g_exit_code = 1;
}
int ExitCode() { return g_exit_code; }

void AddLoadOptions(CLI::App* cmd, LoadOptions& opt) {
  cmd->add_option("--fps", opt.fps, "frame rate of a plain folder of frames; resampling target of BVH (default 30)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--units", opt.units, "units of the source: m, dm, cm, mm, in, ft (BVH default: auto)");
  cmd->add_option("--up", opt.up, "up axis of the source: x, y, z, -x, -y, -z (default y)");
  cmd->add_option("--template", opt.makehuman_template,
                  "BVH: skin onto this MakeHuman template folder (default: the generated body)");
  cmd->add_option("--name", opt.name, "dataset name (default from the source)");
  cmd->add_option("--label", opt.labels, "behaviour label(s) of a single folder or BVH clip");
}

void RegisterDatasetCommands(CLI::App& app) {
  CLI::App* dataset = app.add_subcommand("dataset", "inspect, convert and export 4D datasets");
  dataset->require_subcommand(1);

  // info
  {
    auto args = std::make_shared<DatasetArgs>();
    auto as_json = std::make_shared<bool>(false);
    auto svg = std::make_shared<std::string>();
    CLI::App* cmd = dataset->add_subcommand("info", "clips, frames, fps, labels, sizes, bounding box, topology check");
    AddDatasetArg(cmd, *args);
    cmd->add_flag("--json", *as_json, "print JSON (stable keys, see docs/cli.md)");
    cmd->add_option("--svg", *svg, "also write the root trajectories of all clips, seen from above, to this SVG");
    cmd->callback([args, as_json, svg] {
      auto ds = Load(*args);
      if (!ds.ok()) return Fail(ds.status());
      const json j = InfoJson(*ds);
      if (*as_json)
        std::cout << j.dump(2) << "\n";
      else
        PrintInfo(j);
      if (!svg->empty()) {
        const Status st = AtomicWriteFile(*svg, TrajectoriesSvg(*ds));
        if (!st.ok()) return Fail(st);
        if (!*as_json) std::printf("wrote %s\n", svg->c_str());
      }
    });
  }

  // export
  {
    auto args = std::make_shared<DatasetArgs>();
    auto clip = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto format = std::make_shared<std::string>("obj");
    auto first = std::make_shared<long long>(0);
    auto last = std::make_shared<long long>(-1);
    CLI::App* cmd = dataset->add_subcommand("export", "write a clip (or a frame range of it) as OBJ or PLY files");
    AddDatasetArg(cmd, *args);
    cmd->add_option("--clip", *clip, "clip name")->required();
    cmd->add_option("--out", *out, "output folder")->required();
    cmd->add_option("--format", *format, "obj or ply (binary, exact)")->check(CLI::IsMember({"obj", "ply"}));
    cmd->add_option("--first", *first, "first frame (default 0)");
    cmd->add_option("--last", *last, "last frame, inclusive (default: the clip's last)");
    cmd->callback([=] {
      auto ds = Load(*args);
      if (!ds.ok()) return Fail(ds.status());
      const Clip* c = ds->find_clip(*clip);
      if (!c) {
        std::string names;
        for (const Clip& k : ds->clips) names += (names.empty() ? "" : ", ") + k.name;
        return Fail(NotFoundError("no clip '" + *clip + "' in dataset '" + ds->name + "' (clips: " + names + ")"));
      }
      const long long lastf = *last < 0 ? static_cast<long long>(c->num_frames) - 1 : *last;
      if (*first < 0 || *first > lastf || lastf >= c->num_frames)
        return Fail(OutOfRangeError("frame range " + std::to_string(*first) + ".." + std::to_string(lastf) +
                                    " outside the clip's 0.." + std::to_string(c->num_frames - 1)));
      auto fmt = ParseMeshFormat(*format);
      if (!fmt.ok()) return Fail(fmt.status());
      std::error_code ec;
      fs::create_directories(*out, ec);
      Progress progress("export " + c->name, static_cast<std::size_t>(lastf - *first + 1));
      const MeshWriter writer(ds->topology, *fmt);
      for (long long f = *first; f <= lastf; ++f) {
        char name[64];
        std::snprintf(name, sizeof name, "%s_%05lld%s", c->name.c_str(), f, MeshFormatExtension(*fmt));
        const Status st = writer.Write(fs::path(*out) / name, c->frame(static_cast<std::uint32_t>(f)), Sync::kNo);
        if (!st.ok()) return Fail(st);
        progress.update(static_cast<std::size_t>(f - *first + 1));
      }
      if (Status st = SyncFileSystem(*out); !st.ok()) return Fail(st);
      std::printf("wrote %lld frames of clip '%s' to %s\n", lastf - *first + 1, c->name.c_str(), out->c_str());
    });
  }

  // render
  {
    auto args = std::make_shared<DatasetArgs>();
    auto clip = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto opt = std::make_shared<FilmstripOptions>();
    CLI::App* cmd = dataset->add_subcommand("render", "render frames of a clip side by side to a PNG");
    AddDatasetArg(cmd, *args);
    cmd->add_option("--clip", *clip, "clip name (default: the first clip)");
    cmd->add_option("--out", *out, "output PNG")->required();
    cmd->add_option("--frames", opt->frames, "number of frames, sampled evenly (default 6)")->check(CLI::Range(1, 64));
    cmd->add_option("--azimuth", opt->azimuth_deg, "camera azimuth in degrees about +Y from the front (default 30)");
    cmd->callback([=] {
      auto ds = Load(*args);
      if (!ds.ok()) return Fail(ds.status());
      const Clip* c = clip->empty() ? &ds->clips[0] : ds->find_clip(*clip);
      if (!c) return Fail(NotFoundError("no clip '" + *clip + "' in dataset '" + ds->name + "'"));
      const Status st = WritePng(*out, RenderFilmstrip(ds->topology, *c, *opt));
      if (!st.ok()) return Fail(st);
      std::printf("wrote %s (%d frames of clip '%s')\n", out->c_str(), std::min<int>(opt->frames, c->num_frames),
                  c->name.c_str());
    });
  }

  // pack
  {
    auto args = std::make_shared<DatasetArgs>();
    auto out = std::make_shared<std::string>();
    CLI::App* cmd = dataset->add_subcommand("pack", "write the compact binary form (.esd) that loads without parsing");
    AddDatasetArg(cmd, *args);
    cmd->add_option("--out", *out, "output .esd file")->required();
    cmd->callback([=] {
      auto ds = Load(*args);
      if (!ds.ok()) return Fail(ds.status());
      const Status st = WriteDatasetFile(*ds, *out);
      if (!st.ok()) return Fail(st);
      std::printf("wrote %s (%s, %u frames, content hash %s)\n", out->c_str(), ds->name.c_str(), ds->num_frames(),
                  HexU64(DatasetContentHash(*ds)).c_str());
    });
  }
}

}  // namespace essgraph::cli
