// Live streams and steering end to end: a live Synthesize is the same plan as a whole one, Drive
// commands take over at the index they announce with continuous motion, plans do not depend on the
// load, unparseable requests get INVALID_ARGUMENT, and a client at exactly the stream cap is admitted.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "essgraph/synth/path_search.h"
#include "in_process_server.h"
#include "stream_util.h"
#include "synth_session.h"

namespace essgraph::server {
namespace {

constexpr std::uint32_t kCap = 3;

class LiveStreamTest : public inproc::SharedServerTest<LiveStreamTest> {
 public:
  static ServerOptions Options() {
    ServerOptions o;
    o.service.max_streams = kCap;
    return o;
  }

 protected:
  std::unique_ptr<v1::EssGraph::Stub> Stub() { return v1::EssGraph::NewStub(channel_); }
  static std::shared_ptr<const ServingDataset> Builtin() {
    auto ready = server_->registry().Ready("builtin");
    EXPECT_TRUE(ready.ok());
    return *ready;
  }
};

/// A walk-then-run S-curve of about 9 m, with a budget of its own (so no other test's plan is cached).
v1::SynthesizeRequest SCurve(std::uint32_t budget_ms) {
  v1::SynthesizeRequest r;
  r.set_dataset("builtin");
  auto* p = r.mutable_path();
  for (auto [x, z] : {std::pair{0.0, 0.0}, {0.0, 3.0}, {2.0, 5.0}, {2.0, 8.0}}) {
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
  r.set_search_budget_ms(budget_ms);
  return r;
}

struct LiveReceived {
  v1::Header header;
  std::vector<v1::Frame> frames;
  std::vector<v1::PlanUpdate> updates;
  grpc::Status status;
  bool frame_before_its_update = false;
};

LiveReceived ReceiveLive(v1::EssGraph::Stub& stub, const v1::SynthesizeRequest& req) {
  LiveReceived r;
  grpc::ClientContext ctx;
  auto reader = stub.Synthesize(&ctx, req);
  v1::SynthesizeResponse msg;
  std::uint32_t planned = 0;
  while (reader->Read(&msg)) {
    if (msg.has_header()) {
      r.header = msg.header();
      planned = r.header.planned_frames();
    } else if (msg.has_plan_update()) {
      r.updates.push_back(msg.plan_update());
      planned = msg.plan_update().planned_frames();
    } else if (msg.has_frame()) {
      if (msg.frame().index() >= planned) r.frame_before_its_update = true;
      r.frames.push_back(msg.frame());
    }
  }
  r.status = reader->Finish();
  return r;
}

TEST_F(LiveStreamTest, LiveStreamIsThePlanOfTheWholeSearchDescribedBeforeItsFrames) {
  const v1::SynthesizeRequest req = [] {
    v1::SynthesizeRequest r = SCurve(61);
    r.set_live(true);
    return r;
  }();
  const LiveReceived live = ReceiveLive(*Stub(), req);
  ASSERT_TRUE(live.status.ok()) << live.status.error_message();
  EXPECT_TRUE(live.header.live());
  EXPECT_EQ(live.header.frame_count(), 0u);
  ASSERT_FALSE(live.updates.empty());
  EXPECT_LT(live.header.planned_frames(), live.updates.back().planned_frames()) << "the header has the first horizon";
  EXPECT_TRUE(live.updates.back().complete());
  EXPECT_FALSE(live.frame_before_its_update) << "every frame is described by an update sent before it";
  ASSERT_EQ(live.frames.size(), live.updates.back().planned_frames());
  for (std::size_t i = 0; i < live.frames.size(); ++i) ASSERT_EQ(live.frames[i].index(), i);
  // The trajectory arrives piecewise and covers every frame once.
  std::size_t described = live.header.root_trajectory_xz_size() / 2;
  for (const v1::PlanUpdate& u : live.updates) {
    EXPECT_EQ(u.trajectory_first(), described);
    described += u.root_trajectory_xz_size() / 2;
  }
  EXPECT_EQ(described, live.frames.size());
  // The same plan as the whole search, computed here.
  const auto sd = Builtin();
  auto path = PathFromProto(req.path());
  ASSERT_TRUE(path.ok());
  auto plan = PlanPath(sd->dataset, sd->graph, sd->index, *path, SearchOptionsForBudget(req.search_budget_ms()));
  ASSERT_TRUE(plan.ok());
  ASSERT_EQ(plan->frames, live.frames.size());
  EXPECT_DOUBLE_EQ(plan->cost, live.updates.back().cost());
  EXPECT_EQ(plan->expansions, live.updates.back().expansions());
  auto meta = MotionStream::Create(sd->dataset, sd->graph, sd->index, *sd->interpolation, *plan);
  ASSERT_TRUE(meta.ok());
  for (const v1::Frame& f : live.frames) {
    auto m = meta->Next(false);
    ASSERT_TRUE(m.ok());
    ASSERT_EQ(f.source_frame(), m->source) << "frame " << f.index();
    ASSERT_EQ(f.blended(), m->blended) << "frame " << f.index();
  }
  // And the whole (not live) request answers with it too: from the plan cache, keyed by meaning.
  v1::SynthesizeRequest whole = req;
  whole.set_live(false);
  const e2e::Received w = e2e::Receive(*Stub(), whole);
  ASSERT_TRUE(w.status.ok());
  EXPECT_FALSE(w.header.live());
  ASSERT_EQ(w.frames.size(), live.frames.size());
  for (std::size_t i = 0; i < w.frames.size(); ++i) EXPECT_EQ(w.frames[i].draco(), live.frames[i].draco());
}

TEST_F(LiveStreamTest, PlansAreTheSameUnderABusyMachineAndAlone) {
  const auto sd = Builtin();
  // Distinct in bytes (points_xyz instead of points), the same in meaning.
  v1::SynthesizeRequest req = SCurve(50);
  v1::SynthesizeRequest packed = req;
  packed.mutable_path()->clear_points();
  for (const v1::Vec3& p : req.path().points()) {
    packed.mutable_path()->add_points_xyz(p.x());
    packed.mutable_path()->add_points_xyz(p.y());
    packed.mutable_path()->add_points_xyz(p.z());
  }
  auto resolved_a = ResolveConstraint(req, *sd, 50), resolved_b = ResolveConstraint(packed, *sd, 50);
  ASSERT_TRUE(resolved_a.ok() && resolved_b.ok());
  EXPECT_EQ(resolved_a->key, resolved_b->key) << "the plan cache keys on meaning, not bytes";
  auto plan_of = [&](const v1::SynthesizeRequest& r) {
    auto s = SynthSession::Create(sd, r, nullptr, SessionLimits{}, nullptr);  // no plan cache
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? (*s)->header() : v1::Header{};
  };
  const v1::Header alone = plan_of(req);
  // Busy: every core burning, and ten searches of the request at once.
  std::atomic<bool> stop{false};
  std::vector<std::thread> burners;
  for (unsigned i = 0; i < std::max(2u, std::thread::hardware_concurrency()); ++i)
    burners.emplace_back([&] {
      volatile double x = 1;
      while (!stop) x = std::sqrt(x + 1);
    });
  std::vector<v1::Header> busy(10);
  {
    std::vector<std::thread> searches;
    for (std::size_t i = 0; i < busy.size(); ++i)
      searches.emplace_back([&, i] { busy[i] = plan_of(i % 2 ? packed : req); });
    for (std::thread& t : searches) t.join();
  }
  stop = true;
  for (std::thread& t : burners) t.join();
  for (const v1::Header& h : busy) {
    EXPECT_FALSE(h.cut()) << "the backstop is far from a 50 ms budget even on a busy machine";
    EXPECT_EQ(h.planned_frames(), alone.planned_frames());
    EXPECT_EQ(h.cost(), alone.cost());
    EXPECT_EQ(h.expansions(), alone.expansions());
    ASSERT_EQ(h.segments_size(), alone.segments_size());
    for (int k = 0; k < h.segments_size(); ++k) {
      EXPECT_EQ(h.segments(k).first_frame(), alone.segments(k).first_frame());
      EXPECT_EQ(h.segments(k).frames(), alone.segments(k).frames());
    }
  }
}

TEST_F(LiveStreamTest, BytesThatDoNotParseGetInvalidArgumentWithAMessage) {
  grpc::GenericStub generic(channel_);
  const std::string garbage = "\xff\xff\xff\xff garbage";
  for (const char* method : {"/essgraph.v1.EssGraph/Synthesize", "/essgraph.v1.EssGraph/GetDataset"}) {
    grpc::ClientContext ctx;
    grpc::Slice slice(garbage);
    grpc::ByteBuffer request(&slice, 1), response;
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    grpc::Status status;
    // A unary call also reaches the streaming method: the server answers with its status alone.
    generic.UnaryCall(&ctx, method, grpc::StubOptions(), &request, &response, [&](grpc::Status st) {
      std::lock_guard<std::mutex> lock(m);
      status = st;
      done = true;
      cv.notify_one();
    });
    {
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return done; });
    }
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method;
    EXPECT_NE(status.error_message().find("does not parse"), std::string::npos) << status.error_message();
  }
}

TEST_F(LiveStreamTest, AClientThatHasTheTopologyGetsAHeaderWithoutIt) {
  v1::SynthesizeRequest r = inproc::WalkRequest(2);
  r.mutable_range()->set_count(3);
  const e2e::Received full = e2e::Receive(*Stub(), r);
  ASSERT_TRUE(full.status.ok());
  EXPECT_FALSE(full.header.topology_omitted());
  EXPECT_EQ(full.header.triangles_size(), 3 * 7624);
  r.set_topology_hash(full.header.content_hash());
  const e2e::Received lean = e2e::Receive(*Stub(), r);
  ASSERT_TRUE(lean.status.ok());
  EXPECT_TRUE(lean.header.topology_omitted());
  EXPECT_EQ(lean.header.triangles_size(), 0);
  EXPECT_EQ(lean.header.vertex_count(), full.header.vertex_count());
  ASSERT_EQ(lean.frames.size(), full.frames.size());
  for (std::size_t i = 0; i < lean.frames.size(); ++i) EXPECT_EQ(lean.frames[i].draco(), full.frames[i].draco());
  r.set_topology_hash(full.header.content_hash() + 1);  // another dataset's: the triangles come
  EXPECT_EQ(e2e::Receive(*Stub(), r).header.triangles_size(), 3 * 7624);
}

TEST_F(LiveStreamTest, AClientAtExactlyTheCapIsNeverRefused) {
  // kCap closed-loop slots, each starting its next stream as soon as it sees the last one end.
  std::atomic<int> refused{0}, streams{0};
  std::atomic<bool> stop{false};
  std::vector<std::thread> slots;
  for (std::uint32_t i = 0; i < kCap; ++i)
    slots.emplace_back([&] {
      auto stub = Stub();
      while (!stop) {
        v1::SynthesizeRequest r = inproc::WalkRequest(2);
        r.mutable_range()->set_count(2);
        const e2e::Received got = e2e::Receive(*stub, r);
        if (got.status.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++refused;
        ++streams;
      }
    });
  std::this_thread::sleep_for(std::chrono::seconds(3));
  stop = true;
  for (std::thread& t : slots) t.join();
  EXPECT_GT(streams.load(), 30);
  EXPECT_EQ(refused.load(), 0) << "of " << streams.load() << " streams";
}

/// Drive: world positions of every frame, the steer results and the stream's status.
struct Driven {
  v1::Header header;
  std::vector<v1::Frame> frames;
  std::vector<std::vector<float>> world;
  std::vector<v1::SteerResult> steers;
  grpc::Status status;
};

/// Opens Drive with `start`, sends commands[i] once frame at_frame[i] has arrived.
Driven Drive(v1::EssGraph::Stub& stub, const v1::SynthesizeRequest& start,
             std::vector<std::pair<std::uint32_t, std::function<v1::DriveRequest(const Driven&)>>> commands) {
  Driven d;
  grpc::ClientContext ctx;
  auto stream = stub.Drive(&ctx);
  v1::DriveRequest open;
  *open.mutable_start() = start;
  EXPECT_TRUE(stream->Write(open));
  codec::FrameStreamDecoder dec;
  std::size_t next = 0;
  v1::SynthesizeResponse msg;
  while (stream->Read(&msg)) {
    if (msg.has_header()) {
      d.header = msg.header();
      EXPECT_TRUE(e2e::Start(dec, d.header).ok());
    } else if (msg.has_steer()) {
      d.steers.push_back(msg.steer());
    } else if (msg.has_frame()) {
      std::vector<float> xyz;
      EXPECT_TRUE(e2e::Decode(dec, msg.frame(), &xyz).ok());
      e2e::Place(msg.frame().placement(), xyz);
      d.frames.push_back(msg.frame());
      d.world.push_back(std::move(xyz));
      if (next < commands.size() && msg.frame().index() >= commands[next].first) {
        v1::DriveRequest c = commands[next].second(d);
        c.set_command_id(static_cast<std::uint32_t>(next + 1));
        EXPECT_TRUE(stream->Write(c));
        if (++next == commands.size()) stream->WritesDone();
      }
    }
  }
  d.status = stream->Finish();
  return d;
}

Eigen::Vector3d Centroid(const std::vector<float>& xyz) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < xyz.size(); i += 3) c += Eigen::Vector3d(xyz[i], xyz[i + 1], xyz[i + 2]);
  return c / double(xyz.size() / 3);
}

double MaxVertexStep(const std::vector<float>& a, const std::vector<float>& b) {
  double m = 0;
  for (std::size_t i = 0; i + 2 < a.size(); i += 3)
    m = std::max(m, Eigen::Vector3d(b[i] - a[i], b[i + 1] - a[i + 1], b[i + 2] - a[i + 2]).norm());
  return m;
}

TEST_F(LiveStreamTest, DriveTakesOverWhereItSaysWithContinuousMotion) {
  v1::SynthesizeRequest start = inproc::WalkRequest(4);
  start.set_search_budget_ms(40);
  // A new path from where the character is: 3 m turning right of its heading.
  auto turn = [](const Driven& d) {
    v1::DriveRequest c;
    const Eigen::Vector3d p = Centroid(d.world.back()), q = Centroid(d.world[d.world.size() - 5]);
    Eigen::Vector2d h(p.x() - q.x(), p.z() - q.z());
    h = h.norm() > 1e-6 ? Eigen::Vector2d(h.normalized()) : Eigen::Vector2d(0, 1);
    const Eigen::Vector2d right(-h.y(), h.x());
    for (auto [a, b] : {std::pair{0.0, 0.0}, {1.5, 0.0}, {2.5, 1.0}}) {
      auto* pt = c.mutable_path()->add_points();
      pt->set_x(p.x() + a * h.x() + b * right.x());
      pt->set_z(p.z() + a * h.y() + b * right.y());
    }
    return c;
  };
  auto behaviour = [](const std::string& label) {
    return [label](const Driven&) {
      v1::DriveRequest c;
      c.set_behaviour(label);
      return c;
    };
  };
  auto stop = [](const Driven&) {
    v1::DriveRequest c;
    c.mutable_stop();
    return c;
  };
  const Driven d = Drive(*Stub(), start, {{10, turn}, {25, behaviour("swim")}, {30, behaviour("run")}, {45, stop}});
  ASSERT_TRUE(d.status.ok()) << d.status.error_message();
  EXPECT_TRUE(d.header.live());
  ASSERT_EQ(d.steers.size(), 4u);
  for (std::size_t i = 0; i < d.frames.size(); ++i) ASSERT_EQ(d.frames[i].index(), i) << "consecutive, none replaced";
  EXPECT_FALSE(d.steers[1].accepted());
  EXPECT_EQ(d.steers[1].code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_NE(d.steers[1].message().find("swim"), std::string::npos);
  // Ordinary steps of the stream, against which takeovers are judged.
  std::vector<double> steps;
  for (std::size_t i = 1; i < d.world.size(); ++i) steps.push_back(MaxVertexStep(d.world[i - 1], d.world[i]));
  std::vector<double> sorted = steps;
  std::sort(sorted.begin(), sorted.end());
  const double p99 = sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
  for (const std::size_t i : {0u, 2u, 3u}) {
    const v1::SteerResult& s = d.steers[i];
    ASSERT_TRUE(s.accepted()) << s.message();
    EXPECT_EQ(s.command_id(), i + 1);
    const std::uint32_t k = s.takes_over_at();
    ASSERT_GT(k, 0u);
    ASSERT_LT(k, d.world.size()) << "the new plan's first frame was sent";
    EXPECT_LE(steps[k - 1], 3 * p99 + 0.01) << "takeover at " << k << ": vertex step " << steps[k - 1];
    const double root = (Centroid(d.world[k]) - Centroid(d.world[k - 1])).norm();
    EXPECT_LT(root, 0.1) << "takeover at " << k;
  }
  // Stop ends at a standing frame of the built-in character.
  const std::uint32_t last = d.frames.back().source_frame();
  const auto sd = Builtin();
  const ClipId clip = sd->dataset.locate(FrameId(last)).clip;
  const auto& labels = sd->dataset.clips[clip.value].labels;
  EXPECT_TRUE(std::find(labels.begin(), labels.end(), "idle") != labels.end()) << sd->dataset.clips[clip.value].name;
}

TEST(ConnectionIdle, AnIdleConnectionIsClosedAndTheClientReconnects) {
  ServerOptions o;
  o.max_connection_idle_s = 0.3;
  auto server = inproc::StartSeededServer(o);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  const auto channel = inproc::ChannelTo(**server);
  auto list = [&] {
    grpc::ClientContext ctx;
    v1::ListDatasetsResponse r;
    return v1::EssGraph::NewStub(channel)->ListDatasets(&ctx, v1::ListDatasetsRequest(), &r).ok();
  };
  ASSERT_TRUE(list());
  EXPECT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
  // The server closes the idle connection (GOAWAY): the channel leaves READY by itself.
  const auto until = std::chrono::system_clock::now() + std::chrono::seconds(20);
  while (channel->GetState(false) == GRPC_CHANNEL_READY && std::chrono::system_clock::now() < until)
    channel->WaitForStateChange(GRPC_CHANNEL_READY, until);
  EXPECT_NE(channel->GetState(false), GRPC_CHANNEL_READY);
  EXPECT_TRUE(list()) << "the next call reconnects";
}

}  // namespace
}  // namespace essgraph::server
