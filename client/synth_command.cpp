// essgraph-client synth: build the request from the README's constraint files (refusing bad ones
// before connecting), stream Synthesize, check the stream (header first, consecutive indices, the
// announced frame count), decode (either encoding, frame_decode.h) and place every frame, write frames,
// report.json and trajectory.svg.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "codec/frame_codec.h"
#include "commands.h"
#include "constraint_json.h"
#include "essgraph/base/progress.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "frame_decode.h"
#include "frame_output.h"
#include "synth_report.h"

namespace essgraph::client {
namespace {

namespace fs = std::filesystem;
namespace v1 = essgraph::v1;
using Clock = std::chrono::steady_clock;

std::string MegabytesText(std::uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", double(bytes) / 1e6);
  return buf;
}

/// Bounds what a broken header can make the decoder allocate per frame (12 bytes per vertex).
constexpr std::uint32_t kMaxVertices = 1u << 25;

grpc::Status BuildRequest(const SynthArgs& a, v1::SynthesizeRequest* req) {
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
  return grpc::Status::OK;
}

grpc::Status PrepareOutput(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) return InvalidArgument("cannot create output folder " + dir + ": " + ec.message());
  return grpc::Status::OK;
}

grpc::Status CheckHeader(const v1::Header& h) {
  if (h.encoding().encoding() == v1::FRAME_ENCODING_EDGEBREAKER)
    return DataLoss(
        "the server sent edgebreaker frames (vertex order lost); this client needs TEMPORAL_GRID or "
        "SEQUENTIAL_POINT_CLOUD");
  if (h.frame_count() > 0 && h.vertex_count() == 0) return DataLoss("header: vertex_count is 0");
  if (h.vertex_count() > kMaxVertices)
    return DataLoss("header: vertex_count " + std::to_string(h.vertex_count()) + " is over the client's limit");
  if (h.triangles_size() % 3 != 0)
    return DataLoss("header: triangles has " + std::to_string(h.triangles_size()) + " indices, not a multiple of 3");
  for (int i = 0; i < h.triangles_size(); ++i)
    if (h.triangles(i) >= h.vertex_count())
      return DataLoss("header: triangles[" + std::to_string(i) + "] = " + std::to_string(h.triangles(i)) +
                      " >= vertex_count " + std::to_string(h.vertex_count()));
  if (h.root_trajectory_xz_size() % 2 != 0) return DataLoss("header: root_trajectory_xz has an odd length");
  return grpc::Status::OK;
}

/// Per-stream state of the frame loop.
class FrameSink {
 public:
  FrameSink(const SynthArgs& a, SynthOutcome& o, Clock::time_point t0)
      : args_(a),
        out_(o),
        t0_(t0),
        format_(a.format == "ply" ? OutputFormat::kPly : OutputFormat::kObj),
        progress_("frames") {}

  /// The first message: must be the header.
  grpc::Status Header(v1::SynthesizeResponse& msg) {
    if (!msg.has_header()) return DataLoss("the stream did not start with a header");
    out_.stream.bytes_received += msg.ByteSizeLong();
    out_.stream.time_to_header_ms = MsSince(t0_);
    header_at_ = Clock::now();
    out_.header = std::move(*msg.mutable_header());
    if (!out_.header.dataset().empty()) out_.dataset = out_.header.dataset();
    for (float v : out_.header.root_trajectory_xz()) out_.trajectory_xz.push_back(v);
    out_.trajectory_first_index = out_.header.root_trajectory_xz().empty() ? out_.header.first_index() : 0;
    const int bits = static_cast<int>(out_.header.encoding().quantization_bits());
    bits_ = bits > 0 ? bits : codec::kDefaultQuantisationBits;
    if (grpc::Status st = CheckHeader(out_.header); !st.ok()) return st;
    if (out_.header.frame_count() == 0) return grpc::Status::OK;
    return StartDecoder(decoder_, out_.header);
  }

  grpc::Status Frame(const v1::SynthesizeResponse& msg) {
    if (!msg.has_frame()) return DataLoss("a second header after " + std::to_string(received()) + " frames");
    const v1::Frame& f = msg.frame();
    if (received() == 0) out_.stream.time_to_first_frame_ms = MsSince(t0_);
    if (grpc::Status st = CheckIndex(f.index()); !st.ok()) return st;
    if (grpc::Status st = Decode(f); !st.ok()) return st;
    if (grpc::Status st = WriteFrame(args_.out, f.index(), format_, xyz_, Triangles()); !st.ok()) return st;
    out_.stream.bytes_received += msg.ByteSizeLong();
    out_.stream.draco_bytes += f.draco().size();
    ++out_.stream.frames_received;
    progress_.update(received(), out_.header.frame_count(), -1, MegabytesText(out_.stream.bytes_received));
    return grpc::Status::OK;
  }

  /// After a clean end of stream: every announced frame arrived.
  grpc::Status Finish() {
    progress_.finish();
    out_.stream.frames_ms =
        header_at_ ? std::chrono::duration<double, std::milli>(Clock::now() - *header_at_).count() : 0;
    if (!header_at_) return DataLoss("the stream ended without a header");
    if (received() != out_.header.frame_count())
      return DataLoss("received " + std::to_string(received()) + " frames, the header announced " +
                      std::to_string(out_.header.frame_count()));
    return grpc::Status::OK;
  }

 private:
  std::uint32_t received() const { return out_.stream.frames_received; }
  std::span<const std::uint32_t> Triangles() const {
    return {out_.header.triangles().data(), static_cast<std::size_t>(out_.header.triangles().size())};
  }

  grpc::Status CheckIndex(std::uint32_t index) const {
    if (received() >= out_.header.frame_count())
      return DataLoss("frame index " + std::to_string(index) + " beyond the " +
                      std::to_string(out_.header.frame_count()) + " frames the header announced");
    const std::uint64_t expected = std::uint64_t(out_.header.first_index()) + received();
    if (index != expected)
      return DataLoss("frame index " + std::to_string(index) + ", expected " + std::to_string(expected) +
                      " (indices must be consecutive)");
    return grpc::Status::OK;
  }

  grpc::Status Decode(const v1::Frame& f) {
    if (grpc::Status st = DecodeFrame(decoder_, f, &xyz_); !st.ok()) return st;
    out_.stream.max_quantisation_error_m = std::max(out_.stream.max_quantisation_error_m, decoder_.ErrorBound(bits_));
    if (f.has_placement()) ApplyPlacement(f.placement(), xyz_);
    if (out_.header.root_trajectory_xz().empty()) AddCentroid();
    return grpc::Status::OK;
  }

  void AddCentroid() {
    double x = 0, z = 0;
    const std::size_t n = xyz_.size() / 3;
    for (std::size_t i = 0; i < n; ++i) x += xyz_[3 * i], z += xyz_[3 * i + 2];
    out_.trajectory_xz.push_back(n ? x / double(n) : 0.0);
    out_.trajectory_xz.push_back(n ? z / double(n) : 0.0);
  }

  const SynthArgs& args_;
  SynthOutcome& out_;
  Clock::time_point t0_;
  std::optional<Clock::time_point> header_at_;
  OutputFormat format_;
  int bits_ = codec::kDefaultQuantisationBits;
  codec::FrameStreamDecoder decoder_;
  std::vector<float> xyz_;
  Progress progress_;
};

/// Reads the whole stream into `sink`. On a client-side error the call is cancelled at once (the server
/// stops producing) and that error is returned; otherwise the server's final status.
grpc::Status ReadStream(grpc::ClientContext& ctx, grpc::ClientReader<v1::SynthesizeResponse>& reader, FrameSink& sink) {
  v1::SynthesizeResponse msg;
  grpc::Status local;
  if (reader.Read(&msg)) {
    local = sink.Header(msg);
    while (local.ok() && reader.Read(&msg)) local = sink.Frame(msg);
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
  FrameSink sink(a, o, t0);
  std::unique_ptr<grpc::ClientReader<v1::SynthesizeResponse>> reader = stub->Synthesize(&ctx, req);
  grpc::Status st = ReadStream(ctx, *reader, sink);
  o.stream.duration_ms = MsSince(t0);
  return st;
}

grpc::Status WriteOutputs(const SynthArgs& a, const SynthOutcome& o) {
  const fs::path dir = a.out;
  if (grpc::Status st = WriteFileAtomically((dir / "report.json").string(), ReportJson(o).dump(2) + "\n"); !st.ok())
    return st;
  return WriteFileAtomically((dir / "trajectory.svg").string(), TrajectorySvg(o));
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
  if (h.path_remaining_m() > 0)
    std::printf("the plan ends %.2f m short of the path's end (deviation measured over what it did)\n",
                h.path_remaining_m());
  std::printf(
      "time to first frame %.1f ms, stream %.1f ms, %.2f MB received (%.0f Draco bytes per frame, error bound %.3f "
      "mm)\n",
      s.time_to_first_frame_ms, s.duration_ms, s.bytes_received / 1e6,
      s.frames_received ? double(s.draco_bytes) / s.frames_received : 0.0, 1000 * s.max_quantisation_error_m);
  std::printf("wrote %s/frame_*.%s, report.json, trajectory.svg\n", a.out.c_str(), a.format.c_str());
}

}  // namespace

int RunSynth(const ConnectionOptions& conn, const SynthArgs& a) {
  v1::SynthesizeRequest req;
  if (grpc::Status st = BuildRequest(a, &req); !st.ok()) return ReportError(st);
  if (grpc::Status st = PrepareOutput(a.out); !st.ok()) return ReportError(st);
  SynthOutcome o;
  o.dataset = a.dataset;
  o.path = req.has_path() ? &req.path() : nullptr;
  if (grpc::Status st = Stream(conn, a, req, o); !st.ok()) return ReportError(st);
  if (grpc::Status st = WriteOutputs(a, o); !st.ok()) return ReportError(st);
  PrintSummary(conn, a, o);
  return 0;
}

}  // namespace essgraph::client
