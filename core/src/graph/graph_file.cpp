#include "essgraph/graph/graph_file.h"

#include <cstring>
#include <nlohmann/json.hpp>

#include "essgraph/util/file_util.h"
#include "util/chunk_file.h"
#include "util/json_read.h"
#include "util/text_guard.h"

namespace essgraph {
namespace {

using json_read::JsonNumbers;
using json_read::ReadNumber;
using nlohmann::json;

constexpr std::array<char, 8> kMagic = {'E', 'S', 'G', 'G', 'R', 'A', 'P', 'H'};
constexpr std::uint32_t kMeta = FourCC("META");
constexpr std::uint32_t kEdge = FourCC("EDGE");
constexpr std::uint32_t kWarp = FourCC("WARP");
constexpr std::uint32_t kDist = FourCC("DIST");
constexpr std::uint32_t kNext = FourCC("NEXT");

struct EdgeRecord {
  std::uint32_t u, v;
  float cost;
  std::uint8_t kind, l_src, l_dst, pad;
  std::uint32_t warp_begin, warp_len;
};
static_assert(sizeof(EdgeRecord) == 24);

json StatsJson(const GraphStats& s) { return json::parse(GraphStatsJson(s)); }

GraphStats StatsFromJson(const json& j) {
  GraphStats s;
  ReadNumber(j.at("nodes"), s.nodes);
  ReadNumber(j.at("edges"), s.edges);
  ReadNumber(j.at("edge_fraction"), s.edge_fraction);
  ReadNumber(j.at("edges_per_node"), s.edges_per_node);
  ReadNumber(j.at("original_edges"), s.original_edges);
  ReadNumber(j.at("transition_edges"), s.transition_edges);
  ReadNumber(j.at("reachable_fraction"), s.reachable_fraction);
  ReadNumber(j.at("mean_path_cost"), s.mean_path_cost);
  ReadNumber(j.at("max_path_cost"), s.max_path_cost);
  ReadNumber(j.at("scc_count"), s.scc_count);
  ReadNumber(j.at("largest_scc"), s.largest_scc);
  ReadNumber(j.at("build_seconds"), s.build_seconds);
  return s;
}

}  // namespace

std::vector<std::uint8_t> EncodeGraph(const BuiltGraph& g) {
  json meta = {
      {"dataset", g.dataset_name},
      {"dataset_source", g.dataset_source},
      {"dataset_hash", HexU64(g.dataset_hash)},
      {"params",
       {{"l_min", g.params.l_min},
        {"l_max", g.params.l_max},
        {"alpha", g.params.alpha},
        {"alpha_relative", g.params.alpha_relative},
        {"distance_scale", g.params.distance_scale}}},
      {"clip_frames", g.clip_frames},
      {"nodes", g.graph.n},
      {"method", ApspMethodName(g.graph.method_used)},
      {"timings_s",
       {{"distances", g.distance_seconds},
        {"transitions", g.transition_seconds},
        {"essential_graph", g.graph.build_seconds},
        {"baseline", g.baseline_seconds}}},
      {"stats", StatsJson(g.stats)},
      {"baseline", StatsJson(g.baseline)},
      {"baseline_comparison", {{"common_pairs", g.baseline_common_pairs}, {"cost_ratio", g.baseline_cost_ratio}}}};
  if (g.baseline_common_pairs > 0) meta["baseline_comparison"]["essential_mean_cost"] = g.baseline_essential_mean_cost;
  ChunkWriter w;
  w.add(kMeta, meta.dump());
  std::vector<EdgeRecord> recs(g.graph.edges.size());
  for (std::size_t k = 0; k < recs.size(); ++k) {
    const GraphEdge& e = g.graph.edges[k];
    const EdgeDetail& d = g.details[k];
    recs[k] = {e.u, e.v, e.cost, static_cast<std::uint8_t>(d.kind), d.l_src, d.l_dst, 0, d.warp_begin, d.warp_len};
  }
  w.add_array(kEdge, recs);
  w.add_array(kWarp, g.warp);
  w.add_array(kDist, g.graph.dist.v);
  w.add_array(kNext, g.graph.next);
  return w.finish(kMagic, kGraphFileVersion);
}

StatusOr<BuiltGraph> DecodeGraph(std::span<const std::uint8_t> bytes, const std::string& name) {
  ESSGRAPH_ASSIGN_OR_RETURN(const ChunkReader r, ChunkReader::Open(bytes, kMagic, kGraphFileVersion, name));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto meta_c, r.get(kMeta));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto edge_c, r.get(kEdge));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto warp_c, r.get(kWarp));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto dist_c, r.get(kDist));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto next_c, r.get(kNext));
  const json meta = json::parse(meta_c.begin(), meta_c.end(), nullptr, false);
  if (meta.is_discarded() || !meta.is_object()) return DataLossError(name + ": META chunk is not valid JSON");
  BuiltGraph g;
  try {
    g.dataset_name = meta.at("dataset");
    g.dataset_source = meta.value("dataset_source", "");
    g.dataset_hash = std::stoull(meta.at("dataset_hash").get<std::string>(), nullptr, 16);
    const json& p = meta.at("params");
    ReadNumber(p.at("l_min"), g.params.l_min);
    ReadNumber(p.at("l_max"), g.params.l_max);
    ReadNumber(p.at("alpha"), g.params.alpha);
    ReadNumber(p.at("alpha_relative"), g.params.alpha_relative);
    ReadNumber(p.at("distance_scale"), g.params.distance_scale);
    g.clip_frames = JsonNumbers<std::uint32_t>(meta.at("clip_frames"));
    ReadNumber(meta.at("nodes"), g.graph.n);
    const std::string method = meta.at("method");
    g.graph.method_used = method == "dense" ? ApspMethod::kDense : ApspMethod::kHiddenPaths;
    const json& t = meta.at("timings_s");
    ReadNumber(t.at("distances"), g.distance_seconds);
    ReadNumber(t.at("transitions"), g.transition_seconds);
    ReadNumber(t.at("essential_graph"), g.graph.build_seconds);
    ReadNumber(t.at("baseline"), g.baseline_seconds);
    g.stats = StatsFromJson(meta.at("stats"));
    g.baseline = StatsFromJson(meta.at("baseline"));
    const json& bc = meta.at("baseline_comparison");
    ReadNumber(bc.at("common_pairs"), g.baseline_common_pairs);
    ReadNumber(bc.at("cost_ratio"), g.baseline_cost_ratio);
    g.baseline_essential_mean_cost = g.baseline_common_pairs > 0 ? -1.0 : 0.0;  // -1: not recorded
    if (bc.contains("essential_mean_cost")) ReadNumber(bc.at("essential_mean_cost"), g.baseline_essential_mean_cost);
  } catch (const std::exception& e) {
    return DataLossError(name + ": META chunk malformed: " + text_guard::Printable(e.what(), 200));
  }
  const std::uint32_t n = g.graph.n;
  const std::size_t nn = std::size_t(n) * n;
  if (edge_c.size() % sizeof(EdgeRecord) || warp_c.size() % 2 || dist_c.size() % 4 || nn != dist_c.size() / 4 ||
      next_c.size() != dist_c.size())
    return DataLossError(name + ": chunk sizes do not match " + std::to_string(n) + " nodes");
  const std::size_t ne = edge_c.size() / sizeof(EdgeRecord);
  g.graph.edges.resize(ne);
  g.details.resize(ne);
  g.warp.resize(warp_c.size() / 2);
  if (!warp_c.empty()) std::memcpy(g.warp.data(), warp_c.data(), warp_c.size());
  for (std::size_t k = 0; k < ne; ++k) {
    EdgeRecord rec;
    std::memcpy(&rec, edge_c.data() + k * sizeof rec, sizeof rec);
    if (rec.u >= n || rec.v >= n || rec.kind < 1 || rec.kind > 2 ||
        std::uint64_t(rec.warp_begin) + rec.warp_len > g.warp.size() ||
        (k > 0 && std::pair(rec.u, rec.v) <= std::pair(g.graph.edges[k - 1].u, g.graph.edges[k - 1].v)))
      return DataLossError(name + ": edge record " + std::to_string(k) + " is inconsistent");
    g.graph.edges[k] = {rec.u, rec.v, rec.cost};
    g.details[k] = {static_cast<EdgeKind>(rec.kind), rec.l_src, rec.l_dst, rec.warp_begin, rec.warp_len};
  }
  g.graph.dist.n = n;
  g.graph.dist.v.resize(nn);
  g.graph.next.resize(nn);
  if (nn) {
    std::memcpy(g.graph.dist.v.data(), dist_c.data(), nn * 4);
    std::memcpy(g.graph.next.data(), next_c.data(), nn * 4);
  }
  for (std::uint32_t h : g.graph.next)
    if (h != kNoNode && h >= n) return DataLossError(name + ": next-hop entry out of range");
  g.graph.IndexEdges();
  return g;
}

Status WriteGraphFile(const BuiltGraph& g, const std::filesystem::path& path) {
  return AtomicWriteFile(path, EncodeGraph(g));
}

StatusOr<BuiltGraph> ReadGraphFile(const std::filesystem::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> bytes, ReadFileBytes(path));
  return DecodeGraph(bytes, path.string());
}

}  // namespace essgraph
