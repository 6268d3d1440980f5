// Starting and stopping a whole essgraph server (used by main.cpp and by the end-to-end tests).
#pragma once

#include <grpcpp/grpcpp.h>

namespace prometheus {
class Exposer;
}

#include <memory>
#include <string>

#include "grpc_service.h"
#include "registry.h"

namespace essgraph::server {

struct ServerOptions {
  /// Loopback by default: a server reachable from other machines is asked for (the container image and
  /// the manifests pass 0.0.0.0:50051).
  std::string listen = "127.0.0.1:50051";
  bool reflection = true;  ///< serve grpc.reflection v1 and v1alpha (--reflection on|off)
  /// TLS (PEM files): a certificate chain and its key; with a client CA, mutual TLS (every client
  /// presents a certificate that CA signed). All empty: plaintext.
  std::string tls_cert_file, tls_key_file, tls_client_ca_file;
  /// Bearer tokens and the datasets each may use (TokenTable, auth.h). Empty: no authentication.
  std::string auth_tokens_file;
  /// Prometheus metrics over HTTP at http://HOST:PORT/metrics (PORT 0: any free port). Empty: none.
  std::string metrics_listen;
  std::string cache_dir = "essgraph-cache";
  std::string datasets_file;  ///< optional config; "builtin" is always served
  ServiceOptions service;
  int max_request_bytes = 8 << 20;
  double shutdown_grace_s = 5.0;
  int build_threads = 0;  ///< graph builds (0: every hardware thread)
  /// Connections are closed (GOAWAY) after this long, so clients that balance per connection
  /// re-resolve and find new replicas; streams in flight get max_connection_age_grace_s. 0: never.
  double max_connection_age_s = 0;
  double max_connection_age_grace_s = 30;
  /// A connection with no call for this long is closed (GOAWAY; a gRPC client reconnects on its next
  /// call), so idle clients do not hold sockets and their buffers. 0: never.
  double max_connection_idle_s = 60;
};

/// The name under which grpc.health.v1 reports the synthesis service (besides the server-wide "").
inline constexpr char kHealthServiceName[] = "essgraph.v1.EssGraph";

class EssGraphServer {
 public:
  /// Loads the datasets, starts the graph builder and listens. The bound port is in port().
  static StatusOr<std::unique_ptr<EssGraphServer>> Start(const ServerOptions& opt);
  ~EssGraphServer();
  int port() const { return port_; }
  int metrics_port() const { return metrics_port_; }  ///< 0 without --metrics-listen
  DatasetRegistry& registry() { return *registry_; }
  EssGraphService& service() { return *service_; }
  /// Health NOT_SERVING, in-flight streams get `grace` to finish, then the server stops.
  void Shutdown();
  /// Sets the health status from the registry (SERVING once every graph is ready).
  void UpdateHealth();

 private:
  ServerOptions opt_;
  std::unique_ptr<DatasetRegistry> registry_;
  std::unique_ptr<EssGraphService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<StateCollector> state_metrics_;
  std::unique_ptr<prometheus::Exposer> metrics_;  // after what its scrapes read: it stops first
  int port_ = 0, metrics_port_ = 0;
  bool serving_ = false, stopped_ = false;
};

}  // namespace essgraph::server
