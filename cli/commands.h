#pragma once

#include <CLI/CLI.hpp>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/graph/built_graph.h"

namespace essgraph::cli {

/// Adds `dataset info|export|render|pack`.
void RegisterDatasetCommands(CLI::App& app);
/// Adds `graph build|sweep|info|verify`.
void RegisterGraphCommands(CLI::App& app);

/// Options every command that reads a dataset accepts (see LoadOptions).
void AddLoadOptions(CLI::App* cmd, LoadOptions& opt);

/// Adds `synth`.
void RegisterSynthCommands(CLI::App& app);
/// A dataset spec as stored in graph files: "builtin" as is, paths made absolute.
std::string DatasetSourceSpec(const std::string& spec);

/// A graph file and the dataset it was built from: the one it names, or `dataset` when not empty.
/// Refuses a graph that was not built from that dataset (FAILED_PRECONDITION naming the file).
Status LoadGraphWithDataset(const std::string& file, const std::string& dataset, const LoadOptions& load, Dataset& ds,
                            BuiltGraph& g);

/// Prints the error to stderr and records exit code 1.
void Fail(const Status& status);
int ExitCode();

}  // namespace essgraph::cli
