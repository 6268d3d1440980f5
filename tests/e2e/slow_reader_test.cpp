// A client that stops reading: with a small fixed HTTP/2 receive window (64 KiB, BDP probing off, as
// `essgraph-load --window-kb 64` sets it) the server can only be a window (plus transport buffers) ahead
// of the reader, because it has one write in flight per stream and makes the next frame only when the
// previous write completed. Checked on the server's own counters (GetServerStats frames_total and
// bytes_total; RSS is too noisy to assert on): they stop growing while the client does not read, far
// below the clip's size; reading resumes the stream; a cancel releases it (open_streams back to 0).
// No assertion on time: waits are bounded polls for a counter to settle.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "essgraph/v1/essgraph.grpc.pb.h"
#include "in_process_server.h"

namespace essgraph::server {
namespace {

constexpr int kWindowBytes = 64 * 1024;

v1::GetServerStatsResponse Stats(v1::EssGraph::Stub& stub) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetServerStatsResponse s;
  EXPECT_TRUE(stub.GetServerStats(&ctx, v1::GetServerStatsRequest(), &s).ok());
  return s;
}

/// Polls frames_total until it has not moved for `quiet` consecutive 100 ms polls (at most 15 s).
/// Returns the settled stats; `settled` says whether it settled at all.
v1::GetServerStatsResponse SettledStats(v1::EssGraph::Stub& stub, int quiet, bool* settled) {
  v1::GetServerStatsResponse last = Stats(stub);
  int still = 0;
  for (int i = 0; i < 150 && still < quiet; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const v1::GetServerStatsResponse now = Stats(stub);
    still = now.frames_total() == last.frames_total() ? still + 1 : 0;
    last = now;
  }
  *settled = still >= quiet;
  return last;
}

TEST(SlowReader, ServerStopsProducingWhileTheClientDoesNotReadAndACancelReleasesTheStream) {
  auto server = inproc::StartSeededServer(ServerOptions());
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  // Statistics over their own connection (default arguments), so that the stalled stream's windows
  // cannot hold them up.
  auto stats_stub = v1::EssGraph::NewStub(inproc::ChannelTo(**server));
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, kWindowBytes);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto stub = v1::EssGraph::NewStub(inproc::ChannelTo(**server, args));

  const v1::GetServerStatsResponse before = Stats(*stats_stub);
  grpc::ClientContext ctx;
  v1::SynthesizeRequest req = inproc::WalkRequest(30);
  req.set_search_budget_ms(2000);  // the server's 50 ms default gives 600-680 frames depending on the machine's load
  auto reader = stub->Synthesize(&ctx, req);
  v1::SynthesizeResponse msg;
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_header());
  const std::uint32_t clip_frames = msg.header().frame_count();
  ASSERT_GT(clip_frames, 400u) << "a long clip (30 m of walking)";
  ASSERT_TRUE(reader->Read(&msg));
  ASSERT_TRUE(msg.has_frame());
  const std::uint64_t read_bytes = msg.frame().draco().size();

  // The client now reads nothing. The server fills the window and stops.
  bool settled = false;
  const v1::GetServerStatsResponse stalled = SettledStats(*stats_stub, /*quiet=*/10, &settled);
  ASSERT_TRUE(settled) << "frames_total kept growing for 15 s while the client read nothing ("
                       << stalled.frames_total() - before.frames_total() << " frames)";
  const std::uint64_t produced = stalled.frames_total() - before.frames_total();
  const std::uint64_t ahead_bytes = stalled.bytes_total() - before.bytes_total() - read_bytes;
  EXPECT_EQ(stalled.open_streams(), 1u);
  // A few more seconds of not reading: still nothing more.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const v1::GetServerStatsResponse later = Stats(*stats_stub);
  EXPECT_EQ(later.frames_total(), stalled.frames_total()) << "the server produced frames nobody read";
  std::printf(
      "[ measured ] clip %u frames (~%llu B each); while the client did not read, the server produced %llu frames, "
      "%llu B beyond the one frame read (window %d B)\n",
      clip_frames, static_cast<unsigned long long>(read_bytes), static_cast<unsigned long long>(produced),
      static_cast<unsigned long long>(ahead_bytes), kWindowBytes);
  // Bounded by the window, not by the clip (10+ MB): measured here 6 frames / 79,942 B ahead (the 64 KiB
  // window plus the one write in flight) on an idle machine, 10 frames / 143,932 B under ctest -j2 (gRPC
  // updates the window as the reads of the header and first frame are consumed, and opens it by what a
  // pending read needs, so the exact figure depends on timing); the bound allows four windows, 40 times
  // less than the clip. (With a 64 MiB window the same test sees the server produce the whole clip into
  // the transport: the counters do see buffering.)
  EXPECT_LT(produced, clip_frames / 10) << "the server ran ahead of a reader that stopped";
  EXPECT_LE(ahead_bytes, std::uint64_t(4 * kWindowBytes)) << "bytes produced beyond what the client read";

  // Reading again resumes the stream where it was.
  std::uint32_t expect = 1;
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(reader->Read(&msg));
    ASSERT_EQ(msg.frame().index(), expect++);
  }
  std::uint64_t resumed = Stats(*stats_stub).frames_total();
  for (int i = 0; i < 100 && resumed <= stalled.frames_total(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    resumed = Stats(*stats_stub).frames_total();
  }
  EXPECT_GT(resumed, stalled.frames_total()) << "reading again resumed production";

  // Cancel: the stream ends CANCELLED, the server releases it and stops producing.
  ctx.TryCancel();
  while (reader->Read(&msg)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  v1::GetServerStatsResponse after = Stats(*stats_stub);
  for (int i = 0; i < 100 && after.open_streams() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    after = Stats(*stats_stub);
  }
  EXPECT_EQ(after.open_streams(), 0u) << "a cancelled stream is released";
  const v1::GetServerStatsResponse final_stats = SettledStats(*stats_stub, /*quiet=*/5, &settled);
  EXPECT_TRUE(settled);
  EXPECT_LT(final_stats.frames_total() - before.frames_total(), clip_frames)
      << "the cancelled clip was not produced to its end";
  EXPECT_EQ(final_stats.streams_total() - before.streams_total(), 1u);
}

}  // namespace
}  // namespace essgraph::server
