#include "frame_sink.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "client_common.h"
#include "frame_decode.h"
#include "live_plan.h"
#include "steer_geometry.h"

namespace essgraph::client {
namespace {

namespace v1 = essgraph::v1;

/// Bounds what a broken header can make the decoder allocate per frame (12 bytes per vertex).
constexpr std::uint32_t kMaxVertices = 1u << 25;

std::string MegabytesText(std::uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", double(bytes) / 1e6);
  return buf;
}

/// An essgraph::Status as the grpc::Status of the same code (the codes are gRPC's, status.h).
grpc::Status ToGrpc(const essgraph::Status& st) {
  return st.ok() ? grpc::Status::OK : Error(static_cast<grpc::StatusCode>(st.code()), st.message());
}

grpc::Status CheckHeader(const v1::Header& h) {
  if (h.encoding().encoding() == v1::FRAME_ENCODING_EDGEBREAKER)
    return DataLoss(
        "the server sent edgebreaker frames (vertex order lost); this client needs TEMPORAL_GRID or "
        "SEQUENTIAL_POINT_CLOUD");
  if ((h.frame_count() > 0 || h.live()) && h.vertex_count() == 0) return DataLoss("header: vertex_count is 0");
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

}  // namespace

FrameSink::FrameSink(std::string out_dir, OutputFormat format, SynthOutcome& outcome, Clock::time_point t0)
    : out_dir_(std::move(out_dir)), format_(format), outcome_(outcome), t0_(t0), progress_("frames") {}

grpc::Status FrameSink::Header(v1::SynthesizeResponse& msg) {
  if (!msg.has_header()) return DataLoss("the stream did not start with a header");
  outcome_.stream.bytes_received += msg.ByteSizeLong();
  outcome_.stream.time_to_header_ms = MsSince(t0_);
  header_at_ = Clock::now();
  outcome_.header = std::move(*msg.mutable_header());
  const v1::Header& h = outcome_.header;
  if (!h.dataset().empty()) outcome_.dataset = h.dataset();
  for (float v : h.root_trajectory_xz()) outcome_.trajectory_xz.push_back(v);
  outcome_.trajectory_first_index = h.root_trajectory_xz().empty() ? h.first_index() : 0;
  const int bits = static_cast<int>(h.encoding().quantization_bits());
  bits_ = bits > 0 ? bits : codec::kDefaultQuantisationBits;
  if (grpc::Status st = CheckHeader(h); !st.ok()) return st;
  if (h.frame_count() == 0 && !h.live()) return grpc::Status::OK;
  if (format_ == OutputFormat::kGlb) {
    auto w = glb::ClipWriter::Create(h.vertex_count(), Triangles(), h.fps());
    if (!w.ok()) return DataLoss("header: " + w.status().message());
    glb_.emplace(std::move(*w));
  }
  return StartDecoder(decoder_, h);
}

grpc::Status FrameSink::Next(v1::SynthesizeResponse& msg) {
  switch (msg.payload_case()) {
    case v1::SynthesizeResponse::kFrame:
      return Frame(msg.frame(), msg.ByteSizeLong());
    case v1::SynthesizeResponse::kHeader:
      return DataLoss("a second header after " + std::to_string(received()) + " frames");
    case v1::SynthesizeResponse::kPlanUpdate:
      outcome_.stream.bytes_received += msg.ByteSizeLong();
      if (!live()) return grpc::Status::OK;  // only live streams have them; a stray one changes nothing
      ++outcome_.plan_updates;
      if (msg.plan_update().complete()) outcome_.plan_complete = true;
      return ApplyPlanUpdate(msg.plan_update(), &outcome_.header);
    default:  // steer (the caller's), no payload, or one this client does not know: skipped
      outcome_.stream.bytes_received += msg.ByteSizeLong();
      return grpc::Status::OK;
  }
}

grpc::Status FrameSink::Frame(const v1::Frame& f, std::size_t message_bytes) {
  if (received() == 0) outcome_.stream.time_to_first_frame_ms = MsSince(t0_);
  if (grpc::Status st = CheckIndex(f.index()); !st.ok()) return st;
  if (grpc::Status st = Decode(f); !st.ok()) return st;
  if (glb_) {
    if (grpc::Status st = ToGrpc(glb_->AddFrame(xyz_)); !st.ok()) return st;
  } else if (grpc::Status st = WriteFrame(out_dir_, f.index(), format_, xyz_, Triangles()); !st.ok()) {
    return st;
  }
  outcome_.stream.bytes_received += message_bytes;
  outcome_.stream.draco_bytes += f.draco().size();
  ++outcome_.stream.frames_received;
  last_index_ = f.index();
  const std::uint32_t total = live() ? outcome_.header.planned_frames() : outcome_.header.frame_count();
  progress_.update(received(), total, -1, MegabytesText(outcome_.stream.bytes_received));
  return grpc::Status::OK;
}

grpc::Status FrameSink::Finish() {
  progress_.finish();
  outcome_.stream.frames_ms =
      header_at_ ? std::chrono::duration<double, std::milli>(Clock::now() - *header_at_).count() : 0;
  if (!header_at_) return DataLoss("the stream ended without a header");
  v1::Header& h = outcome_.header;
  if (!live()) {
    if (received() != h.frame_count())
      return DataLoss("received " + std::to_string(received()) + " frames, the header announced " +
                      std::to_string(h.frame_count()));
    return WriteGlb();
  }
  if (received() != h.planned_frames())
    return DataLoss("the live stream ended after " + std::to_string(received()) + " frames, its plan has " +
                    std::to_string(h.planned_frames()));
  FinishLivePlan(received(), &h);
  outcome_.trajectory_xz.clear();
  outcome_.trajectory_first_index = 0;
  if (!h.root_trajectory_xz().empty())
    outcome_.trajectory_xz.assign(h.root_trajectory_xz().begin(), h.root_trajectory_xz().end());
  else
    outcome_.trajectory_xz = centroids_xz_;
  return WriteGlb();
}

grpc::Status FrameSink::WriteGlb() {
  if (!glb_ || glb_->frames() == 0) return grpc::Status::OK;
  auto bytes = glb_->Finish();
  if (!bytes.ok()) return ToGrpc(bytes.status());
  const std::string path = (std::filesystem::path(out_dir_) / glb::kClipFileName).string();
  if (grpc::Status st = WriteFileAtomically(path, *bytes); !st.ok()) return st;
  outcome_.glb = glb::FiguresJson(glb_->figures(), glb_->options(), glb::kClipFileName);
  return grpc::Status::OK;
}

std::uint32_t FrameSink::Expected() const { return outcome_.header.first_index() + received(); }

grpc::Status FrameSink::CheckIndex(std::uint32_t index) const {
  const v1::Header& h = outcome_.header;
  if (!live() && received() >= h.frame_count())
    return DataLoss("frame index " + std::to_string(index) + " beyond the " + std::to_string(h.frame_count()) +
                    " frames the header announced");
  if (index != Expected())
    return DataLoss("frame index " + std::to_string(index) + ", expected " + std::to_string(Expected()) +
                    " (indices must be consecutive)");
  if (live() && index >= h.planned_frames())
    return DataLoss("frame index " + std::to_string(index) + " before its plan (planned_frames " +
                    std::to_string(h.planned_frames()) + ")");
  return grpc::Status::OK;
}

grpc::Status FrameSink::Decode(const v1::Frame& f) {
  if (grpc::Status st = DecodeFrame(decoder_, f, &xyz_); !st.ok()) return st;
  outcome_.stream.max_quantisation_error_m =
      std::max(outcome_.stream.max_quantisation_error_m, decoder_.ErrorBound(bits_));
  if (f.has_placement()) ApplyPlacement(f.placement(), xyz_);
  if (live()) {
    const FloorPoint c = Centroid(xyz_);
    centroids_xz_.push_back(c.x);
    centroids_xz_.push_back(c.z);
  } else if (outcome_.header.root_trajectory_xz().empty()) {
    const FloorPoint c = Centroid(xyz_);
    outcome_.trajectory_xz.push_back(c.x);
    outcome_.trajectory_xz.push_back(c.z);
  }
  return grpc::Status::OK;
}

std::span<const std::uint32_t> FrameSink::Triangles() const {
  return {outcome_.header.triangles().data(), static_cast<std::size_t>(outcome_.header.triangles().size())};
}

}  // namespace essgraph::client
