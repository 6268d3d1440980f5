#include "registry.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "essgraph/base/json_error.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/util/file_util.h"
#include "synth_session.h"

namespace essgraph::server {

namespace fs = std::filesystem;

DatasetRegistry::~DatasetRegistry() { Stop(); }

Status DatasetRegistry::Add(const std::string& name, const std::string& spec) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const Entry& e : entries_)
      if (e.snap.name == name) return InvalidArgumentError("dataset '" + name + "' is configured twice");
  }
  const auto t0 = std::chrono::steady_clock::now();
  LoadOptions opt;
  opt.name = name;
  auto ds = LoadDataset(spec, opt);
  if (!ds.ok()) return ds.status().WithContext("dataset '" + name + "'");
  spdlog::info("dataset {}: loaded {} ({} frames, {} vertices, {} clips) in {:.2f} s", name, spec, ds->num_frames(),
               ds->num_vertices(), ds->clips.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  Entry e;
  e.snap.name = name;
  e.snap.source = spec;
  e.snap.message = "waiting to build";
  e.snap.dataset = std::make_shared<const Dataset>(std::move(*ds));
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.push_back(std::move(e));
  return Status::Ok();
}

Status DatasetRegistry::AddFromConfig(const fs::path& config) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string text, ReadFileText(config));
  std::string syntax;
  const std::optional<nlohmann::json> parsed = ParseJsonText(text, &syntax);
  if (!parsed) return InvalidArgumentError(config.string() + ": " + syntax);
  const nlohmann::json& j = *parsed;
  if (!j.is_object() || !j.contains("datasets") || !j["datasets"].is_array())
    return InvalidArgumentError(config.string() + ": expected {\"datasets\": [{\"name\": ..., \"spec\": ...}]}");
  for (const auto& d : j["datasets"]) {
    if (!d.is_object() || !d.contains("name") || !d["name"].is_string() || !d.contains("spec") ||
        !d["spec"].is_string())
      return InvalidArgumentError(config.string() + ": every dataset needs string 'name' and 'spec'");
    std::string spec = d["spec"].get<std::string>();
    if (spec != "builtin" && fs::path(spec).is_relative()) spec = (config.parent_path() / spec).string();
    ESSGRAPH_RETURN_IF_ERROR(Add(d["name"].get<std::string>(), spec));
  }
  return Status::Ok();
}

void DatasetRegistry::StartBuilding() {
  if (builder_.joinable()) return;
  builder_ = std::thread([this] { BuildAll(); });
}

void DatasetRegistry::Stop() {
  cancel_ = true;
  if (builder_.joinable()) builder_.join();
}

void DatasetRegistry::BuildAll() {
  std::size_t n;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n = entries_.size();
  }
  for (std::size_t i = 0; i < n && !cancel_; ++i) {
    const Status st = MakeReady(i);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!st.ok()) {
      entries_[i].snap.state = GraphState::kFailed;
      entries_[i].snap.message = st.ToString();
      spdlog::error("dataset {}: graph failed: {}", entries_[i].snap.name, st.ToString());
    }
  }
}

Status DatasetRegistry::MakeReady(std::size_t i) {
  std::shared_ptr<const Dataset> ds;
  std::string name;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ds = entries_[i].snap.dataset;
    name = entries_[i].snap.name;
  }
  auto serving = std::make_shared<ServingDataset>();
  serving->dataset = *ds;
  serving->content_hash = DatasetContentHash(*ds);
  const fs::path cache = cache_dir_ / (name + "-" + HexU64(serving->content_hash) + ".esg");
  LoadOrBuildOptions opt;
  opt.dataset_hash = serving->content_hash;
  opt.dataset_source = entries_[i].snap.source;
  opt.build.cancel = &cancel_;
  opt.build.threads = build_threads_;
  auto last_log = std::chrono::steady_clock::now() - std::chrono::seconds(10);
  opt.build.progress = [&](const std::string& stage, std::uint64_t done, std::uint64_t total, double elapsed) {
    const double frac = total ? double(done) / double(total) : 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // Distances dominate the build: weight the stages so progress moves evenly.
      entries_[i].snap.progress = stage == "distances" ? 0.9 * frac : 0.9 + 0.1 * frac;
      entries_[i].snap.message = stage;
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_log > std::chrono::seconds(2) || done == total) {
      last_log = now;
      const double eta = done ? elapsed * double(total - done) / double(done) : 0;
      spdlog::info("dataset {}: {} {}/{} ({:.1f}%), {:.1f} s elapsed, ETA {:.1f} s", name, stage, done, total,
                   100 * frac, elapsed, eta);
    }
  };
  opt.before_build = [&](const Status& why) {
    if (why.code() == StatusCode::kDataLoss)
      spdlog::warn("dataset {}: cache {} refused ({}); rebuilding", name, cache.string(), why.ToString());
    else if (why.code() == StatusCode::kFailedPrecondition)
      spdlog::warn("dataset {}: cache {} is stale ({}); rebuilding", name, cache.string(), why.message());
    spdlog::info("dataset {}: building the essential graph ({} frames)", name, ds->num_frames());
  };
  ESSGRAPH_ASSIGN_OR_RETURN(LoadedGraph loaded, LoadOrBuildGraph(*ds, cache, opt));
  if (!loaded.write_status.ok())
    spdlog::warn("dataset {}: could not write cache {}: {}", name, cache.string(), loaded.write_status.ToString());
  serving->graph = std::move(loaded.graph);
  serving->from_cache = loaded.from_file;
  if (loaded.from_file)
    spdlog::info("dataset {}: graph loaded from cache {} ({} edges)", name, cache.string(),
                 serving->graph.graph.edges.size());
  else
    spdlog::info("dataset {}: graph built: {} edges ({:.2f}% of N^2), cached at {}", name,
                 serving->graph.graph.edges.size(), 100 * serving->graph.stats.edge_fraction, cache.string());
  ESSGRAPH_ASSIGN_OR_RETURN(serving->index, BuildSynthesisIndex(serving->dataset, serving->graph));
  const Dataset& cds = serving->dataset;
  ESSGRAPH_ASSIGN_OR_RETURN(InterpolationContext ctx,
                            InterpolationContext::Create(cds.topology, cds.clips[0].frame(0)));
  serving->interpolation.emplace(std::move(ctx));
  // What the temporal grid needs of the dataset (a pass over every frame) is computed now, not by the
  // first requests: in a burst on a fresh server every plan thread would compute it at once.
  DatasetGrid(*serving);
  std::lock_guard<std::mutex> lock(mutex_);
  entries_[i].snap.ready = std::move(serving);
  entries_[i].snap.state = GraphState::kReady;
  entries_[i].snap.progress = 1;
  entries_[i].snap.message = "ready";
  return Status::Ok();
}

std::vector<DatasetSnapshot> DatasetRegistry::List() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<DatasetSnapshot> out;
  for (const Entry& e : entries_) out.push_back(e.snap);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

StatusOr<DatasetSnapshot> DatasetRegistry::Get(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Entry& e : entries_)
    if (e.snap.name == name) return e.snap;
  std::string names;
  for (const Entry& e : entries_) names += (names.empty() ? "" : ", ") + e.snap.name;
  return NotFoundError("no dataset '" + name + "' (datasets: " + names + ")");
}

StatusOr<std::shared_ptr<const ServingDataset>> DatasetRegistry::Ready(const std::string& name) const {
  ESSGRAPH_ASSIGN_OR_RETURN(const DatasetSnapshot s, Get(name));
  if (s.state == GraphState::kReady) return s.ready;
  if (s.state == GraphState::kFailed)
    return FailedPreconditionError("dataset '" + name + "': graph failed: " + s.message);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.0f%%", 100 * s.progress);
  return UnavailableError("dataset '" + name + "': graph not ready (" + s.message + ", " + buf + ")");
}

bool DatasetRegistry::AllReady() const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Entry& e : entries_)
    if (e.snap.state != GraphState::kReady) return false;
  return true;
}

}  // namespace essgraph::server
