// essgraph-client synth: build the request from the README's constraint files (refusing bad ones
// before connecting), stream Synthesize (live with --live), check, decode, place and write every frame
// (frame_sink.h), then report.json and trajectory.svg.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.h"
#include "constraint_json.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "frame_sink.h"
#include "synth_common.h"
#include "synth_report.h"

namespace essgraph::client {
namespace {

namespace fs = std::filesystem;
namespace v1 = essgraph::v1;
using Clock = std::chrono::steady_clock;

/// Reads the whole stream into `sink`. On a client-side error the call is cancelled at once (the server
/// stops producing) and that error is returned; otherwise the server's final status.
grpc::Status ReadStream(grpc::ClientContext& ctx, grpc::ClientReader<v1::SynthesizeResponse>& reader, FrameSink& sink) {
  v1::SynthesizeResponse msg;
  grpc::Status local;
  if (reader.Read(&msg)) {
    local = sink.Header(msg);
    while (local.ok() && reader.Read(&msg)) local = sink.Next(msg);
  }
  if (!local.ok()) {
    ctx.TryCancel();
    (void)reader.Finish();
    return local;
  }
  if (grpc::Status st = reader.Finish(); !st.ok()) return st;
  return sink.Finish();
}

grpc::Status Stream(const ConnectionOptions& conn, const SynthArgs& a, const v1::SynthesizeRequest& req,
                    SynthOutcome& o) {
  auto stub = v1::EssGraph::NewStub(MakeChannel(conn));
  grpc::ClientContext ctx;
  SetDeadline(ctx, conn);
  ctx.AddMetadata(kDatasetHeader, req.dataset());
  const Clock::time_point t0 = Clock::now();
  FrameSink sink(a.out, ParseOutputFormat(a.format), o, t0);
  std::unique_ptr<grpc::ClientReader<v1::SynthesizeResponse>> reader = stub->Synthesize(&ctx, req);
  grpc::Status st = ReadStream(ctx, *reader, sink);
  o.stream.duration_ms = MsSince(t0);
  return st;
}

}  // namespace

grpc::Status BuildSynthRequest(const SynthArgs& a, v1::SynthesizeRequest* req) {
  req->set_dataset(a.dataset);
  if (!a.path_file.empty()) {
    if (grpc::Status st = LoadPathFile(a.path_file, req->mutable_path()); !st.ok()) return st;
  } else if (grpc::Status st = LoadPosesFile(a.poses_file, req->mutable_poses()); !st.ok()) {
    return st;
  }
  req->mutable_encoding()->set_quantization_bits(a.bits);  // encoding UNSPECIFIED: the server's default
  if (a.first || a.count) {
    req->mutable_range()->set_first(a.first.value_or(0));
    req->mutable_range()->set_count(a.count.value_or(0));
  }
  req->set_search_budget_ms(a.budget_ms);
  if (a.live) req->set_live(true);
  return grpc::Status::OK;
}

grpc::Status PrepareOutput(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) return InvalidArgument("cannot create output folder " + dir + ": " + ec.message());
  return grpc::Status::OK;
}

grpc::Status WriteOutputs(const std::string& dir, const SynthOutcome& o, const nlohmann::json& extra) {
  const fs::path d = dir;
  nlohmann::json report = ReportJson(o);
  if (extra.is_object()) report.update(extra);
  if (grpc::Status st = WriteFileAtomically((d / "report.json").string(), report.dump(2) + "\n"); !st.ok()) return st;
  return WriteFileAtomically((d / "trajectory.svg").string(), TrajectorySvg(o));
}

void PrintSummary(const ConnectionOptions& conn, const SynthArgs& a, const SynthOutcome& o) {
  const v1::Header& h = o.header;
  const StreamFigures& s = o.stream;
  std::printf(
      "streamed %u frames (%.1f s) of %s from %s: cost %.3f, path error mean %.3f m / max %.3f m, timing error max "
      "%.0f frames, %s, search %.0f ms\n",
      s.frames_received, h.fps() > 0 ? s.frames_received / h.fps() : 0.0, o.dataset.c_str(), conn.server.c_str(),
      h.cost(), h.path_error_mean_m(), h.path_error_max_m(), h.timing_error_max_frames(),
      h.optimal() ? "optimal" : "best within budget", h.search_ms());
  if (h.live()) std::printf("live stream: %u plan updates applied\n", o.plan_updates);
  if (h.path_remaining_m() > 0)
    std::printf("the plan ends %.2f m short of the path's end (deviation measured over what it did)\n",
                h.path_remaining_m());
  std::printf(
      "time to first frame %.1f ms, stream %.1f ms, %.2f MB received (%.0f Draco bytes per frame, error bound %.3f "
      "mm)\n",
      s.time_to_first_frame_ms, s.duration_ms, s.bytes_received / 1e6,
      s.frames_received ? double(s.draco_bytes) / s.frames_received : 0.0, 1000 * s.max_quantisation_error_m);
  if (!o.glb.is_null())
    std::printf("wrote %s/%s (%.2f MB, %s, %u frames in %.0f ms), report.json, trajectory.svg\n", a.out.c_str(),
                glb::kClipFileName, o.glb["bytes"].get<double>() / 1e6, o.glb["compression"].get<std::string>().c_str(),
                o.glb["frames"].get<std::uint32_t>(), o.glb["encode_ms"].get<double>());
  else if (a.format == "glb")
    std::printf("no frames, so no %s; wrote %s/report.json, trajectory.svg\n", glb::kClipFileName, a.out.c_str());
  else
    std::printf("wrote %s/frame_*.%s, report.json, trajectory.svg\n", a.out.c_str(), a.format.c_str());
}

int RunSynth(const ConnectionOptions& conn, const SynthArgs& a) {
  v1::SynthesizeRequest req;
  if (grpc::Status st = BuildSynthRequest(a, &req); !st.ok()) return ReportError(st);
  if (grpc::Status st = PrepareOutput(a.out); !st.ok()) return ReportError(st);
  SynthOutcome o;
  o.dataset = a.dataset;
  o.path = req.has_path() ? &req.path() : nullptr;
  if (grpc::Status st = Stream(conn, a, req, o); !st.ok()) return ReportError(st);
  if (grpc::Status st = WriteOutputs(a.out, o); !st.ok()) return ReportError(st);
  PrintSummary(conn, a, o);
  return 0;
}

}  // namespace essgraph::client
