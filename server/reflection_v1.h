// gRPC server reflection as grpc.reflection.v1.ServerReflection. gRPC 1.51 (Debian bookworm) serves only
// grpc.reflection.v1alpha (grpc::reflection::InitProtoReflectionServerBuilderPlugin); clients that ask
// v1 (grpcurl, newer tools) would get UNIMPLEMENTED. The server runs both: the same messages under two
// package names, answered the same way (upstream gRPC's src/cpp/ext/proto_server_reflection.cc), here on
// the callback API.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <string>
#include <vector>

#include "grpc/reflection/v1/reflection.grpc.pb.h"

namespace essgraph::server {

/// Answers from the generated descriptor pool (every file compiled into the process): a file comes
/// with the files it imports, transitively, each once, the file itself first.
class ReflectionV1Service final : public grpc::reflection::v1::ServerReflection::CallbackService {
 public:
  /// The names list_services answers with. Not owned: `services` must outlive this service (the
  /// server's own list does). Until it is set, list_services answers NOT_FOUND, as upstream's does.
  void SetServiceList(const std::vector<std::string>* services) { services_.store(services); }

  /// The response to one request: error_response NOT_FOUND for an unknown file, symbol, message type
  /// or extension, UNIMPLEMENTED for a request that sets none of the fields; valid_host and
  /// original_request echo the request.
  grpc::reflection::v1::ServerReflectionResponse Answer(const grpc::reflection::v1::ServerReflectionRequest& req) const;

  /// One response per request, in order, one write in flight; the stream ends OK when the client
  /// closes its side.
  grpc::ServerBidiReactor<grpc::reflection::v1::ServerReflectionRequest,
                          grpc::reflection::v1::ServerReflectionResponse>*
  ServerReflectionInfo(grpc::CallbackServerContext* ctx) override;

 private:
  std::atomic<const std::vector<std::string>*> services_{nullptr};
};

/// With `on`, makes the server that `builder` builds serve reflection as v1alpha (gRPC's plugin) and v1
/// (ReflectionV1Service, its list_services answering with every service that server registers: the list
/// is read once the server has started, so it includes health and both reflection services); without,
/// neither.
void SetReflection(grpc::ServerBuilder& builder, bool on);

}  // namespace essgraph::server
