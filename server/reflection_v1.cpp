#include "reflection_v1.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <grpcpp/impl/server_initializer.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <unordered_set>

namespace essgraph::server {

namespace {

namespace rv1 = grpc::reflection::v1;
using google::protobuf::DescriptorPool;
using google::protobuf::FileDescriptor;

/// Appends `file`, then depth first every file it imports, skipping those already in `seen`.
void AddFileAndImports(const FileDescriptor* file, std::unordered_set<std::string>& seen,
                       rv1::FileDescriptorResponse* out) {
  if (!seen.insert(file->name()).second) return;
  google::protobuf::FileDescriptorProto proto;
  file->CopyTo(&proto);
  proto.SerializeToString(out->add_file_descriptor_proto());
  for (int i = 0; i < file->dependency_count(); ++i) AddFileAndImports(file->dependency(i), seen, out);
}

/// `file` and its imports into `resp`, or NOT_FOUND with `not_found` (upstream's messages) when null.
grpc::Status FileAnswer(const FileDescriptor* file, const char* not_found, rv1::ServerReflectionResponse& resp) {
  if (file == nullptr) return {grpc::StatusCode::NOT_FOUND, not_found};
  std::unordered_set<std::string> seen;
  AddFileAndImports(file, seen, resp.mutable_file_descriptor_response());
  return grpc::Status::OK;
}

class ReflectionReactor final
    : public grpc::ServerBidiReactor<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse> {
 public:
  explicit ReflectionReactor(const ReflectionV1Service& service) : service_(service) { StartRead(&request_); }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the client closed its side, or the call was cancelled
      Finish(grpc::Status::OK);
      return;
    }
    response_ = service_.Answer(request_);
    StartWrite(&response_);
  }
  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status::OK);  // the call is broken: nobody receives the status
      return;
    }
    StartRead(&request_);
  }
  void OnDone() override { delete this; }

 private:
  const ReflectionV1Service& service_;
  rv1::ServerReflectionRequest request_;
  rv1::ServerReflectionResponse response_;
};

/// Registers the service when the server is built and hands it the server's list of services once
/// the server has started (the default health service is registered only then).
class ReflectionV1Plugin final : public grpc::ServerBuilderPlugin {
 public:
  std::string name() override { return "essgraph_reflection_v1"; }
  void InitServer(grpc::ServerInitializer* si) override {
    if (!si->RegisterService(service_)) spdlog::error("grpc.reflection.v1 could not be registered");
  }
  void Finish(grpc::ServerInitializer* si) override { service_->SetServiceList(si->GetServiceList()); }
  void ChangeArguments(const std::string& /*name*/, void* /*value*/) override {}

 private:
  std::shared_ptr<ReflectionV1Service> service_ = std::make_shared<ReflectionV1Service>();
};

class ReflectionOption final : public grpc::ServerBuilderOption {
 public:
  explicit ReflectionOption(bool on) : on_(on) {}
  void UpdateArguments(grpc::ChannelArguments* /*args*/) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    // Linking libgrpc++_reflection registers gRPC's v1alpha plugin for every server the process builds
    // (a static initializer); this builder keeps exactly one when reflection is on and none when off.
    std::erase_if(*plugins, [](const auto& p) { return p->name() == kV1alphaPlugin; });
    if (!on_) return;
    plugins->push_back(std::make_unique<grpc::reflection::ProtoServerReflectionPlugin>());
    plugins->push_back(std::make_unique<ReflectionV1Plugin>());
  }

 private:
  static constexpr const char* kV1alphaPlugin = "proto_server_reflection";
  bool on_;
};

}  // namespace

rv1::ServerReflectionResponse ReflectionV1Service::Answer(const rv1::ServerReflectionRequest& req) const {
  const DescriptorPool& pool = *DescriptorPool::generated_pool();
  rv1::ServerReflectionResponse resp;
  grpc::Status status;
  using Case = rv1::ServerReflectionRequest::MessageRequestCase;
  switch (req.message_request_case()) {
    case Case::kFileByFilename:
      status = FileAnswer(pool.FindFileByName(req.file_by_filename()), "File not found.", resp);
      break;
    case Case::kFileContainingSymbol:
      status = FileAnswer(pool.FindFileContainingSymbol(req.file_containing_symbol()), "Symbol not found.", resp);
      break;
    case Case::kFileContainingExtension: {
      const auto* type = pool.FindMessageTypeByName(req.file_containing_extension().containing_type());
      if (type == nullptr) {
        status = {grpc::StatusCode::NOT_FOUND, "Type not found."};
        break;
      }
      const auto* extension = pool.FindExtensionByNumber(type, req.file_containing_extension().extension_number());
      status = FileAnswer(extension != nullptr ? extension->file() : nullptr, "Extension not found.", resp);
      break;
    }
    case Case::kAllExtensionNumbersOfType: {
      const auto* type = pool.FindMessageTypeByName(req.all_extension_numbers_of_type());
      if (type == nullptr) {
        status = {grpc::StatusCode::NOT_FOUND, "Type not found."};
        break;
      }
      std::vector<const google::protobuf::FieldDescriptor*> extensions;
      pool.FindAllExtensions(type, &extensions);
      auto* out = resp.mutable_all_extension_numbers_response();
      out->set_base_type_name(req.all_extension_numbers_of_type());
      for (const auto* e : extensions) out->add_extension_number(e->number());
      break;
    }
    case Case::kListServices: {
      const auto* services = services_.load();
      if (services == nullptr) {
        status = {grpc::StatusCode::NOT_FOUND, "Services not found."};
        break;
      }
      auto* out = resp.mutable_list_services_response();
      for (const auto& name : *services) out->add_service()->set_name(name);
      break;
    }
    default:
      status = {grpc::StatusCode::UNIMPLEMENTED, ""};
  }
  if (!status.ok()) {  // replaces any partial answer (message_response is a oneof)
    resp.mutable_error_response()->set_error_code(status.error_code());
    resp.mutable_error_response()->set_error_message(status.error_message());
  }
  resp.set_valid_host(req.host());
  *resp.mutable_original_request() = req;
  return resp;
}

grpc::ServerBidiReactor<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse>*
ReflectionV1Service::ServerReflectionInfo(grpc::CallbackServerContext* /*ctx*/) {
  return new ReflectionReactor(*this);
}

void SetReflection(grpc::ServerBuilder& builder, bool on) { builder.SetOption(std::make_unique<ReflectionOption>(on)); }

}  // namespace essgraph::server
