// Starting and stopping a whole essgraph server (used by main.cpp and by the end-to-end tests).
#pragma once

#include <grpcpp/grpcpp.h>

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
  int port_ = 0;
  bool serving_ = false, stopped_ = false;
};

}  // namespace essgraph::server
