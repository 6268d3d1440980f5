// The receiving end of a Synthesize or Drive stream in essgraph-client (synth, drive): checks the
// stream (header first, consecutive indices; not live: the announced frame count; live: frames only
// of decided indices and, at the end, exactly the plan's frames), decodes (either encoding,
// frame_decode.h) and places every frame, writes it (obj / ply: a file per frame as it arrives; glb: into
// a glb::ClipWriter, clip.glb once the stream has ended whole), and keeps the plan (a live stream's
// PlanUpdates applied, live_plan.h) for report.json.
#pragma once

#include <grpcpp/support/status.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/base/progress.h"
#include "essgraph/v1/essgraph.pb.h"
#include "frame_output.h"
#include "glb_writer.h"
#include "synth_report.h"

namespace essgraph::client {

/// Per-stream state of the frame loop; fills `outcome` (which must outlive it).
class FrameSink {
 public:
  using Clock = std::chrono::steady_clock;

  /// Frames go to `out_dir` as `format`; `t0` is when the call started.
  FrameSink(std::string out_dir, OutputFormat format, SynthOutcome& outcome, Clock::time_point t0);

  /// The first message: must be the header.
  grpc::Status Header(essgraph::v1::SynthesizeResponse& msg);

  /// Every later message: a frame is checked, decoded, placed and written; a plan update (live) is
  /// applied to the plan; a steer result, a message without payload or with a payload this client does
  /// not know is skipped (the caller reads steer results itself). A second header is DATA_LOSS.
  grpc::Status Next(essgraph::v1::SynthesizeResponse& msg);

  /// After a clean end of stream: not live, every announced frame arrived; live, every planned frame.
  /// Then the outcome's header holds the final plan and its trajectory_xz the root trajectory, and with
  /// glb, clip.glb is written (when any frame arrived) and the outcome's glb figures are set.
  grpc::Status Finish();

  bool live() const { return outcome_.header.live(); }
  /// The header as received, with a live stream's plan updates applied so far.
  const essgraph::v1::Header& plan() const { return outcome_.header; }
  std::uint32_t received() const { return outcome_.stream.frames_received; }
  /// World positions of the last frame received (#V by 3, row-major).
  std::span<const float> world() const { return xyz_; }
  /// Output index of the last frame received (absent before the first).
  std::optional<std::uint32_t> last_index() const { return last_index_; }

 private:
  grpc::Status Frame(const essgraph::v1::Frame& f, std::size_t message_bytes);
  grpc::Status CheckIndex(std::uint32_t index) const;
  grpc::Status Decode(const essgraph::v1::Frame& f);
  std::span<const std::uint32_t> Triangles() const;
  std::uint32_t Expected() const;
  grpc::Status WriteGlb();

  std::string out_dir_;
  OutputFormat format_;
  SynthOutcome& outcome_;
  Clock::time_point t0_;
  std::optional<Clock::time_point> header_at_;
  std::optional<std::uint32_t> last_index_;
  int bits_ = codec::kDefaultQuantisationBits;
  codec::FrameStreamDecoder decoder_;
  std::vector<float> xyz_;
  std::vector<double> centroids_xz_;  ///< live streams: roots of the decoded frames, in case the plan has none
  Progress progress_;
  std::optional<glb::ClipWriter> glb_;  ///< --format glb, from the header on
};

}  // namespace essgraph::client
