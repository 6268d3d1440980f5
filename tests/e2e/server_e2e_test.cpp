// End to end: a real essgraph-server in-process on a free loopback port, talked to through the
// generated stub, frames decoded with the codec.
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <thread>

#include "codec/frame_codec.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "in_process_server.h"
#include "stream_util.h"
#include "synth_session.h"

namespace essgraph::server {
namespace {

using e2e::Decode;
using e2e::Place;
using e2e::Receive;
using e2e::Received;
using e2e::Start;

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

/// docs/examples/walk_then_run.json as a request (the demo's clip: walk, a transition, run), with a
/// budget every horizon completes within, so that the plan is deterministic.
v1::SynthesizeRequest WalkThenRunRequest() {
  v1::SynthesizeRequest r;
  r.set_dataset("builtin");
  auto* p = r.mutable_path();
  for (auto [x, z] : {std::pair{0.0, 0.0}, {0.0, 4.0}, {2.5, 8.0}}) {
    auto* pt = p->add_points();
    pt->set_x(x);
    pt->set_z(z);
  }
  auto* walk = p->add_behaviours();
  walk->set_label("walk");
  walk->set_to_m(4);
  auto* run = p->add_behaviours();
  run->set_label("run");
  run->set_from_m(4);
  run->set_to_m(9);
  p->set_speed_mps(1.5);
  r.set_search_budget_ms(10000);
  return r;
}

/// Decodes every frame in order: local positions, and the grids (temporal grid only).
void DecodeAll(const Received& r, std::vector<std::vector<float>>* local,
               std::vector<std::vector<std::int32_t>>* grids) {
  codec::FrameStreamDecoder dec;
  ASSERT_TRUE(Start(dec, r.header).ok());
  for (const v1::Frame& f : r.frames) {
    std::vector<float> xyz;
    const essgraph::Status st = Decode(dec, f, &xyz);
    ASSERT_TRUE(st.ok()) << "frame " << f.index() << ": " << st.ToString();
    ASSERT_EQ(xyz.size(), 3u * r.header.vertex_count());
    local->push_back(std::move(xyz));
    grids->emplace_back(dec.grid().begin(), dec.grid().end());
  }
}

/// The plan's frames for a path request, computed here (not by the server): every output frame's
/// positions in its local coordinates (the dataset frame in its clip's; a blend step in its target
/// clip's, TransitionFrameLocal) and in the world (MotionStream).
struct PlanFrames {
  std::vector<FramePositions> local, world;
};
PlanFrames PlanFramesOf(const ServingDataset& sd, const v1::SynthesizeRequest& req) {
  PlanFrames out;
  auto path = PathFromProto(req.path());
  EXPECT_TRUE(path.ok());
  auto plan = PlanPath(sd.dataset, sd.graph, sd.index, *path, SearchOptionsForBudget(req.search_budget_ms()));
  EXPECT_TRUE(plan.ok());
  auto meta = MotionStream::Create(sd.dataset, sd.graph, sd.index, *sd.interpolation, *plan);
  auto world = MotionStream::Create(sd.dataset, sd.graph, sd.index, *sd.interpolation, *plan);
  EXPECT_TRUE(meta.ok() && world.ok());
  while (!meta->done()) {
    auto m = meta->Next(false);
    auto w = world->Next(true);
    EXPECT_TRUE(m.ok() && w.ok());
    if (m->blended) {
      auto local =
          TransitionFrameLocal(sd.dataset, sd.graph, sd.index, *sd.interpolation, std::size_t(m->edge), m->step);
      EXPECT_TRUE(local.ok());
      out.local.push_back(std::move(*local));
    } else {
      out.local.emplace_back(sd.dataset.frame(FrameId(m->source)));
    }
    out.world.push_back(std::move(w->positions));
  }
  return out;
}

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
  // The default encoding (the request leaves it UNSPECIFIED) is the temporal grid.
  EXPECT_EQ(h.encoding().encoding(), v1::FRAME_ENCODING_TEMPORAL_GRID);
  EXPECT_EQ(h.encoding().keyframe_interval(), 30u);
  EXPECT_GT(h.grid_step_m(), 0.0);
  codec::FrameStreamDecoder dec;
  ASSERT_TRUE(Start(dec, h).ok());
  std::uint32_t expect = 0;
  while (reader->Read(&msg)) {
    ASSERT_TRUE(msg.has_frame());
    ASSERT_EQ(msg.frame().index(), expect++);
    if (expect == 1) EXPECT_TRUE(msg.frame().keyframe());
    std::vector<float> xyz;
    const auto st = Decode(dec, msg.frame(), &xyz);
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
  std::vector<v1::Frame> frames;
  codec::FrameStreamDecoder dec;
  ASSERT_TRUE(Start(dec, h).ok());
  while (reader->Read(&msg)) {
    std::vector<float> xyz;
    ASSERT_TRUE(Decode(dec, msg.frame(), &xyz).ok());
    streamed.push_back(std::move(xyz));
    frames.push_back(msg.frame());
  }
  ASSERT_TRUE(reader->Finish().ok());
  ASSERT_EQ(streamed.size(), h.frame_count());
  // Plan the same request again outside the server (no caches) and encode its frames: the bytes the
  // client decoded are exactly these (so the server's cached keyframes and deltas are the right ones).
  SessionLimits limits;
  auto session = SynthSession::Create(*ready, req, nullptr, limits);
  ASSERT_TRUE(session.ok());
  ASSERT_EQ(session.value()->header().frame_count(), h.frame_count()) << "deterministic plan for the same request";
  codec::FrameStreamDecoder offline_dec;
  ASSERT_TRUE(Start(offline_dec, session.value()->header()).ok());
  for (std::size_t k = 0; k < streamed.size(); ++k) {
    auto f = session.value()->Next();
    ASSERT_TRUE(f.ok());
    std::vector<float> offline;
    ASSERT_TRUE(Decode(offline_dec, *f, &offline).ok());
    double worst = 0;
    for (std::size_t i = 0; i < offline.size(); ++i)
      worst = std::max(worst, double(std::abs(offline[i] - streamed[k][i])));
    ASSERT_EQ(worst, 0.0) << "frame " << k << ": the same request streams the same bytes";
    EXPECT_EQ(f->draco(), frames[k].draco()) << "frame " << k;
    EXPECT_EQ(f->keyframe(), frames[k].keyframe()) << "frame " << k;
    EXPECT_EQ(f->delta_order(), frames[k].delta_order()) << "frame " << k;
    EXPECT_EQ(f->placement().yaw_rad(), frames[k].placement().yaw_rad());
  }
  EXPECT_EQ(sd.dataset.num_vertices(), h.vertex_count());
}

TEST_F(ServerE2E, DefaultStreamIsTheGridOfThePlansFramesWithinHalfAStep) {
  auto ready = server_->registry().Ready("builtin");
  ASSERT_TRUE(ready.ok());
  const ServingDataset& sd = **ready;
  const v1::SynthesizeRequest req = WalkThenRunRequest();
  const Received r = Receive(*Stub(), req);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  const v1::Header& h = r.header;
  ASSERT_EQ(h.encoding().encoding(), v1::FRAME_ENCODING_TEMPORAL_GRID);
  ASSERT_EQ(r.frames.size(), h.frame_count());
  // The grid is the documented one: the largest single-frame extent over the dataset / 2^14.
  double extent = 0;
  for (std::uint32_t f = 0; f < sd.dataset.num_frames(); ++f) {
    const FrameView v = sd.dataset.frame(FrameId(f));
    extent = std::max(extent, codec::QuantisationRange(std::span<const float>(v.data(), std::size_t(v.size()))));
  }
  const double step = h.grid_step_m();
  EXPECT_EQ(step, codec::GridStep(extent, 14));
  std::vector<std::vector<float>> local;
  std::vector<std::vector<std::int32_t>> grids;
  DecodeAll(r, &local, &grids);
  const PlanFrames plan = PlanFramesOf(sd, req);
  ASSERT_EQ(plan.local.size(), r.frames.size());
  // Keyframes where documented: first, segment starts, placement changes, and at most 30 apart.
  std::set<std::uint32_t> starts;
  for (const auto& seg : h.segments()) starts.insert(seg.start_index());
  std::uint32_t keyframes = 0, second_order = 0, since = 0;
  double local_err = 0, world_err = 0, y_err = 0;
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const v1::Frame& f = r.frames[k];
    const bool moved = k == 0 || f.placement().yaw_rad() != r.frames[k - 1].placement().yaw_rad() ||
                       f.placement().x_m() != r.frames[k - 1].placement().x_m() ||
                       f.placement().z_m() != r.frames[k - 1].placement().z_m();
    if (moved || starts.count(f.index())) EXPECT_TRUE(f.keyframe()) << "frame " << k;
    since = f.keyframe() ? 0 : since + 1;
    EXPECT_LT(since, 30u) << "frame " << k;
    keyframes += f.keyframe();
    second_order += f.delta_order() == 2;
    // The delta chain holds exactly the grid of each frame quantised on its own: no drift.
    std::vector<std::int32_t> q;
    const FramePositions& p = plan.local[k];
    ASSERT_TRUE(codec::QuantiseToGrid(std::span<const float>(p.data(), std::size_t(p.size())), step, &q).ok());
    ASSERT_EQ(grids[k], q) << "frame " << k << (f.keyframe() ? " (keyframe)" : " (delta)");
    for (std::size_t i = 0; i < q.size(); ++i)
      local_err = std::max(local_err, double(std::abs(local[k][i] - p.data()[i])));
    // World space as the clients write it: y within step / 2; the horizontal error is the local one
    // rotated, so its length is within sqrt(2) step / 2. Compared with MotionStream's own world frames
    // (blends: the placed target-coordinate blend, which matches MotionStream to float rounding).
    std::vector<float> w = local[k];
    Place(f.placement(), w);
    const FramePositions ref =
        f.blended() ? PlaceFrame(FrameView(p.data(), p.rows(), 3),
                                 FloorMotion::FromYaw(f.placement().yaw_rad(),
                                                      Eigen::Vector2d(f.placement().x_m(), f.placement().z_m())))
                    : plan.world[k];
    for (Eigen::Index v = 0; v < ref.rows(); ++v) {
      y_err = std::max(y_err, double(std::abs(w[3 * v + 1] - ref(v, 1))));
      world_err = std::max(world_err, std::hypot(double(w[3 * v]) - ref(v, 0), double(w[3 * v + 2]) - ref(v, 2)));
    }
  }
  const double rounding = 4e-6;  // float32 rounding of coordinates up to ~20 m (placement included)
  EXPECT_LE(local_err, 0.5 * step + rounding);
  EXPECT_LE(y_err, 0.5 * step + rounding);
  EXPECT_LE(world_err, std::sqrt(2.0) * 0.5 * step + rounding);
  EXPECT_GT(keyframes, 1u);
  EXPECT_LT(keyframes * 4, h.frame_count()) << "mostly deltas";
  std::printf(
      "[ grid     ] %zu frames, %u keyframes, %u second-order deltas; step %.4f mm, max error local %.4f mm, "
      "world y %.4f mm, world horizontal %.4f mm\n",
      r.frames.size(), keyframes, second_order, 1e3 * step, 1e3 * local_err, 1e3 * y_err, 1e3 * world_err);
}

TEST_F(ServerE2E, ExplicitSequentialPointCloudIsSentOnRequest) {
  auto ready = server_->registry().Ready("builtin");
  ASSERT_TRUE(ready.ok());
  v1::SynthesizeRequest req = WalkThenRunRequest();
  req.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  const Received r = Receive(*Stub(), req);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.header.encoding().encoding(), v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  EXPECT_EQ(r.header.encoding().quantization_bits(), 14u);
  EXPECT_EQ(r.header.encoding().keyframe_interval(), 0u);
  EXPECT_EQ(r.header.grid_step_m(), 0.0);
  const PlanFrames plan = PlanFramesOf(**ready, req);
  ASSERT_EQ(plan.local.size(), r.frames.size());
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const v1::Frame& f = r.frames[k];
    EXPECT_FALSE(f.keyframe());
    EXPECT_EQ(f.delta_order(), 0u);
    // Each frame is the sequential point cloud of its local positions, exactly the bytes the codec
    // makes of them (what the server sent before the temporal grid), and decodes on its own.
    const FramePositions& p = plan.local[k];
    codec::EncodedFrame enc;
    ASSERT_TRUE(codec::EncodePositions(std::span<const float>(p.data(), std::size_t(p.size())), std::uint32_t(p.rows()),
                                       {}, &enc)
                    .ok());
    ASSERT_EQ(f.draco(), std::string(enc.bytes.begin(), enc.bytes.end())) << "frame " << k;
    std::vector<float> xyz;
    ASSERT_TRUE(
        codec::DecodePositions(std::span(reinterpret_cast<const std::uint8_t*>(f.draco().data()), f.draco().size()),
                               r.header.vertex_count(), &xyz)
            .ok());
  }
}

TEST_F(ServerE2E, FrameRangeStartsWithAKeyframeOnTheSameGrid) {
  const v1::SynthesizeRequest full_req = WalkThenRunRequest();
  v1::SynthesizeRequest req = full_req;
  req.mutable_range()->set_first(37);
  req.mutable_range()->set_count(40);
  const Received full = Receive(*Stub(), full_req), part = Receive(*Stub(), req);
  ASSERT_TRUE(full.status.ok() && part.status.ok());
  ASSERT_EQ(part.header.first_index(), 37u);
  ASSERT_EQ(part.frames.size(), 40u);
  EXPECT_TRUE(part.frames[0].keyframe());
  EXPECT_FALSE(full.frames[37].keyframe() && full.frames[38].keyframe()) << "the full stream has deltas there";
  EXPECT_EQ(part.header.grid_step_m(), full.header.grid_step_m());
  std::vector<std::vector<float>> lf, lp;
  std::vector<std::vector<std::int32_t>> gf, gp;
  DecodeAll(full, &lf, &gf);
  DecodeAll(part, &lp, &gp);
  for (std::size_t k = 0; k < part.frames.size(); ++k) {
    EXPECT_EQ(part.frames[k].index(), 37 + k);
    ASSERT_EQ(gp[k], gf[37 + k]) << "frame " << 37 + k << ": the same grid whichever frame the stream starts at";
  }
}

TEST_F(ServerE2E, TemporalGridOptionsAreValidated) {
  // The grid holds the built-in character at every bits the server serves (1..kMaxServedBits; the
  // fallback to the sequential point cloud is for datasets too large for an int32 grid at the bits
  // asked); more bits are refused before anything is encoded (Draco takes seconds a frame there).
  auto ready = server_->registry().Ready("builtin");
  ASSERT_TRUE(ready.ok());
  const int max_bits = MaxGridBits(DatasetGrid(**ready));
  EXPECT_GE(max_bits, kMaxServedBits) << "the built-in character fits the grid at every served bits";
  ASSERT_LT(max_bits, 30);
  v1::SynthesizeRequest fine = WalkRequest(2);
  fine.mutable_range()->set_count(1);
  fine.mutable_encoding()->set_quantization_bits(std::uint32_t(kMaxServedBits));
  Received r = Receive(*Stub(), fine);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(r.header.encoding().encoding(), v1::FRAME_ENCODING_TEMPORAL_GRID);
  fine.mutable_encoding()->set_quantization_bits(std::uint32_t(kMaxServedBits + 1));
  r = Receive(*Stub(), fine);
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(r.status.error_message().find("quantization_bits"), std::string::npos) << r.status.error_message();
  v1::SynthesizeRequest interval = WalkRequest(2);
  interval.mutable_encoding()->set_keyframe_interval(5000);
  EXPECT_EQ(Receive(*Stub(), interval).status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // keyframe_interval 1: every frame a keyframe; 4: at most 3 deltas in a row.
  for (std::uint32_t k : {1u, 4u}) {
    interval.mutable_encoding()->set_keyframe_interval(k);
    interval.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_TEMPORAL_GRID);
    r = Receive(*Stub(), interval);
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_EQ(r.header.encoding().keyframe_interval(), k);
    std::uint32_t since = 0;
    for (const v1::Frame& f : r.frames) {
      since = f.keyframe() ? 0 : since + 1;
      EXPECT_LT(since, k);
    }
    std::vector<std::vector<float>> local;
    std::vector<std::vector<std::int32_t>> grids;
    DecodeAll(r, &local, &grids);
  }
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
