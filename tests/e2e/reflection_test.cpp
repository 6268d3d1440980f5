// Server reflection over grpc.reflection.v1 (server/reflection_v1.h) and grpc.reflection.v1alpha (gRPC's
// own plugin) on a real server in-process: the same answers under both names.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/descriptor_database.h>
#include <google/protobuf/util/message_differencer.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "in_process_server.h"

namespace essgraph::server {
namespace {

namespace rv1 = grpc::reflection::v1;
using Stream = grpc::ClientReaderWriter<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse>;

enum class Api { kV1, kV1Alpha };
const Api kBoth[] = {Api::kV1, Api::kV1Alpha};
std::string Name(Api api) { return api == Api::kV1 ? "v1" : "v1alpha"; }

class Reflection : public inproc::SharedServerTest<Reflection> {
 protected:
  /// A reflection stream. v1 through its generated stub; v1alpha has no generated C++ in this program
  /// (libgrpc++_reflection holds those messages already, and a second copy aborts at start:
  /// shared/TOOLCHAIN.md), so its method is called with the v1 messages, which are the same on the wire
  /// (same fields and numbers, only the package differs).
  static std::unique_ptr<Stream> Open(Api api, grpc::ClientContext& ctx) {
    if (api == Api::kV1) return rv1::ServerReflection::NewStub(channel_)->ServerReflectionInfo(&ctx);
    const grpc::internal::RpcMethod method("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                           grpc::internal::RpcMethod::BIDI_STREAMING, channel_);
    return std::unique_ptr<Stream>(
        grpc::internal::ClientReaderWriterFactory<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse>::Create(
            channel_.get(), method, &ctx));
  }

  /// `requests` on one stream, then the responses, one each; the stream must end OK.
  static std::vector<rv1::ServerReflectionResponse> Ask(Api api,
                                                        const std::vector<rv1::ServerReflectionRequest>& requests) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    auto stream = Open(api, ctx);
    std::vector<rv1::ServerReflectionResponse> responses;
    for (const auto& req : requests) {
      EXPECT_TRUE(stream->Write(req));
      rv1::ServerReflectionResponse resp;
      EXPECT_TRUE(stream->Read(&resp)) << Name(api);
      responses.push_back(resp);
    }
    stream->WritesDone();
    rv1::ServerReflectionResponse extra;
    EXPECT_FALSE(stream->Read(&extra)) << Name(api) << ": a response too many";
    const grpc::Status status = stream->Finish();
    EXPECT_TRUE(status.ok()) << Name(api) << ": " << status.error_code() << " " << status.error_message();
    return responses;
  }
  static rv1::ServerReflectionResponse Ask(Api api, const rv1::ServerReflectionRequest& req) {
    auto responses = Ask(api, std::vector{req});
    return responses.empty() ? rv1::ServerReflectionResponse() : responses.front();
  }
};

rv1::ServerReflectionRequest ListServices() {
  rv1::ServerReflectionRequest r;
  r.set_list_services("*");
  return r;
}
rv1::ServerReflectionRequest FileContainingSymbol(const std::string& symbol) {
  rv1::ServerReflectionRequest r;
  r.set_file_containing_symbol(symbol);
  return r;
}
rv1::ServerReflectionRequest FileByFilename(const std::string& name) {
  rv1::ServerReflectionRequest r;
  r.set_file_by_filename(name);
  return r;
}

/// The file names of a file_descriptor_response, in order; each must parse.
std::vector<std::string> FileNames(const rv1::ServerReflectionResponse& resp) {
  std::vector<std::string> names;
  for (const auto& bytes : resp.file_descriptor_response().file_descriptor_proto()) {
    google::protobuf::FileDescriptorProto file;
    EXPECT_TRUE(file.ParseFromString(bytes));
    names.push_back(file.name());
  }
  return names;
}

TEST_F(Reflection, ListServicesIsTheSameOverV1AndV1alpha) {
  std::set<std::string> names[2];
  for (Api api : kBoth) {
    const auto resp = Ask(api, ListServices());
    ASSERT_TRUE(resp.has_list_services_response()) << Name(api) << ": " << resp.DebugString();
    for (const auto& s : resp.list_services_response().service()) names[static_cast<int>(api)].insert(s.name());
  }
  EXPECT_EQ(names[0], names[1]);
  for (const char* expected : {"essgraph.v1.EssGraph", "grpc.health.v1.Health", "grpc.reflection.v1.ServerReflection",
                               "grpc.reflection.v1alpha.ServerReflection"})
    EXPECT_EQ(names[0].count(expected), 1u) << expected;
}

TEST_F(Reflection, FileContainingTheServiceOverV1IsTheEssgraphProtoAndBuilds) {
  const auto resp = Ask(Api::kV1, FileContainingSymbol("essgraph.v1.EssGraph"));
  ASSERT_TRUE(resp.has_file_descriptor_response()) << resp.DebugString();
  ASSERT_EQ(FileNames(resp), std::vector<std::string>{"essgraph/v1/essgraph.proto"});
  // What a client does with it: build a pool from the files alone and find the service's methods there.
  google::protobuf::SimpleDescriptorDatabase db;
  for (const auto& bytes : resp.file_descriptor_response().file_descriptor_proto()) {
    google::protobuf::FileDescriptorProto file;
    ASSERT_TRUE(file.ParseFromString(bytes));
    ASSERT_TRUE(db.Add(file));
  }
  google::protobuf::DescriptorPool pool(&db);
  const auto* service = pool.FindServiceByName("essgraph.v1.EssGraph");
  ASSERT_NE(service, nullptr);
  ASSERT_NE(service->FindMethodByName("Synthesize"), nullptr);
  EXPECT_TRUE(service->FindMethodByName("Synthesize")->server_streaming());
}

TEST_F(Reflection, AFileComesWithItsImportsTransitivelyEachOnceItselfFirst) {
  // google/protobuf/api.proto (in the process with libprotobuf) imports source_context.proto and
  // type.proto; type.proto imports any.proto and source_context.proto again.
  for (Api api : kBoth) {
    const auto names = FileNames(Ask(api, FileByFilename("google/protobuf/api.proto")));
    ASSERT_FALSE(names.empty()) << Name(api);
    EXPECT_EQ(names.front(), "google/protobuf/api.proto") << Name(api);
    EXPECT_EQ(std::set<std::string>(names.begin(), names.end()),
              (std::set<std::string>{"google/protobuf/api.proto", "google/protobuf/source_context.proto",
                                     "google/protobuf/type.proto", "google/protobuf/any.proto"}))
        << Name(api);
    EXPECT_EQ(names.size(), 4u) << Name(api);
  }
}

TEST_F(Reflection, UnknownNamesAnswerNotFoundOverBoth) {
  rv1::ServerReflectionRequest unknown_extension;
  unknown_extension.mutable_file_containing_extension()->set_containing_type("essgraph.v1.SynthesizeRequest");
  unknown_extension.mutable_file_containing_extension()->set_extension_number(4242);
  rv1::ServerReflectionRequest unknown_type;
  unknown_type.set_all_extension_numbers_of_type("essgraph.v1.NoSuchMessage");
  for (Api api : kBoth)
    for (const auto& req : {FileContainingSymbol("essgraph.v1.NoSuchService"), FileByFilename("no/such.proto"),
                            unknown_extension, unknown_type}) {
      const auto resp = Ask(api, req);
      ASSERT_TRUE(resp.has_error_response()) << Name(api) << ": " << resp.DebugString();
      EXPECT_EQ(resp.error_response().error_code(), grpc::StatusCode::NOT_FOUND)
          << Name(api) << ": " << req.DebugString();
    }
}

TEST_F(Reflection, V1AnswersEveryRequestAsV1alphaDoes) {
  std::vector<rv1::ServerReflectionRequest> requests = {
      ListServices(),
      FileContainingSymbol("essgraph.v1.EssGraph"),
      FileContainingSymbol("essgraph.v1.EssGraph.Synthesize"),
      FileContainingSymbol("essgraph.v1.SynthesizeRequest"),
      FileContainingSymbol("grpc.reflection.v1.ServerReflection"),
      FileContainingSymbol("essgraph.v1.NoSuchService"),
      FileByFilename("essgraph/v1/essgraph.proto"),
      FileByFilename("google/protobuf/api.proto"),
      FileByFilename("no/such.proto"),
      rv1::ServerReflectionRequest(),  // no field set: UNIMPLEMENTED
  };
  requests.back().set_host("some-host");  // echoed as valid_host
  auto& known_type_no_extension = requests.emplace_back();
  known_type_no_extension.mutable_file_containing_extension()->set_containing_type("google.protobuf.FileOptions");
  known_type_no_extension.mutable_file_containing_extension()->set_extension_number(4242);
  requests.emplace_back().set_all_extension_numbers_of_type("google.protobuf.FileOptions");
  requests.emplace_back().set_all_extension_numbers_of_type("essgraph.v1.NoSuchMessage");
  for (const auto& req : requests) {
    // One stream per request: gRPC 1.51's v1alpha reuses one response across the requests of a stream.
    const auto v1 = Ask(Api::kV1, req), v1alpha = Ask(Api::kV1Alpha, req);
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(v1, v1alpha))
        << "request " << req.ShortDebugString() << "\nv1: " << v1.ShortDebugString()
        << "\nv1alpha: " << v1alpha.ShortDebugString();
  }
}

TEST_F(Reflection, V1AnswersSeveralRequestsOnOneStreamEachOnItsOwn) {
  const auto responses =
      Ask(Api::kV1, {FileByFilename("google/protobuf/api.proto"), FileContainingSymbol("essgraph.v1.EssGraph"),
                     FileByFilename("no/such.proto"), ListServices()});
  ASSERT_EQ(responses.size(), 4u);
  EXPECT_EQ(FileNames(responses[0]).size(), 4u);
  EXPECT_EQ(FileNames(responses[1]), std::vector<std::string>{"essgraph/v1/essgraph.proto"});
  EXPECT_EQ(responses[1].original_request().file_containing_symbol(), "essgraph.v1.EssGraph");
  EXPECT_EQ(responses[2].error_response().error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(responses[3].has_list_services_response());
}

TEST(ReflectionOff, NeitherVersionIsServedWithReflectionOff) {
  ServerOptions o;
  o.reflection = false;
  auto server = inproc::StartSeededServer(o);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  const auto channel = inproc::ChannelTo(**server);
  for (const char* method : {"/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
                             "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo"}) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    const grpc::internal::RpcMethod m(method, grpc::internal::RpcMethod::BIDI_STREAMING, channel);
    std::unique_ptr<Stream> stream(
        grpc::internal::ClientReaderWriterFactory<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse>::Create(
            channel.get(), m, &ctx));
    stream->Write(ListServices());
    stream->WritesDone();
    rv1::ServerReflectionResponse resp;
    EXPECT_FALSE(stream->Read(&resp)) << method;
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNIMPLEMENTED) << method;
  }
  // The service itself is there.
  grpc::ClientContext ctx;
  v1::ListDatasetsResponse datasets;
  EXPECT_TRUE(v1::EssGraph::NewStub(channel)->ListDatasets(&ctx, v1::ListDatasetsRequest(), &datasets).ok());
}

}  // namespace
}  // namespace essgraph::server
