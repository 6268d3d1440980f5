// End to end: a real essgraph-server in-process on a free loopback port, talked to through the
// generated stub, frames decoded with the codec.
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "codec/frame_codec.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "in_process_server.h"

namespace essgraph::server {
namespace {

class ServerE2E : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ServerOptions o;
    o.service.max_streams = 4;
    auto s = inproc::StartSeededServer(o);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s).release();
    channel_ = inproc::ChannelTo(*server_);
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  std::unique_ptr<v1::EssGraph::Stub> Stub() { return v1::EssGraph::NewStub(channel_); }
  static v1::SynthesizeRequest WalkRequest(double length = 5) { return inproc::WalkRequest(length); }
  static EssGraphServer* server_;
  static std::shared_ptr<grpc::Channel> channel_;
};
EssGraphServer* ServerE2E::server_ = nullptr;
std::shared_ptr<grpc::Channel> ServerE2E::channel_;

TEST_F(ServerE2E, ListsTheBuiltinDatasetReady) {
  ASSERT_TRUE(server_->registry().AllReady());
  grpc::ClientContext ctx;
  v1::ListDatasetsResponse resp;
  ASSERT_TRUE(Stub()->ListDatasets(&ctx, v1::ListDatasetsRequest(), &resp).ok());
  ASSERT_EQ(resp.datasets_size(), 1);
  EXPECT_EQ(resp.datasets(0).name(), "builtin");
  EXPECT_EQ(resp.datasets(0).graph_status().state(), v1::GRAPH_STATE_READY);
  EXPECT_GE(resp.datasets(0).clips_size(), 6);
  grpc::ClientContext ctx2;
  v1::GetDatasetRequest req;
  req.set_name("builtin");
  v1::GetDatasetResponse det;
  ASSERT_TRUE(Stub()->GetDataset(&ctx2, req, &det).ok());
  EXPECT_GT(det.graph().edges(), 0u);
  EXPECT_GE(det.baseline_cost_ratio(), 1.0);
}

TEST_F(ServerE2E, StreamsAHeaderThenEveryFrameDecodable) {
  grpc::ClientContext ctx;
  auto reader = Stub()->Synthesize(&ctx, WalkRequest());
  v1::SynthesizeResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_header());
  const v1::Header h = msg.header();
  EXPECT_EQ(h.triangles_size(), 3 * 7624);
  EXPECT_GT(h.frame_count(), 90u);
  EXPECT_LT(h.path_error_mean_m(), 0.2);
  std::uint32_t expect = 0;
  while (reader->Read(&msg)) {
    ASSERT_TRUE(msg.has_frame());
    ASSERT_EQ(msg.frame().index(), expect++);
    std::vector<float> xyz;
    const auto st = codec::DecodePositions(
        std::span(reinterpret_cast<const std::uint8_t*>(msg.frame().draco().data()), msg.frame().draco().size()),
        h.vertex_count(), &xyz);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_EQ(xyz.size(), 3u * h.vertex_count());
  }
  EXPECT_EQ(expect, h.frame_count());
  EXPECT_TRUE(reader->Finish().ok());
}

TEST_F(ServerE2E, StreamedFramesAreExactlyWhatThePlanEncodes) {
  auto ready = server_->registry().Ready("builtin");
  ASSERT_TRUE(ready.ok());
  const ServingDataset& sd = **ready;
  v1::SynthesizeRequest req = WalkRequest(6);
  auto* turn = req.mutable_path()->add_points();
  turn->set_x(2);
  turn->set_z(9);
  req.mutable_path()->mutable_behaviours(0)->set_to_m(10);
  req.set_search_budget_ms(10000);  // every horizon completes: the plan is deterministic
  grpc::ClientContext ctx;
  auto reader = Stub()->Synthesize(&ctx, req);
  v1::SynthesizeResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  const v1::Header h = msg.header();
  std::vector<std::vector<float>> streamed;
  std::vector<v1::Placement> placements;
  while (reader->Read(&msg)) {
    std::vector<float> xyz;
    ASSERT_TRUE(codec::DecodePositions(std::span(reinterpret_cast<const std::uint8_t*>(msg.frame().draco().data()),
                                                 msg.frame().draco().size()),
                                       h.vertex_count(), &xyz)
                    .ok());
    streamed.push_back(std::move(xyz));
    placements.push_back(msg.frame().placement());
  }
  ASSERT_TRUE(reader->Finish().ok());
  ASSERT_EQ(streamed.size(), h.frame_count());
  // Plan the same request again outside the server (no caches) and encode its frames: the bytes the
  // client decoded are exactly these.
  SessionLimits limits;
  auto session = SynthSession::Create(*ready, req, nullptr, limits);
  ASSERT_TRUE(session.ok());
  ASSERT_EQ(session.value()->header().frame_count(), h.frame_count()) << "deterministic plan for the same request";
  for (std::size_t k = 0; k < streamed.size(); ++k) {
    auto f = session.value()->Next();
    ASSERT_TRUE(f.ok());
    std::vector<float> offline;
    ASSERT_TRUE(codec::DecodePositions(std::span(reinterpret_cast<const std::uint8_t*>(f->draco().data()), f->draco().size()),
                                       h.vertex_count(), &offline)
                    .ok());
    double worst = 0;
    for (std::size_t i = 0; i < offline.size(); ++i) worst = std::max(worst, double(std::abs(offline[i] - streamed[k][i])));
    ASSERT_EQ(worst, 0.0) << "frame " << k << ": the same request streams the same bytes";
    EXPECT_EQ(f->placement().yaw_rad(), placements[k].yaw_rad());
  }
  EXPECT_EQ(sd.dataset.num_vertices(), h.vertex_count());
}

TEST_F(ServerE2E, BadRequestsGetTheRightStatus) {
  auto code_of = [&](const v1::SynthesizeRequest& r) {
    grpc::ClientContext ctx;
    auto reader = Stub()->Synthesize(&ctx, r);
    v1::SynthesizeResponse m;
    while (reader->Read(&m)) {
    }
    return reader->Finish().error_code();
  };
  v1::SynthesizeRequest unknown = WalkRequest();
  unknown.set_dataset("nope");
  EXPECT_EQ(code_of(unknown), grpc::StatusCode::NOT_FOUND);
  v1::SynthesizeRequest none;
  none.set_dataset("builtin");
  EXPECT_EQ(code_of(none), grpc::StatusCode::INVALID_ARGUMENT);
  v1::SynthesizeRequest nan = WalkRequest();
  nan.mutable_path()->mutable_points(1)->set_z(std::nan(""));
  EXPECT_EQ(code_of(nan), grpc::StatusCode::INVALID_ARGUMENT);
  v1::SynthesizeRequest label = WalkRequest();
  label.mutable_path()->mutable_behaviours(0)->set_label("swim");
  EXPECT_EQ(code_of(label), grpc::StatusCode::INVALID_ARGUMENT);
  v1::SynthesizeRequest huge = WalkRequest();
  for (int i = 0; i < 200000; ++i) huge.mutable_path()->add_points_xyz(i * 0.001);
  EXPECT_NE(code_of(huge), grpc::StatusCode::OK) << "a path over the point cap (or the request size cap) is refused";
}

TEST_F(ServerE2E, RoutingHeaderMustNameTheRequestsDataset) {
  auto stats = [&] {
    grpc::ClientContext ctx;
    v1::GetServerStatsResponse s;
    EXPECT_TRUE(Stub()->GetServerStats(&ctx, v1::GetServerStatsRequest(), &s).ok());
    return s;
  };
  auto run = [&](const char* header) {
    grpc::ClientContext ctx;
    ctx.AddMetadata(kDatasetHeader, header);
    auto reader = Stub()->Synthesize(&ctx, WalkRequest(2));
    v1::SynthesizeResponse m;
    std::uint32_t frames = 0;
    while (reader->Read(&m)) frames += m.has_frame() ? 1 : 0;
    return std::make_pair(reader->Finish(), frames);
  };
  const std::uint64_t before = stats().dataset_header_streams();
  const auto [ok, frames] = run("builtin");
  EXPECT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_GT(frames, 0u);
  const auto [bad, none] = run("bandai");
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("x-essgraph-dataset"), std::string::npos) << bad.error_message();
  EXPECT_EQ(none, 0u);
  EXPECT_EQ(stats().dataset_header_streams(), before + 2);
}

TEST_F(ServerE2E, CancelledStreamStopsAndCapsAreEnforced) {
  {
    grpc::ClientContext ctx;
    auto reader = Stub()->Synthesize(&ctx, WalkRequest(8));
    v1::SynthesizeResponse m;
    ASSERT_TRUE(reader->Read(&m));
    ASSERT_TRUE(reader->Read(&m));
    ctx.TryCancel();
    while (reader->Read(&m)) {
    }
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  for (int i = 0; i < 100 && server_->service().open_streams() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->service().open_streams(), 0u) << "a cancelled stream is released";
  // Hold 4 streams open (the cap in this test), the fifth is refused with RESOURCE_EXHAUSTED.
  std::vector<std::unique_ptr<grpc::ClientContext>> ctxs;
  std::vector<std::unique_ptr<grpc::ClientReader<v1::SynthesizeResponse>>> readers;
  auto stub = Stub();
  for (int i = 0; i < 4; ++i) {
    ctxs.push_back(std::make_unique<grpc::ClientContext>());
    readers.push_back(stub->Synthesize(ctxs.back().get(), WalkRequest(20)));
    v1::SynthesizeResponse m;
    ASSERT_TRUE(readers.back()->Read(&m));  // header: the stream is admitted and open
  }
  grpc::ClientContext extra;
  auto r5 = stub->Synthesize(&extra, WalkRequest());
  v1::SynthesizeResponse m;
  EXPECT_FALSE(r5->Read(&m));
  EXPECT_EQ(r5->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  for (std::size_t i = 0; i < ctxs.size(); ++i) {
    ctxs[i]->TryCancel();
    while (readers[i]->Read(&m)) {
    }
    readers[i]->Finish();
  }
}


}  // namespace
}  // namespace essgraph::server
