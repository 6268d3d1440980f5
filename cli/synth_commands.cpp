#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>

#include "commands.h"
#include "essgraph/base/progress.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/synth/resolve_constraints.h"
#include "essgraph/synth/synthesis.h"
#include "essgraph/util/file_util.h"
#include "glb_writer.h"

namespace essgraph::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SynthArgs {
  std::string source;   ///< a graph file (.esg) or a dataset spec
  std::string dataset;  ///< override the dataset of a graph file
  LoadOptions load;
  std::string path_file, poses_file, out, format = "obj";
  std::string glb_compression = "draco";
  double budget_ms = 50;
  bool plant_feet = false;
  bool no_foot_align = false;
};

/// The dataset and its graph: from a graph file (loading the dataset it names, refusing a stale
/// graph), or from a dataset (building the graph with the default parameters, cached next to the
/// output as graph.esg).
Status LoadInputs(const SynthArgs& a, Dataset& ds, BuiltGraph& g) {
  const bool is_graph = fs::path(a.source).extension() == ".esg";
  if (is_graph) return LoadGraphWithDataset(a.source, a.dataset, a.load, ds, g);
  ESSGRAPH_ASSIGN_OR_RETURN(ds, LoadDataset(a.source, a.load));
  LoadOrBuildOptions opt;
  opt.dataset_source = DatasetSourceSpec(a.source);
  Progress bar("distances");
  opt.build.progress = [&bar](const std::string& stage, std::uint64_t done, std::uint64_t total, double el) {
    bar.set_label(stage);
    bar.update(done, total, el);
  };
  ESSGRAPH_ASSIGN_OR_RETURN(LoadedGraph loaded, LoadOrBuildGraph(ds, fs::path(a.out) / "graph.esg", opt));
  bar.finish();
  g = std::move(loaded.graph);
  return loaded.write_status;
}

/// Where the frames go: a file per frame (obj, ply: core's MeshWriter, no fsync each, one syncfs at the
/// end) or the whole clip in DIR/clip.glb (glb_writer.h: the same writer as essgraph-client's).
class FrameFiles {
 public:
  static StatusOr<FrameFiles> Create(const SynthArgs& a, const Topology& topo, double fps) {
    FrameFiles f;
    f.dir_ = a.out;
    if (a.format == "glb") {
      ESSGRAPH_ASSIGN_OR_RETURN(glb::Compression c, glb::ParseCompression(a.glb_compression));
      glb::GlbOptions opt;
      opt.compression = c;
      const std::span<const std::uint32_t> tris(topo.triangles.empty() ? nullptr : topo.triangles.front().data(),
                                                3 * topo.triangles.size());
      ESSGRAPH_ASSIGN_OR_RETURN(glb::ClipWriter w, glb::ClipWriter::Create(topo.num_vertices, tris, fps, opt));
      f.glb_.emplace(std::move(w));
    } else {
      ESSGRAPH_ASSIGN_OR_RETURN(MeshFormat fmt, ParseMeshFormat(a.format));
      f.mesh_.emplace(topo, fmt);
      f.ext_ = MeshFormatExtension(fmt);
    }
    return f;
  }

  Status Write(const StreamFrame& f) {
    if (glb_) return glb_->AddFrame(std::span<const float>(f.positions.data(), std::size_t(f.positions.size())));
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05u%s", f.index, ext_);
    return mesh_->Write(fs::path(dir_) / name, FrameView(f.positions.data(), f.positions.rows(), 3), Sync::kNo);
  }

  /// Frame files: one syncfs makes them durable before the report; glb: clip.glb, written atomically.
  Status Finish() {
    if (!glb_) return SyncFileSystem(dir_);
    if (glb_->frames() == 0) return Status::Ok();
    ESSGRAPH_ASSIGN_OR_RETURN(std::string bytes, glb_->Finish());
    return AtomicWriteFile(fs::path(dir_) / glb::kClipFileName, bytes);
  }

  /// The report's "glb" object (null for frame files or a clip without frames).
  json Report() const {
    if (!glb_ || glb_->figures().frames == 0) return nullptr;
    return glb::FiguresJson(glb_->figures(), glb_->options(), glb::kClipFileName);
  }

  std::string Written(const std::string& format) const {
    if (!glb_) return dir_ + "/frame_*." + format;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s/%s (%.2f MB, %s)", dir_.c_str(), glb::kClipFileName, glb_->figures().bytes / 1e6,
                  glb::CompressionName(glb_->options().compression));
    return buf;
  }

 private:
  std::string dir_;
  std::optional<MeshWriter> mesh_;
  const char* ext_ = "";
  std::optional<glb::ClipWriter> glb_;
};

json SegmentsJson(const Plan& plan) {
  json segs = json::array();
  for (const PlanSegment& s : plan.segments)
    segs.push_back({{"kind", s.kind == StepKind::kOriginal ? "original" : "transition"},
                    {"clip", s.clip},
                    {"label", s.label},
                    {"first_frame", s.first_frame},
                    {"last_frame", s.last_frame},
                    {"frames", s.frames},
                    {"start_index", s.start_index}});
  return segs;
}

}  // namespace

void RegisterSynthCommands(CLI::App& app) {
  auto a = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "synthesise motion along a path or through poses; write frames, report.json and a picture");
  cmd->add_option("GRAPH_OR_DATASET", a->source, "a graph file (.esg from `essgraph graph build`) or a dataset")
      ->required();
  cmd->add_option("--dataset", a->dataset, "with a graph file: load this dataset instead of the one it names");
  AddLoadOptions(cmd, a->load);
  auto* path_opt = cmd->add_option("--path", a->path_file, "path constraint JSON (see README)");
  auto* poses_opt = cmd->add_option("--poses", a->poses_file, "pose/time constraint JSON (see README)");
  path_opt->excludes(poses_opt);
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->add_option("--format", a->format,
                  "obj or ply (frame_*.obj / .ply, default obj) or glb (clip.glb: the whole clip in one glTF 2.0 "
                  "file, docs/client_guide.md)")
      ->check(CLI::IsMember({"obj", "ply", "glb"}));
  cmd->add_option("--glb-compression", a->glb_compression,
                  "with --format glb: draco (KHR_draco_mesh_compression, default) or none (plain float32 glTF)")
      ->check(CLI::IsMember({"draco", "none"}));
  cmd->add_flag("--plant-feet", a->plant_feet,
                "also pin the foot planted through each blend (no clear further gain, a factorisation per foot; see "
                "docs/synthesis.md)");
  cmd->add_flag("--no-foot-align", a->no_foot_align,
                "do not align transitions on the planted foot (to measure what it does; see docs/synthesis.md)");
  cmd->add_option("--budget-ms", a->budget_ms,
                  "search budget in milliseconds of the reference machine, as a work budget: the same plan on any "
                  "machine (default 50, as the service's)")
      ->check(CLI::PositiveNumber);
  cmd->callback([a] {
    if (a->path_file.empty() == a->poses_file.empty())
      return Fail(InvalidArgumentError("give exactly one of --path or --poses"));
    std::error_code ec;
    fs::create_directories(a->out, ec);
    Dataset ds;
    BuiltGraph g;
    if (Status st = LoadInputs(*a, ds, g); !st.ok()) return Fail(st);
    auto idx = BuildSynthesisIndex(ds, g, !a->no_foot_align);
    if (!idx.ok()) return Fail(idx.status());
    SearchOptions so = SearchOptionsForBudget(a->budget_ms);
    StatusOr<Plan> plan = InternalError("no plan");
    std::optional<PathConstraint> path;
    const std::string file = a->path_file.empty() ? a->poses_file : a->path_file;
    auto text = ReadFileText(file);
    if (!text.ok()) return Fail(text.status());
    if (!a->path_file.empty()) {
      auto p = ParsePathJson(*text);
      if (!p.ok()) return Fail(p.status().WithContext(file));
      path = *p;
      plan = PlanPath(ds, g, *idx, *path, so);
    } else {
      auto p = ParsePosesJson(*text);
      if (!p.ok()) return Fail(p.status().WithContext(file));
      if (Status st = ResolvePoses(*p, ds, fs::path(file).parent_path().string()); !st.ok()) return Fail(st);
      plan = PlanPoses(ds, g, *idx, *p, so);
    }
    if (!plan.ok()) return Fail(plan.status());
    const Dataset& cds = ds;
    auto ctx = InterpolationContext::Create(cds.topology, cds.clips[0].frame(0));
    if (!ctx.ok()) return Fail(ctx.status());
    StreamOptions sopt;
    sopt.plant_feet = a->plant_feet;
    auto stream = MotionStream::Create(ds, g, *idx, *ctx, *plan, sopt);
    std::vector<FramePositions> all;
    std::vector<bool> blended;
    if (!stream.ok()) return Fail(stream.status());
    const auto t0 = std::chrono::steady_clock::now();
    Progress bar("frames");
    // Frames are written without an fsync each (3x faster); one syncfs makes them durable before the
    // report, which is written last (durably), so a report always describes frames that are on disk.
    auto files = FrameFiles::Create(*a, ds.topology, idx->fps);
    if (!files.ok()) return Fail(files.status());
    while (!stream->done()) {
      auto f = stream->Next();
      if (!f.ok()) return Fail(f.status());
      if (Status st = files->Write(*f); !st.ok()) return Fail(st);
      bar.update(f->index + 1, stream->size());
      all.push_back(std::move(f->positions));
      blended.push_back(f->blended);
    }
    bar.finish();
    if (Status st = files->Finish(); !st.ok()) return Fail(st);
    const double synth_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const Plan& p = *plan;
    std::uint32_t contact_frames = 0;
    const double sliding = FootSlidingCm(all, &contact_frames);
    std::uint32_t blend_contact_frames = 0;
    const double blend_sliding = FootSlidingCm(all, &blend_contact_frames, &blended);
    json report = {{"dataset", ds.name},
                   {"constraint", a->path_file.empty() ? "poses" : "path"},
                   {"frames", p.frames},
                   {"fps", idx->fps},
                   {"duration_s", p.frames / idx->fps},
                   {"cost", p.cost},
                   {"cost_absolute", p.cost_absolute},
                   {"path_error_mean_m", p.path_error_mean_m},
                   {"path_error_max_m", p.path_error_max_m},
                   {"path_remaining_m", p.path_remaining_m},
                   {"label_mismatch_frames", p.label_mismatch_frames},
                   {"timing_error_frames", p.timing_error_frames},
                   {"timing_error_max_frames", p.timing_error_max_frames},
                   {"optimal", p.optimal},
                   {"cut", p.cut},
                   {"search_ms", p.search_ms},
                   {"expansions", p.expansions},
                   {"synthesis_ms", synth_ms},
                   {"plant_feet", sopt.plant_feet},
                   {"foot_aligned_junctions", !a->no_foot_align},
                   {"foot_sliding_cm_per_contact_frame", sliding},
                   {"contact_frames", contact_frames},
                   {"transition_foot_sliding_cm_per_contact_frame", blend_sliding},
                   {"transition_contact_frames", blend_contact_frames},
                   {"segments", SegmentsJson(p)}};
    if (json g = files->Report(); !g.is_null()) report["glb"] = std::move(g);
    if (Status st = AtomicWriteFile(fs::path(a->out) / "report.json", report.dump(2) + "\n"); !st.ok()) return Fail(st);
    if (Status st =
            AtomicWriteFile(fs::path(a->out) / "trajectory.svg", PlanSvg(ds, g, *idx, p, path ? &*path : nullptr));
        !st.ok())
      return Fail(st);
    std::printf(
        "synthesised %u frames (%.1f s) of %s: cost %.3f, path error mean %.3f m / max %.3f m, timing error max %.0f "
        "frames, %s, search %.0f ms, frames %.0f ms\n",
        p.frames, p.frames / idx->fps, ds.name.c_str(), p.cost, p.path_error_mean_m, p.path_error_max_m,
        p.timing_error_max_frames, p.optimal ? "optimal" : "best within budget", p.search_ms, synth_ms);
    if (p.path_remaining_m > 0)
      std::printf("the plan ends %.2f m short of the path's end (deviation measured over what it did)\n",
                  p.path_remaining_m);
    std::printf(
        "foot sliding %.2f cm per contact frame (%u contact frames); in transitions %.2f cm (%u frames); planted feet "
        "%s, junctions %s on them\n",
        sliding, contact_frames, blend_sliding, blend_contact_frames, sopt.plant_feet ? "pinned" : "not pinned",
        a->no_foot_align ? "not aligned" : "aligned");
    std::printf("wrote %s, report.json, trajectory.svg\n", files->Written(a->format).c_str());
  });
}

}  // namespace essgraph::cli
