// What `essgraph-client synth` and `drive` share around their streams: the opening request from the
// command line's files, the output folder, report.json + trajectory.svg, the summary line.
#pragma once

#include <grpcpp/support/status.h>

#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "essgraph/v1/essgraph.pb.h"
#include "synth_report.h"

namespace essgraph::client {

/// dataset, the constraint read from --path / --poses (refused before any connection), bits, range,
/// budget, live.
grpc::Status BuildSynthRequest(const SynthArgs& a, essgraph::v1::SynthesizeRequest* req);

/// Creates the folder (and its parents).
grpc::Status PrepareOutput(const std::string& dir);

/// report.json (ReportJson, with the keys of `extra` added when it is an object) and trajectory.svg.
grpc::Status WriteOutputs(const std::string& dir, const SynthOutcome& o, const nlohmann::json& extra = nullptr);

/// The summary lines on stdout: frames, plan figures, stream figures, what was written.
void PrintSummary(const ConnectionOptions& conn, const SynthArgs& a, const SynthOutcome& o);

}  // namespace essgraph::client
