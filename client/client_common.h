// Shared pieces of essgraph-client: connection options, gRPC status names, error reporting.
// Thin client: no header of essgraph core is included anywhere under client/.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

namespace essgraph::client {

inline constexpr const char* kDefaultServer = "localhost:50051";

/// Options every command shares (given before or after the command name).
struct ConnectionOptions {
  std::string server = kDefaultServer;  ///< HOST:PORT
  double deadline_s = 120;              ///< seconds for the whole call (a Synthesize stream included)
};

/// "INVALID_ARGUMENT", "UNAVAILABLE", ... (the canonical names of grpc::StatusCode).
const char* StatusCodeName(grpc::StatusCode code);

/// Prints "essgraph-client: error: CODE: message" to stderr; returns the exit code 1.
int ReportError(const grpc::Status& status);

/// A shorthand for client-side failures with a gRPC code.
inline grpc::Status Error(grpc::StatusCode code, std::string message) { return {code, std::move(message)}; }
inline grpc::Status InvalidArgument(std::string message) {
  return Error(grpc::StatusCode::INVALID_ARGUMENT, std::move(message));
}
inline grpc::Status DataLoss(std::string message) { return Error(grpc::StatusCode::DATA_LOSS, std::move(message)); }

/// An insecure channel to opt.server, allowing large messages (a header carries the whole topology).
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& opt);

/// The request header (gRPC metadata) that names the dataset of a call, so that a proxy can route
/// by dataset (Envoy's ring hash in deploy/; docs/deploy.md): set on every Synthesize and GetDataset.
inline constexpr const char* kDatasetHeader = "x-essgraph-dataset";

/// Sets the context's deadline to now + opt.deadline_s.
void SetDeadline(grpc::ClientContext& ctx, const ConnectionOptions& opt);

/// Milliseconds since t0 on the steady clock.
double MsSince(std::chrono::steady_clock::time_point t0);

}  // namespace essgraph::client
