// essgraph-client drive: a live, steered stream (the Drive RPC). Opens it with `start` (the --path file,
// as synth sends it), plays the script's commands (drive_script.h) when the frames received reach their
// stream time, and writes what synth writes (frames, report.json with the plan as finally streamed,
// trajectory.svg) plus, in report.json, "steers" (one entry per script command) and "continuity" (the
// steps at every takeover against the stream's ordinary steps, continuity.h). Exit 1 when the stream
// fails or a takeover breaks continuity.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "client_common.h"
#include "commands.h"
#include "continuity.h"
#include "drive_script.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "frame_sink.h"
#include "steer_geometry.h"
#include "synth_common.h"

namespace essgraph::client {
namespace {

namespace v1 = essgraph::v1;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

/// What happened to one command of the script.
struct SteerRecord {
  bool sent = false, answered = false, accepted = false;
  double sent_at_stream_s = 0;  ///< stream time when it was sent
  Clock::time_point sent_at;
  std::uint32_t takes_over_at = 0;
  int code = 0;
  std::string message;
  double search_ms = 0;
  std::optional<double> steer_ms;  ///< sent -> first frame with index >= takes_over_at
};

const char* CommandKind(const v1::DriveRequest& r) {
  switch (r.command_case()) {
    case v1::DriveRequest::kPath:
      return "path";
    case v1::DriveRequest::kBehaviour:
      return "behaviour";
    case v1::DriveRequest::kPoses:
      return "poses";
    case v1::DriveRequest::kStop:
      return "stop";
    default:
      return "start";
  }
}

/// The heading of a path's first segment (radians, as CharacterFrame::yaw), 0 when it has none.
CharacterFrame PathStart(const v1::PathConstraint& p) {
  CharacterFrame f;
  const auto& xyz = p.points_xyz();
  if (xyz.size() < 3) return f;
  f.x = xyz[0];
  f.z = xyz[2];
  for (int i = 3; i + 2 < xyz.size(); i += 3)
    if (std::hypot(xyz[i] - xyz[0], xyz[i + 2] - xyz[2]) > 1e-6) {
      f.yaw = std::atan2(xyz[i] - xyz[0], xyz[i + 2] - xyz[2]);
      break;
    }
  return f;
}

class DriveSession {
 public:
  DriveSession(const DriveArgs& a, const v1::SynthesizeRequest& start, std::vector<ScriptCommand> script)
      : args_(a),
        start_(start),
        script_(std::move(script)),
        steers_(script_.size()),
        heading_(PathStart(start.path())) {}

  grpc::Status Run(const ConnectionOptions& conn, SynthOutcome& o) {
    auto stub = v1::EssGraph::NewStub(MakeChannel(conn));
    grpc::ClientContext ctx;
    SetDeadline(ctx, conn);
    ctx.AddMetadata(kDatasetHeader, start_.dataset());
    const Clock::time_point t0 = Clock::now();
    FrameSink sink(args_.synth.out, ParseOutputFormat(args_.synth.format), o, t0);
    auto stream = stub->Drive(&ctx);
    grpc::Status st = Play(*stream, sink);
    if (!st.ok()) {
      ctx.TryCancel();
      (void)stream->Finish();
    } else if (grpc::Status fin = stream->Finish(); !fin.ok()) {
      st = fin;
    } else {
      st = sink.Finish();
    }
    o.stream.duration_ms = MsSince(t0);
    return st;
  }

  /// "steers": one object per script command.
  json SteersJson() const {
    json out = json::array();
    for (std::size_t i = 0; i < script_.size(); ++i) {
      const SteerRecord& s = steers_[i];
      out.push_back({{"command_id", i},
                     {"kind", CommandKind(script_[i].request)},
                     {"at_s", script_[i].at_s},
                     {"sent", s.sent},
                     {"sent_at_s", s.sent ? json(s.sent_at_stream_s) : json(nullptr)},
                     {"answered", s.answered},
                     {"accepted", s.accepted},
                     {"takes_over_at", s.accepted ? json(s.takes_over_at) : json(nullptr)},
                     {"code", s.code},
                     {"code_name", StatusCodeName(static_cast<grpc::StatusCode>(s.code))},
                     {"message", s.message},
                     {"steer_ms", s.steer_ms ? json(*s.steer_ms) : json(nullptr)},
                     {"search_ms", s.search_ms}});
    }
    return out;
  }

  ContinuityReport Continuity() const { return continuity_.Evaluate(); }
  const std::vector<SteerRecord>& steers() const { return steers_; }

 private:
  using Stream = grpc::ClientReaderWriter<v1::DriveRequest, v1::SynthesizeResponse>;

  grpc::Status Play(Stream& stream, FrameSink& sink) {
    v1::DriveRequest first;
    *first.mutable_start() = start_;
    first.mutable_start()->set_live(true);
    if (!stream.Write(first)) return grpc::Status::OK;  // the stream's status says why
    v1::SynthesizeResponse msg;
    if (!stream.Read(&msg)) return grpc::Status::OK;
    if (grpc::Status st = sink.Header(msg); !st.ok()) return st;
    fps_ = sink.plan().fps();
    if (!sink.live()) return DataLoss("the Drive stream's header is not live");
    if (!(fps_ > 0)) return DataLoss("header: fps is not positive");
    SendDue(stream, 0);
    while (stream.Read(&msg)) {
      if (msg.has_steer())
        if (grpc::Status st = OnSteer(msg.steer(), sink); !st.ok()) return st;
      const bool frame = msg.has_frame();
      if (grpc::Status st = sink.Next(msg); !st.ok()) return st;
      if (!frame) continue;
      const std::uint32_t index = *sink.last_index();
      roots_.Add(Centroid(sink.world()));
      continuity_.AddFrame(index, sink.world());
      const Clock::time_point now = Clock::now();
      for (SteerRecord& s : steers_)
        if (s.accepted && !s.steer_ms && index >= s.takes_over_at)
          s.steer_ms = std::chrono::duration<double, std::milli>(now - s.sent_at).count();
      SendDue(stream, (index + 1) / fps_);
    }
    return grpc::Status::OK;
  }

  grpc::Status OnSteer(const v1::SteerResult& r, const FrameSink& sink) {
    if (r.command_id() >= steers_.size() || !steers_[r.command_id()].sent)
      return DataLoss("a steer result for command " + std::to_string(r.command_id()) + ", which was not sent");
    SteerRecord& s = steers_[r.command_id()];
    if (s.answered) return DataLoss("a second steer result for command " + std::to_string(r.command_id()));
    s.answered = true;
    s.accepted = r.accepted();
    s.takes_over_at = r.takes_over_at();
    s.code = r.code();
    s.message = r.message();
    s.search_ms = r.search_ms();
    if (!s.accepted) return grpc::Status::OK;
    continuity_.MarkTakeover(r.takes_over_at());
    if (sink.last_index() && *sink.last_index() >= r.takes_over_at())  // its frame is already here
      s.steer_ms = MsSince(s.sent_at);
    return grpc::Status::OK;
  }

  /// Sends every command whose time has come (stream time `now_s`); half-closes after the last one.
  void SendDue(Stream& stream, double now_s) {
    while (next_ < script_.size() && script_[next_].at_s <= now_s + 1e-9) {
      v1::DriveRequest req = script_[next_].request;
      if (script_[next_].relative && req.has_path()) ToWorld(req.mutable_path());
      SteerRecord& s = steers_[next_];
      s.sent_at = Clock::now();
      s.sent_at_stream_s = now_s;
      if (!stream.Write(req)) {  // the stream is over: this and later commands stay unsent
        next_ = script_.size();
        return;
      }
      s.sent = true;
      ++next_;
      if (next_ == script_.size()) stream.WritesDone();
    }
  }

  /// A relative path's points into world points: the character's frame at the last frame received (no
  /// frame yet: the opening path's first point and direction).
  void ToWorld(v1::PathConstraint* path) {
    if (!roots_.empty()) {
      const std::vector<FloorPoint> roots = roots_.Points();
      heading_ = FrameFromRoots(roots, heading_.yaw);
    }
    LocalToWorld(heading_, std::span<double>(path->mutable_points_xyz()->mutable_data(), path->points_xyz_size()));
  }

  const DriveArgs& args_;
  const v1::SynthesizeRequest& start_;
  std::vector<ScriptCommand> script_;
  std::vector<SteerRecord> steers_;
  std::size_t next_ = 0;
  double fps_ = 0;
  RootHistory roots_;
  CharacterFrame heading_;  ///< the last character frame computed (its yaw is the fallback heading)
  ContinuityTracker continuity_;
};

void PrintSteers(const DriveSession& d, const ContinuityReport& c) {
  std::uint32_t sent = 0, accepted = 0;
  for (const SteerRecord& s : d.steers()) sent += s.sent, accepted += s.accepted;
  std::printf("steering: %zu commands, %u sent, %u accepted", d.steers().size(), sent, accepted);
  for (std::size_t i = 0; i < d.steers().size(); ++i) {
    const SteerRecord& s = d.steers()[i];
    if (s.sent && !s.accepted && s.answered)
      std::printf("; command %zu refused: %s: %s", i, StatusCodeName(static_cast<grpc::StatusCode>(s.code)),
                  s.message.c_str());
  }
  std::printf(
      "\ncontinuity: %zu takeovers, root step max %.3f m at a takeover (bound %.3f m), vertex step max %.3f m "
      "(bound %.3f m): %s\n",
      c.takeovers.size(), c.max_root_step_at_takeover_m, c.root_bound_m, c.max_vertex_step_at_takeover_m,
      c.vertex_bound_m, c.ok() ? "continuous" : "BROKEN");
}

}  // namespace

int RunDrive(const ConnectionOptions& conn, const DriveArgs& a) {
  SynthArgs s = a.synth;
  s.live = true;
  v1::SynthesizeRequest req;
  if (grpc::Status st = BuildSynthRequest(s, &req); !st.ok()) return ReportError(st);
  std::vector<ScriptCommand> script;
  if (grpc::Status st = LoadDriveScript(a.script_file, &script); !st.ok()) return ReportError(st);
  if (grpc::Status st = PrepareOutput(s.out); !st.ok()) return ReportError(st);
  SynthOutcome o;
  o.dataset = s.dataset;
  o.path = &req.path();
  DriveSession session(a, req, std::move(script));
  if (grpc::Status st = session.Run(conn, o); !st.ok()) return ReportError(st);
  const ContinuityReport c = session.Continuity();
  const json extra = {{"script", a.script_file}, {"steers", session.SteersJson()}, {"continuity", ContinuityJson(c)}};
  if (grpc::Status st = WriteOutputs(s.out, o, extra); !st.ok()) return ReportError(st);
  PrintSummary(conn, s, o);
  PrintSteers(session, c);
  if (!c.ok())
    return ReportError(DataLoss(std::to_string(c.failures) + " takeover(s) broke continuity (see " + s.out +
                                "/report.json \"continuity\")"));
  return 0;
}

}  // namespace essgraph::client
