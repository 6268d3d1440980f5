// Golden wire format: a fixed Synthesize request (the pose/time constraint of docs/examples/poses.json,
// written out below so that editing the example does not move the golden files; its planner is an exact
// dynamic programme, so the plan does not depend on timing) against the in-process server. The raw bytes
// of the first four stream messages (the Header, then Frames 0, 1, 2: Draco bytes, placement, source
// frame, blend fields) are compared with tests/e2e/golden/*.binpb, which hold serialized
// essgraph.v1.SynthesizeResponse messages. Twice: with the encoding left to the server (TEMPORAL_GRID:
// a keyframe, then deltas; poses_grid_*) and with SEQUENTIAL_POINT_CLOUD asked for (poses_*, the files
// recorded before the temporal grid existed: that encoding's bytes have not moved).
//
// Non-deterministic fields: Header.search_ms (wall-clock time of the search) is the only one; it is
// cleared (set to 0, i.e. absent on the wire) before comparing and in the golden file. Everything else in
// the header (plan, costs, timing errors, expansions, topology, root trajectory) is deterministic.
//
// The messages are read as raw bytes (a generic call), so what is compared is exactly what went over
// the wire; the test also checks that those bytes are protobuf's canonical serialization of what they
// parse to (so clearing search_ms and re-serializing changes nothing else).
//
// Regenerate when the wire output legitimately changes (a proto change, a Draco upgrade, a planner or
// synthesis change; review the diff, e.g. with `protoc --decode essgraph.v1.SynthesizeResponse`):
//   ESSGRAPH_REGENERATE_GOLDEN=1 build/tests/essgraph_e2e_tests --gtest_filter='WireGolden.*'
// (the test then writes the files into the source tree, tests/e2e/golden, and passes).
#include <google/protobuf/util/message_differencer.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/synth/motion_stream.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "golden.h"
#include "in_process_server.h"
#include "synth_session.h"

#ifndef ESSGRAPH_E2E_GOLDEN_DIR
#error "ESSGRAPH_E2E_GOLDEN_DIR must name tests/e2e/golden"
#endif

namespace essgraph::server {
namespace {

namespace fs = std::filesystem;

constexpr int kGoldenFrames = 3;

/// docs/examples/poses.json: frame 20 at 0 s, frame 320 at 2 s, frame 80 at 4.5 s, tolerance 0.1 s.
v1::SynthesizeRequest GoldenRequest(v1::FrameEncoding encoding) {
  v1::SynthesizeRequest r;
  r.set_dataset("builtin");
  auto* p = r.mutable_poses();
  for (auto [frame, t] : {std::pair{20, 0.0}, std::pair{320, 2.0}, std::pair{80, 4.5}}) {
    auto* pose = p->add_poses();
    pose->set_frame(frame);
    pose->set_time_s(t);
  }
  p->set_tolerance_s(0.1);
  r.mutable_encoding()->set_quantization_bits(14);  // the default, spelled out
  r.mutable_encoding()->set_encoding(encoding);
  r.set_search_budget_ms(10000);  // the dynamic programme is exact; a budget never cuts it here
  return r;
}

/// `prefix` "poses_" (sequential point cloud) or "poses_grid_" (temporal grid).
fs::path GoldenPath(const std::string& prefix, int message) {
  return fs::path(ESSGRAPH_E2E_GOLDEN_DIR) /
         (message == 0 ? prefix + "header.binpb" : prefix + "frame" + std::to_string(message - 1) + ".binpb");
}

std::string ToBytes(const grpc::ByteBuffer& bb) {
  std::vector<grpc::Slice> slices;
  std::string out;
  if (!bb.Dump(&slices).ok()) return out;
  for (const grpc::Slice& s : slices) out.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return out;
}

/// One Synthesize call as a generic (raw bytes) stream: the serialized messages in order and the status.
struct RawStream {
  std::vector<std::string> messages;
  grpc::Status status;
};

RawStream SynthesizeRaw(const std::shared_ptr<grpc::Channel>& channel, const v1::SynthesizeRequest& req) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  grpc::CompletionQueue cq;
  RawStream out;
  auto call = stub.PrepareCall(&ctx, "/essgraph.v1.EssGraph/Synthesize", &cq);
  void* tag = nullptr;
  bool ok = false;
  auto wait = [&] { return cq.Next(&tag, &ok) && ok; };
  call->StartCall(reinterpret_cast<void*>(1));
  if (wait()) {
    const std::string bytes = req.SerializeAsString();
    grpc::Slice slice(bytes);
    grpc::ByteBuffer request(&slice, 1);
    call->Write(request, reinterpret_cast<void*>(2));
    if (wait()) {
      call->WritesDone(reinterpret_cast<void*>(3));
      if (wait()) {
        for (;;) {
          grpc::ByteBuffer bb;
          call->Read(&bb, reinterpret_cast<void*>(4));
          if (!wait()) break;
          out.messages.push_back(ToBytes(bb));
        }
      }
    }
  }
  call->Finish(&out.status, reinterpret_cast<void*>(5));
  cq.Next(&tag, &ok);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return out;
}

/// Parses `bytes`, checks they are the canonical serialization, clears the timing field of a header.
v1::SynthesizeResponse Canonical(const std::string& bytes, std::string* canonical) {
  v1::SynthesizeResponse m;
  EXPECT_TRUE(m.ParseFromString(bytes));
  EXPECT_EQ(m.SerializeAsString(), bytes) << "the wire bytes are protobuf's canonical serialization";
  if (m.has_header()) m.mutable_header()->clear_search_ms();  // wall-clock time: not deterministic
  *canonical = m.SerializeAsString();
  return m;
}

std::string Describe(int message) { return message == 0 ? "header" : "frame " + std::to_string(message - 1); }

/// Compares with (or, regenerating, writes) the golden file of stream message `message`.
void CheckGolden(const std::string& prefix, int message, const std::string& bytes) {
  const fs::path path = GoldenPath(prefix, message);
  const std::optional<std::string> stored = testing::StoredGoldenOrRegenerate(path, bytes);
  if (!stored) return;
  const std::string& golden = *stored;
  if (bytes == golden) return;
  // Say which fields moved, not just that some byte did.
  v1::SynthesizeResponse want, got;
  std::string report;
  if (want.ParseFromString(golden) && got.ParseFromString(bytes)) {
    google::protobuf::util::MessageDifferencer d;
    d.ReportDifferencesToString(&report);
    d.Compare(want, got);
    if (report.size() > 4000) report = report.substr(0, 4000) + "...";
  } else {
    report = "the golden file does not parse as essgraph.v1.SynthesizeResponse";
  }
  ADD_FAILURE() << Describe(message) << ": wire bytes changed (" << bytes.size() << " bytes vs " << golden.size()
                << " golden in " << path << "); if intended, regenerate with ESSGRAPH_REGENERATE_GOLDEN=1 and review:\n"
                << report;
}

/// The next frame of the stream `dec` decodes, in its local coordinates (as a client decodes it).
std::vector<float> Decode(codec::FrameStreamDecoder& dec, const v1::Frame& f) {
  std::vector<float> xyz;
  const auto st = dec.Decode(std::span(reinterpret_cast<const std::uint8_t*>(f.draco().data()), f.draco().size()),
                             f.keyframe(), f.delta_order(), &xyz);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return xyz;
}

class WireGolden : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto s = inproc::StartSeededServer(ServerOptions());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(*s).release();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static EssGraphServer* server_;
};
EssGraphServer* WireGolden::server_ = nullptr;

void CheckGoldenStream(EssGraphServer* server, v1::FrameEncoding encoding, const std::string& prefix) {
  ASSERT_NE(server, nullptr);
  const v1::SynthesizeRequest req = GoldenRequest(encoding);
  const RawStream raw = SynthesizeRaw(inproc::ChannelTo(*server), req);
  ASSERT_TRUE(raw.status.ok()) << raw.status.error_message();
  ASSERT_GE(raw.messages.size(), 1u + kGoldenFrames);

  std::string header_bytes;
  const v1::SynthesizeResponse first = Canonical(raw.messages[0], &header_bytes);
  ASSERT_TRUE(first.has_header()) << "the first message is the header";
  const v1::Header& h = first.header();
  // The stream is whole: every frame the header announces, in order, then OK.
  EXPECT_EQ(raw.messages.size(), 1u + h.frame_count());
  EXPECT_EQ(h.frame_count(), h.plan_frames());
  EXPECT_EQ(h.vertex_count(), server->registry().Ready("builtin").value()->dataset.num_vertices());
  EXPECT_EQ(h.encoding().quantization_bits(), 14u);
  const bool grid = encoding != v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD;
  EXPECT_EQ(h.encoding().encoding(),
            grid ? v1::FRAME_ENCODING_TEMPORAL_GRID : v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  ASSERT_EQ(h.timing_error_frames_size(), 3);
  CheckGolden(prefix, 0, header_bytes);

  std::vector<v1::Frame> frames;
  for (int k = 0; k < kGoldenFrames; ++k) {
    std::string bytes;
    const v1::SynthesizeResponse m = Canonical(raw.messages[1 + k], &bytes);
    ASSERT_TRUE(m.has_frame());
    EXPECT_EQ(m.frame().index(), std::uint32_t(k));
    if (grid) EXPECT_EQ(m.frame().keyframe(), k == 0) << "frame " << k;
    CheckGolden(prefix, 1 + k, bytes);
    frames.push_back(m.frame());
  }

  // The same request through the server's session object alone (no encoded-frame cache, no plan cache):
  // the same header and frame bytes.
  auto ready = server->registry().Ready("builtin");
  ASSERT_TRUE(ready.ok());
  auto session = SynthSession::Create(*ready, req, /*cache=*/nullptr, SessionLimits());
  ASSERT_TRUE(session.ok()) << session.status().ToString();
  v1::SynthesizeResponse offline_header;
  *offline_header.mutable_header() = session.value()->header();
  offline_header.mutable_header()->clear_search_ms();
  EXPECT_EQ(offline_header.SerializeAsString(), header_bytes) << "session header == streamed header";
  for (int k = 0; k < kGoldenFrames; ++k) {
    auto f = session.value()->Next();
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    v1::SynthesizeResponse m;
    *m.mutable_frame() = *f;
    EXPECT_EQ(m.SerializeAsString(), raw.messages[1 + k]) << "session frame " << k << " == streamed frame";
  }

  // The golden frames, decoded and placed as a client does, are the world positions `essgraph synth`
  // writes (core's MotionStream on the same plan), within the quantisation bound. Bound per axis:
  // sequential, b = range / 2^14 with range the largest bounding-box extent of the (local) frame; Draco
  // rounds to the nearest of 2^14 - 1 steps, so the local error is <= b / 2 per axis. Temporal grid,
  // b = the header's grid step: the local error is <= b / 2 (plus float32 rounding). Either way the
  // placement's yaw mixes x and z, so the world error is <= sqrt(2) b / 2 < b per axis.
  const ServingDataset& sd = **ready;
  auto poses = PosesFromProto(req.poses(), sd.dataset);
  ASSERT_TRUE(poses.ok());
  SearchOptions so;
  so.budget_ms = req.search_budget_ms();
  auto plan = PlanPoses(sd.dataset, sd.graph, sd.index, *poses, so);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->frames, h.plan_frames());
  auto stream = MotionStream::Create(sd.dataset, sd.graph, sd.index, *sd.interpolation, *plan);
  ASSERT_TRUE(stream.ok());
  double worst = 0, bound = 1e300;
  codec::FrameStreamDecoder dec;
  ASSERT_TRUE(dec.Start(codec::FrameEncoding(h.encoding().encoding()), h.vertex_count(), h.grid_step_m()).ok());
  for (int k = 0; k < kGoldenFrames; ++k) {
    auto want = stream->Next();
    ASSERT_TRUE(want.ok());
    std::vector<float> xyz = Decode(dec, frames[k]);
    ASSERT_EQ(xyz.size(), std::size_t(want->positions.size()));
    const double b = grid ? h.grid_step_m() : codec::MaxQuantisationError(codec::QuantisationRange(xyz), 14);
    bound = std::min(bound, b);
    const v1::Placement& pl = frames[k].placement();
    const double c = std::cos(pl.yaw_rad()), s = std::sin(pl.yaw_rad());
    for (std::uint32_t v = 0; v < h.vertex_count(); ++v) {
      const double x = xyz[3 * v], y = xyz[3 * v + 1], z = xyz[3 * v + 2];
      const double world[3] = {c * x + s * z + pl.x_m(), y, -s * x + c * z + pl.z_m()};
      for (int a = 0; a < 3; ++a) {
        const double e = std::abs(world[a] - want->positions(v, a));
        worst = std::max(worst, e);
        ASSERT_LE(e, b) << "frame " << k << " vertex " << v << " axis " << a;
      }
    }
  }
  std::printf("[ measured ] %s golden frames 0-%d vs offline world positions: max error %.1f um, bound %.1f um\n",
              grid ? "temporal-grid" : "sequential", kGoldenFrames - 1, worst * 1e6, bound * 1e6);
}

TEST_F(WireGolden, PosesRequestHeaderAndFirstFramesAreTheGoldenBytes) {
  CheckGoldenStream(server_, v1::FRAME_ENCODING_UNSPECIFIED, "poses_grid_");
}

TEST_F(WireGolden, SequentialPointCloudRequestHeaderAndFirstFramesAreTheGoldenBytes) {
  CheckGoldenStream(server_, v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD, "poses_");
}

}  // namespace
}  // namespace essgraph::server
