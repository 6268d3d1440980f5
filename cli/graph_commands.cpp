#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "commands.h"
#include "essgraph/base/progress.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/graph/verify_graph.h"
#include "essgraph/metric/distance_shards.h"
#include "essgraph/metric/pose_distance.h"
#include "essgraph/util/file_util.h"

namespace essgraph::cli {
namespace {

using nlohmann::json;

json StatsJson(const GraphStats& s) { return json::parse(GraphStatsJson(s)); }

json GraphJson(const BuiltGraph& g) {
  return {{"dataset", g.dataset_name},
          {"dataset_hash", HexU64(g.dataset_hash)},
          {"content_hash", HexU64(GraphContentHash(g))},
          {"nodes", g.graph.n},
          {"edges", g.graph.edges.size()},
          {"edge_fraction", g.stats.edge_fraction},
          {"params",
           {{"l_min", g.params.l_min},
            {"l_max", g.params.l_max},
            {"alpha", g.params.alpha_relative},
            {"alpha_absolute", g.params.alpha},
            {"distance_scale", g.params.distance_scale}}},
          {"method", ApspMethodName(g.graph.method_used)},
          {"timings_s",
           {{"distances", g.distance_seconds},
            {"transitions", g.transition_seconds},
            {"essential_graph", g.graph.build_seconds},
            {"baseline", g.baseline_seconds}}},
          {"essential", StatsJson(g.stats)},
          {"baseline", StatsJson(g.baseline)},
          {"baseline_comparison", {{"common_pairs", g.baseline_common_pairs}, {"cost_ratio", g.baseline_cost_ratio}}},
          {"clip_frames", g.clip_frames},
          {"unreachable_pairs", UnreachablePairs(g.graph.dist)},
          {"mean_path_cost", g.stats.mean_path_cost},
          {"max_path_cost", g.stats.max_path_cost},
          {"essential_mean_path_cost_same_pairs",
           g.baseline_essential_mean_cost < 0 ? json(nullptr) : json(g.baseline_essential_mean_cost)}};
}

json MismatchJson(const DistanceMismatch& m) {
  // +inf (unreachable) is written as null.
  auto value = [](double d) { return std::isinf(d) ? json(nullptr) : json(d); };
  return {{"u", m.u},
          {"v", m.v},
          {"reference", value(m.reference)},
          {"stored", value(m.stored)},
          {"essential", value(m.essential)}};
}

void PrintStatsRow(const char* name, const GraphStats& s) {
  std::printf("  %-14s %9llu %8.3f%% %8.1f %9.3f %9.3f %8.1f%% %5u %7u\n", name,
              static_cast<unsigned long long>(s.edges), 100 * s.edge_fraction, s.edges_per_node, s.mean_path_cost,
              s.max_path_cost, 100 * s.reachable_fraction, s.scc_count, s.largest_scc);
}

void PrintGraph(const BuiltGraph& g) {
  std::printf("graph of dataset %s (content %s): N = %u frames in %zu clips\n", g.dataset_name.c_str(),
              HexU64(g.dataset_hash).c_str(), g.graph.n, g.clip_frames.size());
  std::printf("  params: l_min %u, l_max %u, alpha %.4g x distance scale %.4g = %.4g\n", g.params.l_min, g.params.l_max,
              g.params.alpha_relative, g.params.distance_scale, g.params.alpha);
  std::printf("  built with %s in %.2f s (distances %.2f s, transitions %.2f s, baseline %.2f s)\n",
              ApspMethodName(g.graph.method_used), g.graph.build_seconds, g.distance_seconds, g.transition_seconds,
              g.baseline_seconds);
  std::printf("  %-14s %9s %9s %8s %9s %9s %9s %5s %7s\n", "graph", "edges", "of N^2", "per node", "mean cost",
              "max cost", "reachable", "SCCs", "largest");
  PrintStatsRow("essential", g.stats);
  PrintStatsRow("motion graph", g.baseline);
  std::printf("  on the %llu ordered pairs the motion graph connects, its paths cost %.3fx the essential graph's\n",
              static_cast<unsigned long long>(g.baseline_common_pairs), g.baseline_cost_ratio);
}

/// A picture of the graph: edge density over the N x N (source, target) grid with clip boundaries,
/// plus the comparison with the motion-graph baseline.
std::string GraphSvg(const BuiltGraph& g) {
  const std::uint32_t n = g.graph.n;
  const int cells = static_cast<int>(std::min<std::uint32_t>(n, 200));
  const double cell = 600.0 / cells;
  std::vector<std::uint32_t> count(std::size_t(cells) * cells, 0), orig(std::size_t(cells) * cells, 0);
  for (std::size_t k = 0; k < g.graph.edges.size(); ++k) {
    const auto& e = g.graph.edges[k];
    const std::size_t c = std::size_t(std::uint64_t(e.u) * cells / n) * cells + std::uint64_t(e.v) * cells / n;
    (g.details[k].kind == EdgeKind::kOriginal ? orig : count)[c]++;
  }
  const std::uint32_t mx = std::max<std::uint32_t>(1, *std::max_element(count.begin(), count.end()));
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"980\" height=\"700\" font-family=\"sans-serif\" "
       "font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"40\" y=\"24\" font-size=\"15\">essential graph of " << g.dataset_name << ": N = " << n << ", "
    << g.graph.edges.size() << " edges (" << 100 * g.stats.edge_fraction
    << "% of N^2), alpha = " << g.params.alpha_relative
    << "</text>\n<g transform=\"translate(40,50)\">\n<rect width=\"600\" height=\"600\" fill=\"#fafafa\" "
       "stroke=\"#999\"/>\n";
  for (int r = 0; r < cells; ++r)
    for (int c = 0; c < cells; ++c) {
      const std::size_t k = std::size_t(r) * cells + c;
      if (count[k]) {
        const double t = std::sqrt(double(count[k]) / mx);
        s << "<rect x=\"" << c * cell << "\" y=\"" << r * cell << "\" width=\"" << cell << "\" height=\"" << cell
          << "\" fill=\"rgb(" << int(255 - 225 * t) << "," << int(255 - 160 * t) << "," << int(255 - 60 * t)
          << ")\"/>\n";
      }
      if (orig[k])
        s << "<rect x=\"" << c * cell << "\" y=\"" << r * cell << "\" width=\"" << cell << "\" height=\"" << cell
          << "\" fill=\"#d62728\" opacity=\"0.6\"/>\n";
    }
  std::uint32_t first = 0;
  for (std::uint32_t f : g.clip_frames) {
    first += f;
    const double x = 600.0 * first / n;
    s << "<line x1=\"" << x << "\" y1=\"0\" x2=\"" << x << "\" y2=\"600\" stroke=\"#555\" stroke-width=\"0.6\"/>"
      << "<line x1=\"0\" y1=\"" << x << "\" x2=\"600\" y2=\"" << x << "\" stroke=\"#555\" stroke-width=\"0.6\"/>\n";
  }
  s << "<text x=\"300\" y=\"620\" text-anchor=\"middle\">target frame (clip boundaries: grey lines)</text>\n"
    << "<text x=\"-14\" y=\"300\" transform=\"rotate(-90 -14 300)\" text-anchor=\"middle\">source frame</text>\n</g>\n";
  // Comparison panel.
  s << "<g transform=\"translate(680,70)\">\n<text y=\"0\" font-size=\"14\">essential vs motion graph</text>\n";
  const struct {
    const char* name;
    double a, b;
  } rows[] = {{"edges / N", g.stats.edges_per_node, g.baseline.edges_per_node},
              {"mean path cost", g.stats.mean_path_cost, g.baseline.mean_path_cost},
              {"max path cost", g.stats.max_path_cost, g.baseline.max_path_cost},
              {"reachable %", 100 * g.stats.reachable_fraction, 100 * g.baseline.reachable_fraction}};
  int y = 30;
  for (const auto& r : rows) {
    const double m = std::max({r.a, r.b, 1e-12});
    s << "<text y=\"" << y << "\">" << r.name << "</text>\n"
      << "<rect y=\"" << y + 6 << "\" width=\"" << 200 * r.a / m << "\" height=\"12\" fill=\"#1f77b4\"/>"
      << "<text x=\"" << 205 * r.a / m + 4 << "\" y=\"" << y + 16 << "\">" << r.a << "</text>\n"
      << "<rect y=\"" << y + 22 << "\" width=\"" << 200 * r.b / m << "\" height=\"12\" fill=\"#ff7f0e\"/>"
      << "<text x=\"" << 205 * r.b / m + 4 << "\" y=\"" << y + 32 << "\">" << r.b << "</text>\n";
    y += 60;
  }
  s << "<rect y=\"" << y << "\" width=\"12\" height=\"12\" fill=\"#1f77b4\"/><text x=\"18\" y=\"" << y + 10
    << "\">essential graph</text>\n<rect y=\"" << y + 18
    << "\" width=\"12\" height=\"12\" fill=\"#ff7f0e\"/><text x=\"18\" y=\"" << y + 28
    << "\">motion graph (Kovar 2002)</text>\n<rect y=\"" << y + 36
    << "\" width=\"12\" height=\"12\" fill=\"#d62728\" opacity=\"0.6\"/><text x=\"18\" y=\"" << y + 46
    << "\">original edges (left), transitions (blue)</text>\n</g>\n</svg>\n";
  return s.str();
}

}  // namespace

Status LoadGraphWithDataset(const std::string& file, const std::string& dataset, const LoadOptions& load, Dataset& ds,
                            BuiltGraph& g) {
  ESSGRAPH_ASSIGN_OR_RETURN(g, ReadGraphFile(file));
  const std::string spec = dataset.empty() ? g.dataset_source : dataset;
  if (spec.empty()) return InvalidArgumentError(file + " does not say which dataset it was built from: pass --dataset");
  ESSGRAPH_ASSIGN_OR_RETURN(ds, LoadDataset(spec, load));
  return CheckGraphMatchesDataset(g, ds, g.params).WithContext(file);
}

std::string DatasetSourceSpec(const std::string& spec) {
  if (spec == "builtin") return spec;
  std::error_code ec;
  const auto abs = std::filesystem::absolute(spec, ec);
  return ec ? spec : abs.string();
}

/// The shards of `dir` assembled; while some are missing (NOT_FOUND), waits up to `wait_s` seconds, with
/// a line on stderr at every check.
static StatusOr<DistanceMatrix> AssembleShardsWaiting(const Dataset& ds, const std::string& dir, double wait_s) {
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    auto m = AssembleDistanceShards(ds, dir);
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (m.ok() || m.status().code() != StatusCode::kNotFound || waited >= wait_s) return m;
    std::fprintf(stderr, "waiting for shards (%.0f of %.0f s): %s\n", waited, wait_s, m.status().message().c_str());
    std::this_thread::sleep_for(std::chrono::seconds(5));
  }
}

void RegisterGraphCommands(CLI::App& app) {
  CLI::App* graph = app.add_subcommand("graph", "build and inspect essential graphs");
  graph->require_subcommand(1);
  {
    auto spec = std::make_shared<std::string>();
    auto load = std::make_shared<LoadOptions>();
    auto out = std::make_shared<std::string>();
    auto opt = std::make_shared<GraphBuildOptions>();
    auto method = std::make_shared<std::string>("auto");
    CLI::App* cmd = graph->add_subcommand("build", "compute the essential graph of a dataset and write it to a file");
    cmd->add_option("DATASET", *spec, "builtin, a manifest, a .esd file, a BVH file or a folder of frames")->required();
    AddLoadOptions(cmd, *load);
    cmd->add_option("--out", *out, "output graph file (.esg)")->required();
    cmd->add_option("--lmin", opt->params.l_min, "shortest blended segment in frames (default 4)")
        ->check(CLI::Range(1, 255));
    cmd->add_option("--lmax", opt->params.l_max, "longest blended segment in frames (default 12)")
        ->check(CLI::Range(1, 255));
    cmd->add_option("--alpha", opt->params.alpha_relative,
                    "cost per frame of duration, as a fraction of the median pose distance (default 0.005)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--method", *method, "all-pairs method: auto, hidden_paths or dense")
        ->check(CLI::IsMember({"auto", "hidden_paths", "dense"}));
    cmd->add_option("--threads", opt->threads, "worker threads (default: all cores)");
    auto reuse = std::make_shared<bool>(false);
    cmd->add_flag("--reuse", *reuse, "keep --out if it already holds this dataset's graph with these parameters");
    auto shards = std::make_shared<std::string>();
    auto wait_shards = std::make_shared<double>(0);
    cmd->add_option("--distances", *shards,
                    "take the pose distances from the shards in this folder (essgraph graph distances --shard)");
    cmd->add_option("--wait-shards", *wait_shards,
                    "with --distances: wait up to this many seconds for missing shards (default 0: fail at once)")
        ->check(CLI::NonNegativeNumber);
    cmd->callback([=] {
      if (opt->params.l_min > opt->params.l_max) return Fail(InvalidArgumentError("--lmin must not exceed --lmax"));
      opt->method = *method == "dense"          ? ApspMethod::kDense
                    : *method == "hidden_paths" ? ApspMethod::kHiddenPaths
                                                : ApspMethod::kAuto;
      auto ds = LoadDataset(*spec, *load);
      if (!ds.ok()) return Fail(ds.status());
      std::shared_ptr<DistanceMatrix> assembled;
      if (!shards->empty()) {
        auto m = AssembleShardsWaiting(*ds, *shards, *wait_shards);
        if (!m.ok()) return Fail(m.status());
        assembled = std::make_shared<DistanceMatrix>(std::move(*m));
      }
      LoadOrBuildOptions lo;
      lo.build = *opt;
      lo.build.distances = assembled.get();
      lo.reuse_file = *reuse;
      lo.dataset_source = DatasetSourceSpec(*spec);
      auto bar = std::make_shared<Progress>("distances");
      lo.build.progress = [bar](const std::string& stage, std::uint64_t done, std::uint64_t total, double el) {
        bar->set_label(stage);
        bar->update(done, total, el);
      };
      auto loaded = LoadOrBuildGraph(*ds, *out, lo);
      bar->finish();
      if (!loaded.ok()) return Fail(loaded.status());
      if (loaded->from_file) {
        std::printf("%s is up to date\n", out->c_str());
        return;
      }
      if (!loaded->write_status.ok()) return Fail(loaded->write_status);
      const BuiltGraph* g = &loaded->graph;
      PrintGraph(*g);
      if (assembled)
        std::printf("  pose distances from the shards in %s\n", shards->c_str());
      else
        std::printf("  pose distances by the %s kernel\n", PoseKernelName(ResolvePoseKernel(PoseKernel::kAuto)));
      std::printf("wrote %s\n", out->c_str());
    });
  }
  {
    auto spec = std::make_shared<std::string>();
    auto load = std::make_shared<LoadOptions>();
    auto out = std::make_shared<std::string>();
    auto shard = std::make_shared<std::string>();
    auto count = std::make_shared<std::uint32_t>(0);
    auto threads = std::make_shared<unsigned>(0);
    CLI::App* cmd = graph->add_subcommand(
        "distances",
        "compute one shard of a dataset's pose-distance matrix into a folder (then: graph build --distances)");
    cmd->add_option("DATASET", *spec, "builtin, a manifest, a .esd file, a BVH file or a folder of frames")->required();
    AddLoadOptions(cmd, *load);
    cmd->add_option("--out", *out, "folder of the shard files (created if missing)")->required();
    auto* shard_opt = cmd->add_option("--shard", *shard, "K/N: shard K (0 to N - 1) of N");
    auto* count_opt = cmd->add_option("--shards", *count,
                                      "N, with K from the environment's JOB_COMPLETION_INDEX "
                                      "(a Kubernetes Indexed Job)")
                          ->check(CLI::Range(1u, 100000u));
    shard_opt->excludes(count_opt);
    cmd->add_option("--threads", *threads, "worker threads (default: all cores)");
    cmd->callback([=] {
      std::uint32_t k = 0, n = *count;
      if (!shard->empty()) {
        unsigned a = 0, b = 0;
        char tail = 0;
        if (std::sscanf(shard->c_str(), "%u/%u%c", &a, &b, &tail) != 2 || b == 0 || a >= b)
          return Fail(InvalidArgumentError("--shard " + *shard + ": expected K/N with 0 <= K < N"));
        k = a;
        n = b;
      } else if (n > 0) {
        const char* env = std::getenv("JOB_COMPLETION_INDEX");
        unsigned a = 0;
        char tail = 0;
        if (env == nullptr || std::sscanf(env, "%u%c", &a, &tail) != 1 || a >= n)
          return Fail(InvalidArgumentError(
              "--shards " + std::to_string(n) + " takes the shard from JOB_COMPLETION_INDEX, which is " +
              (env ? "'" + std::string(env) + "', not 0 to " + std::to_string(n - 1) : std::string("not set"))));
        k = a;
      } else {
        return Fail(InvalidArgumentError("give --shard K/N, or --shards N with JOB_COMPLETION_INDEX set"));
      }
      auto ds = LoadDataset(*spec, *load);
      if (!ds.ok()) return Fail(ds.status());
      const ShardRange range = PlanShard(ds->num_frames(), k, n);
      std::fprintf(stderr, "shard %u of %u of dataset %s: rows %u-%u of %u frames, %llu pairs, %s kernel\n", k, n,
                   ds->name.c_str(), range.row_begin, range.row_end, ds->num_frames(),
                   static_cast<unsigned long long>(range.pairs), PoseKernelName(ResolvePoseKernel(PoseKernel::kAuto)));
      DistanceMatrixOptions dopt;
      dopt.threads = *threads;
      auto bar = std::make_shared<Progress>("distances");
      dopt.progress = [bar](std::uint64_t done, std::uint64_t total, double el) { bar->update(done, total, el); };
      auto result = ComputeDistanceShard(*ds, k, n, *out, dopt);
      bar->finish();
      if (!result.ok()) return Fail(result.status());
      if (result->kept)
        std::printf("%s is already there and valid: kept\n", result->path.c_str());
      else
        std::printf("wrote %s (%llu pairs in %.2f s)\n", result->path.c_str(),
                    static_cast<unsigned long long>(result->range.pairs), result->stats.total_seconds);
    });
  }
  {
    auto spec = std::make_shared<std::string>();
    auto load = std::make_shared<LoadOptions>();
    auto opt = std::make_shared<GraphBuildOptions>();
    auto alphas = std::make_shared<std::vector<double>>(std::vector<double>{0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2});
    auto as_json = std::make_shared<bool>(false);
    CLI::App* cmd = graph->add_subcommand(
        "sweep", "graph size and path costs across alpha (distances computed once): how to choose --alpha");
    cmd->add_option("DATASET", *spec, "builtin, a manifest, a .esd file, a BVH file or a folder of frames")->required();
    AddLoadOptions(cmd, *load);
    cmd->add_option("--lmin", opt->params.l_min, "shortest blended segment (default 4)")->check(CLI::Range(1, 255));
    cmd->add_option("--lmax", opt->params.l_max, "longest blended segment (default 12)")->check(CLI::Range(1, 255));
    cmd->add_option("--alphas", *alphas, "relative alphas to try")->delimiter(',');
    cmd->add_option("--threads", opt->threads, "worker threads (default: all cores)");
    cmd->add_flag("--json", *as_json, "print JSON");
    cmd->callback([=] {
      auto ds = LoadDataset(*spec, *load);
      if (!ds.ok()) return Fail(ds.status());
      auto bar = std::make_shared<Progress>("distances");
      opt->progress = [bar](const std::string& stage, std::uint64_t done, std::uint64_t total, double el) {
        bar->set_label(stage);
        bar->update(done, total, el);
      };
      const auto t0 = std::chrono::steady_clock::now();
      auto d = ComputeFullDistances(*ds, *opt);
      bar->finish();
      if (!d.ok()) return Fail(d.status());
      const double dist_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      json rows = json::array();
      if (!*as_json)
        std::printf("dataset %s: N = %u, distances in %.2f s\n  %8s %10s %9s %8s %10s %9s %9s %13s %8s\n",
                    ds->name.c_str(), ds->num_frames(), dist_s, "alpha", "edges", "of N^2", "per node", "mean cost",
                    "MG reach", "MG ratio", "method", "build s");
      opt->progress = nullptr;
      for (double a : *alphas) {
        opt->params.alpha_relative = a;
        auto g = BuildGraphFromDistances(*d, FrameLayout::Of(*ds), *opt);
        if (!g.ok()) return Fail(g.status());
        const double build_s = g->transition_seconds + g->graph.build_seconds;
        rows.push_back({{"alpha", a},
                        {"edges", g->stats.edges},
                        {"edge_fraction", g->stats.edge_fraction},
                        {"edges_per_node", g->stats.edges_per_node},
                        {"mean_path_cost_rel", g->stats.mean_path_cost / g->params.distance_scale},
                        {"baseline_mean_path_cost_rel", g->baseline.mean_path_cost / g->params.distance_scale},
                        {"reachable_fraction", g->stats.reachable_fraction},
                        {"baseline_reachable_fraction", g->baseline.reachable_fraction},
                        {"baseline_cost_ratio", g->baseline_cost_ratio},
                        {"method", ApspMethodName(g->graph.method_used)},
                        {"transition_seconds", g->transition_seconds},
                        {"essential_seconds", g->graph.build_seconds}});
        if (!*as_json)
          std::printf("  %8.4g %10llu %8.3f%% %8.1f %10.3f %8.1f%% %9.3f %13s %8.2f\n", a,
                      static_cast<unsigned long long>(g->stats.edges), 100 * g->stats.edge_fraction,
                      g->stats.edges_per_node, g->stats.mean_path_cost / g->params.distance_scale,
                      100 * g->baseline.reachable_fraction, g->baseline_cost_ratio,
                      ApspMethodName(g->graph.method_used), build_s);
      }
      if (*as_json)
        std::cout << json{{"dataset", ds->name},
                          {"nodes", ds->num_frames()},
                          {"distance_seconds", dist_s},
                          {"rows", rows}}
                         .dump(2)
                  << "\n";
      else
        std::printf(
            "  (mean cost: essential shortest paths in units of the median pose distance; MG reach: pairs the\n"
            "   motion graph connects; MG ratio: its path cost / the essential one on those pairs)\n");
    });
  }
  {
    auto file = std::make_shared<std::string>();
    auto as_json = std::make_shared<bool>(false);
    auto svg = std::make_shared<std::string>();
    CLI::App* cmd = graph->add_subcommand("info", "statistics of a graph file, against the motion-graph baseline");
    cmd->add_option("FILE", *file, "graph file (.esg)")->required();
    cmd->add_flag("--json", *as_json, "print JSON");
    cmd->add_option("--svg", *svg, "write a picture of the graph (edge density, comparison with the baseline)");
    cmd->callback([=] {
      auto g = ReadGraphFile(*file);
      if (!g.ok()) return Fail(g.status());
      if (*as_json)
        std::cout << GraphJson(*g).dump(2) << "\n";
      else
        PrintGraph(*g);
      if (!svg->empty()) {
        const Status st = AtomicWriteFile(*svg, GraphSvg(*g));
        if (!st.ok()) return Fail(st);
        if (!*as_json) std::printf("wrote %s\n", svg->c_str());
      }
    });
  }
  {
    auto file = std::make_shared<std::string>();
    auto dataset = std::make_shared<std::string>();
    auto load = std::make_shared<LoadOptions>();
    auto opt = std::make_shared<VerifyGraphOptions>();
    auto as_json = std::make_shared<bool>(false);
    CLI::App* cmd = graph->add_subcommand(
        "verify",
        "check a graph file independently: every all-pairs shortest distance of the complete digraph, recomputed "
        "from the dataset, must equal the stored one and the one over the essential edges; exit code 1 if not");
    cmd->add_option("FILE", *file, "graph file (.esg)")->required();
    cmd->add_option("--dataset", *dataset, "load this dataset instead of the one the graph file names");
    AddLoadOptions(cmd, *load);
    cmd->add_option("--threads", opt->threads, "worker threads (default: all cores)");
    cmd->add_flag("--json", *as_json, "print JSON");
    cmd->callback([=] {
      const auto t0 = std::chrono::steady_clock::now();
      Dataset ds;
      BuiltGraph g;
      if (Status st = LoadGraphWithDataset(*file, *dataset, *load, ds, g); !st.ok()) return Fail(st);
      auto bar = std::make_shared<Progress>("distances");
      opt->progress = [bar](const std::string& stage, std::uint64_t done, std::uint64_t total, double el) {
        bar->set_label(stage);
        bar->update(done, total, el);
      };
      auto r = VerifyBuiltGraph(g, ds, *opt);
      bar->finish();
      if (!r.ok()) return Fail(r.status());
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (*as_json) {
        json listed = json::array();
        for (const DistanceMismatch& m : r->listed) listed.push_back(MismatchJson(m));
        std::cout << json{{"file", *file},
                          {"dataset", ds.name},
                          {"nodes", g.graph.n},
                          {"edges", g.graph.edges.size()},
                          {"tolerance", opt->tolerance},
                          {"pairs", r->pairs},
                          {"mismatches", r->mismatches},
                          {"max_relative_error", r->max_relative_error},
                          {"unreachable_pairs", r->unreachable_pairs},
                          {"first_mismatches", listed},
                          {"seconds", seconds}}
                         .dump(2)
                  << "\n";
      } else {
        std::printf("graph %s of dataset %s: N = %u frames, %zu essential edges\n", file->c_str(), ds.name.c_str(),
                    g.graph.n, g.graph.edges.size());
        std::printf(
            "  %llu ordered pairs compared with the complete digraph (%llu unreachable): %llu mismatches, "
            "max relative error %.3g (tolerance %.0e), %.2f s\n",
            static_cast<unsigned long long>(r->pairs), static_cast<unsigned long long>(r->unreachable_pairs),
            static_cast<unsigned long long>(r->mismatches), r->max_relative_error, opt->tolerance, seconds);
        for (const DistanceMismatch& m : r->listed)
          std::printf("  %u -> %u: complete digraph %.9g, stored %.9g, over the essential edges %.9g\n", m.u, m.v,
                      m.reference, m.stored, m.essential);
      }
      if (r->mismatches > 0)
        return Fail(DataLossError(std::to_string(r->mismatches) + " of " + std::to_string(r->pairs) +
                                  " shortest distances do not match: " + *file + " is not a correct essential graph"));
    });
  }
}

}  // namespace essgraph::cli
