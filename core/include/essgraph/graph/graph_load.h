// The one way to get a dataset's graph from a file that may hold it: load the file if it holds this
// dataset's graph with these parameters, otherwise build the graph (and keep it in the file).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/graph/graph_build.h"

namespace essgraph {

/// FAILED_PRECONDITION with the reason if `g` was not built from `ds` with `params` (l_min, l_max,
/// alpha_relative): CheckGraphMatches on the dataset's content hash and frame layout.
Status CheckGraphMatchesDataset(const BuiltGraph& g, const Dataset& ds, const GraphParams& params);

struct LoadOrBuildOptions {
  /// What to build with (params, threads, progress, cancel); the file must match build.params.
  GraphBuildOptions build{};
  /// false: a missing, damaged or stale file is FAILED_PRECONDITION instead of a build.
  bool build_if_needed = true;
  /// false: build (and write) whatever the file holds.
  bool reuse_file = true;
  /// DatasetContentHash(ds) when the caller has it already (the server names its cache file by it), so
  /// that a large dataset is not hashed twice at start-up; computed when absent.
  std::optional<std::uint64_t> dataset_hash{};
  /// Write a built graph to the file (atomically; the folder is created).
  bool write = true;
  /// Recorded as BuiltGraph::dataset_source in a graph that is built ("builtin", an absolute manifest path).
  std::string dataset_source{};
  /// Called once before a build starts, with why the file was not used (NOT_FOUND when it does not
  /// exist, DATA_LOSS when damaged, FAILED_PRECONDITION when stale; OK when reuse_file is false); for
  /// logs and progress.
  std::function<void(const Status& why)> before_build{};
};

struct LoadedGraph {
  BuiltGraph graph;
  bool from_file = false;  ///< true: read from the file, not built
  /// Why the file was not used (OK when it was used or did not exist): DATA_LOSS for a damaged file,
  /// FAILED_PRECONDITION for a stale one.
  Status file_refused;
  /// The result of writing a built graph (OK when nothing was written); a failed write is not an error.
  Status write_status;
};

/// \pre ds is valid (ValidateDataset). Errors: those of BuildGraph (CANCELLED, ...), or
/// FAILED_PRECONDITION naming the file when build_if_needed is false and the file cannot be used.
StatusOr<LoadedGraph> LoadOrBuildGraph(const Dataset& ds, const std::filesystem::path& file,
                                       const LoadOrBuildOptions& opt);

}  // namespace essgraph
