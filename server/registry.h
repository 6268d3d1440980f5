// The datasets a server serves, each with its essential graph built in the background, cached on disk
// (graph files, reloaded on restart; stale or corrupt caches are rebuilt, never served) and the
// per-dataset state synthesis reuses (index, factored Poisson system).
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/interpolation.h"
#include "essgraph/synth/synthesis.h"

namespace essgraph::server {

/// Everything a Synthesize call needs, immutable once built (shared by concurrent streams).
struct ServingDataset {
  Dataset dataset;
  BuiltGraph graph;
  SynthesisIndex index;
  std::optional<InterpolationContext> interpolation;  ///< always set once ready
  std::uint64_t content_hash = 0;
  bool from_cache = false;
};

enum class GraphState { kBuilding, kReady, kFailed };

struct DatasetSnapshot {
  std::string name;
  std::string source;
  GraphState state = GraphState::kBuilding;
  double progress = 0;                          ///< 0..1 while building
  std::string message;                          ///< stage, or the error
  std::shared_ptr<const Dataset> dataset;       ///< loaded (always, once registered)
  std::shared_ptr<const ServingDataset> ready;  ///< when kReady
};

class DatasetRegistry {
 public:
  /// `build_threads`: threads of a graph build (0: every hardware thread).
  explicit DatasetRegistry(std::filesystem::path cache_dir, int build_threads = 0)
      : cache_dir_(std::move(cache_dir)), build_threads_(build_threads) {}
  ~DatasetRegistry();

  /// Loads a dataset now (errors are returned: the server does not start with a broken config).
  Status Add(const std::string& name, const std::string& spec);
  /// Reads {"datasets": [{"name": ..., "spec": ...}, ...]}.
  Status AddFromConfig(const std::filesystem::path& config);
  /// Starts one background thread that makes every graph ready (cache or build), in order.
  void StartBuilding();
  /// Stops the builder (cancels a build in progress) and joins it.
  void Stop();

  std::vector<DatasetSnapshot> List() const;
  /// NOT_FOUND if unknown; UNAVAILABLE (with progress) while building; FAILED_PRECONDITION if failed.
  StatusOr<std::shared_ptr<const ServingDataset>> Ready(const std::string& name) const;
  StatusOr<DatasetSnapshot> Get(const std::string& name) const;
  bool AllReady() const;

 private:
  struct Entry {
    DatasetSnapshot snap;
  };
  void BuildAll();
  Status MakeReady(std::size_t i);

  std::filesystem::path cache_dir_;
  int build_threads_ = 0;
  mutable std::mutex mutex_;
  std::vector<Entry> entries_;
  std::thread builder_;
  std::atomic<bool> cancel_{false};
};

}  // namespace essgraph::server
