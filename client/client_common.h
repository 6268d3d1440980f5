// Shared pieces of essgraph-client: connection options, gRPC status names, error reporting.
// Thin client: no header of essgraph core is included anywhere under client/.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

namespace CLI {
class App;
}

namespace essgraph::client {

inline constexpr const char* kDefaultServer = "localhost:50051";

/// Transport security and the bearer token (docs/security.md). The *_file fields are what the command
/// line names; LoadSecurity reads them into the PEM fields that MakeChannel uses.
struct Security {
  bool tls = false;         ///< --tls, implied by any --tls-* file
  std::string ca_file;      ///< --tls-ca: the CA that signed the server's certificate (else the system's roots)
  std::string cert_file;    ///< --tls-cert: this client's certificate, for mutual TLS (with --tls-key)
  std::string key_file;     ///< --tls-key
  std::string server_name;  ///< --tls-server-name: the name to verify in the server's certificate (else the host)
  std::string token;        ///< --token / ESSGRAPH_TOKEN: sent as "authorization: Bearer <token>" on every call
  std::string ca_pem, cert_pem, key_pem;
};

/// --tls, --tls-ca, --tls-cert, --tls-key, --tls-server-name, --token (env ESSGRAPH_TOKEN).
void AddSecurityOptions(CLI::App& app, Security& s);

/// Reads the PEM files the options name (INVALID_ARGUMENT naming the flag and the file).
grpc::Status LoadSecurity(Security& s);

/// Options every command shares (given before or after the command name).
struct ConnectionOptions {
  std::string server = kDefaultServer;  ///< HOST:PORT
  double deadline_s = 120;              ///< seconds for the whole call (a Synthesize stream included)
  Security security;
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

/// A channel to `server` with `args`: plaintext or TLS as `s` says, and its token on every call.
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& server, const Security& s, grpc::ChannelArguments args);

/// A channel to opt.server allowing large messages (a header carries the whole topology).
std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& opt);

/// The request header (gRPC metadata) that names the dataset of a call, so that a proxy can route
/// by dataset (Envoy's ring hash in deploy/; docs/deploy.md): set on every Synthesize and GetDataset.
inline constexpr const char* kDatasetHeader = "x-essgraph-dataset";

/// Sets the context's deadline to now + opt.deadline_s.
void SetDeadline(grpc::ClientContext& ctx, const ConnectionOptions& opt);

/// Milliseconds since t0 on the steady clock.
double MsSince(std::chrono::steady_clock::time_point t0);

}  // namespace essgraph::client
