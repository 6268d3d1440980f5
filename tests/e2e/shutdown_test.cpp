// Graceful shutdown and health, on a server of its own (the other end-to-end tests share one):
// SIGTERM's path (EssGraphServer::Shutdown) turns both health names NOT_SERVING, refuses new streams
// with UNAVAILABLE, and lets a stream in flight run to its end within the grace period.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <future>
#include <thread>

#include "essgraph/v1/essgraph.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "in_process_server.h"
#include "server.h"

namespace essgraph::server {
namespace {

namespace health = grpc::health::v1;

health::HealthCheckResponse::ServingStatus Health(const std::shared_ptr<grpc::Channel>& ch,
                                                  const std::string& service) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  health::HealthCheckRequest req;
  req.set_service(service);
  health::HealthCheckResponse resp;
  if (!health::Health::NewStub(ch)->Check(&ctx, req, &resp).ok()) return health::HealthCheckResponse::UNKNOWN;
  return resp.status();
}

TEST(ServerShutdown, RefusesNewStreamsAndLetsTheStreamInFlightFinish) {
  ServerOptions o;
  o.shutdown_grace_s = 20;  // far longer than the stream needs: the test ends when the stream does
  auto started = inproc::StartSeededServer(o);
  ASSERT_TRUE(started.ok()) << started.status().ToString();
  std::unique_ptr<EssGraphServer> server = std::move(*started);
  const std::string target = "127.0.0.1:" + std::to_string(server->port());
  auto control = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
  EXPECT_EQ(Health(control, ""), health::HealthCheckResponse::SERVING);
  EXPECT_EQ(Health(control, kHealthServiceName), health::HealthCheckResponse::SERVING);
  EXPECT_EQ(Health(control, "no.such.Service"), health::HealthCheckResponse::UNKNOWN) << "NOT_FOUND for unknown names";

  // A stream in flight that the server cannot finish early: a 64 KiB window without BDP probing keeps
  // the rest of the clip on the server until the client reads it.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 64 << 10);
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  auto slow = grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
  auto stub = v1::EssGraph::NewStub(slow);
  grpc::ClientContext ctx;
  auto reader = stub->Synthesize(&ctx, inproc::WalkRequest(20));
  v1::SynthesizeResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_header());
  const std::uint32_t frames = msg.header().frame_count();
  ASSERT_GT(frames, 200u) << "a 20 m walk";
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_frame());

  auto stopped = std::async(std::launch::async, [&] { server->Shutdown(); });
  bool not_serving = false;
  for (int i = 0; i < 500 && !not_serving; ++i) {
    not_serving = Health(control, kHealthServiceName) == health::HealthCheckResponse::NOT_SERVING &&
                  Health(control, "") == health::HealthCheckResponse::NOT_SERVING;
    if (!not_serving) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(not_serving);
  {
    grpc::ClientContext c2;
    auto r2 = v1::EssGraph::NewStub(control)->Synthesize(&c2, inproc::WalkRequest(3));
    v1::SynthesizeResponse m2;
    EXPECT_FALSE(r2->Read(&m2));
    const grpc::Status st = r2->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE) << st.error_message();
    EXPECT_NE(st.error_message().find("shutting down"), std::string::npos) << st.error_message();
  }
  EXPECT_EQ(stopped.wait_for(std::chrono::milliseconds(0)), std::future_status::timeout)
      << "the server waits for the stream in flight";
  std::uint32_t got = 1;
  while (reader->Read(&msg)) got += msg.has_frame() ? 1 : 0;
  const grpc::Status st = reader->Finish();
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(got, frames) << "the stream in flight ran to its end";
  stopped.get();
  EXPECT_EQ(server->service().open_streams(), 0u);
}

}  // namespace
}  // namespace essgraph::server
