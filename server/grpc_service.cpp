#include "grpc_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <deque>
#include <fstream>
#include <optional>
#include <type_traits>

#include "essgraph/data/dataset_file.h"

namespace essgraph::server {

grpc::Status ToGrpc(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return {static_cast<grpc::StatusCode>(static_cast<int>(s.code())), s.message()};
}

std::uint64_t ResidentMemoryBytes() {
  std::ifstream in("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  in >> size >> resident;
  return resident * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

namespace {

void FillInfo(const DatasetSnapshot& s, v1::DatasetInfo* info) {
  const Dataset& ds = *s.dataset;
  info->set_name(s.name);
  info->set_source(s.source);
  info->set_vertex_count(ds.num_vertices());
  info->set_triangle_count(ds.topology.num_triangles());
  info->set_frame_count(ds.num_frames());
  info->set_content_hash(s.ready ? s.ready->content_hash : DatasetContentHash(ds));
  std::uint32_t first = 0;
  for (const Clip& c : ds.clips) {
    auto* ci = info->add_clips();
    ci->set_name(c.name);
    ci->set_frames(c.num_frames);
    ci->set_fps(c.fps);
    ci->set_cyclic(c.cyclic);
    ci->set_duration_s(c.duration_s());
    ci->set_first_frame(first);
    double path = 0;
    for (std::uint32_t f = 1; f < c.num_frames; ++f) {
      const Eigen::Vector3d a = FrameCentroid(c.frame(f - 1)), b = FrameCentroid(c.frame(f));
      path += Eigen::Vector2d(b.x() - a.x(), b.z() - a.z()).norm();
    }
    ci->set_root_path_m(path);
    first += c.num_frames;
    for (const auto& l : c.labels) ci->add_labels(l);
  }
  const auto [lo, hi] = BoundingBox(ds);
  auto* bb = info->mutable_bbox();
  bb->mutable_min()->set_x(lo.x());
  bb->mutable_min()->set_y(lo.y());
  bb->mutable_min()->set_z(lo.z());
  bb->mutable_max()->set_x(hi.x());
  bb->mutable_max()->set_y(hi.y());
  bb->mutable_max()->set_z(hi.z());
  auto* gs = info->mutable_graph_status();
  gs->set_state(s.state == GraphState::kReady    ? v1::GRAPH_STATE_READY
                : s.state == GraphState::kFailed ? v1::GRAPH_STATE_FAILED
                                                 : v1::GRAPH_STATE_BUILDING);
  gs->set_progress(s.progress);
  gs->set_message(s.message);
}

void FillStats(const GraphStats& g, v1::GraphStats* o) {
  o->set_nodes(g.nodes);
  o->set_edges(g.edges);
  o->set_edge_fraction(g.edge_fraction);
  o->set_edges_per_node(g.edges_per_node);
  o->set_original_edges(g.original_edges);
  o->set_transition_edges(g.transition_edges);
  o->set_reachable_fraction(g.reachable_fraction);
  o->set_mean_path_cost(g.mean_path_cost);
  o->set_max_path_cost(g.max_path_cost);
  o->set_scc_count(g.scc_count);
  o->set_largest_scc(g.largest_scc);
  o->set_build_seconds(g.build_seconds);
}

}  // namespace

template <typename M>
bool ParseMessage(const grpc::ByteBuffer& bytes, M* m) {
  grpc::ByteBuffer copy(bytes);  // Deserialize consumes its buffer; the copy shares the slices
  return grpc::SerializationTraits<M>::Deserialize(&copy, m).ok();
}

template <typename M>
grpc::ByteBuffer SerializeMessage(const M& m) {
  grpc::ByteBuffer bb;
  bool own = false;
  grpc::SerializationTraits<M>::Serialize(m, &bb, &own);
  return bb;
}

Status NotParsed(const char* method, const char* message, std::size_t bytes) {
  spdlog::warn("{}: request of {} bytes does not parse as {}", method, bytes, message);
  return InvalidArgumentError(std::string("request does not parse as ") + message + " (" + std::to_string(bytes) +
                              " bytes)");
}

/// One Synthesize or Drive stream: a header, then frames (live streams: plan updates and steer results
/// between them), one write in flight (the next message is made only when the previous write completed,
/// so a slow client never makes the server buffer). Planning runs on the plan pool, one job of a stream
/// at a time; frames are encoded on whichever thread finds one ready; Drive streams are paced at their
/// frame rate by the service's ticker. The reactor deletes itself once gRPC is done with it and no pool
/// job or ticker callback of it is pending.
template <typename Base>
class StreamReactor : public Base {
 public:
  static constexpr bool kDrive = std::is_same_v<Base, grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>>;
  static constexpr const char* kMethod = kDrive ? "Drive" : "Synthesize";
  using Clock = std::chrono::steady_clock;

  StreamReactor(EssGraphService* svc, grpc::CallbackServerContext* ctx) : svc_(svc), ctx_(ctx), t0_(Clock::now()) {
    ++svc_->streams_total_;
    const std::uint32_t open = ++svc_->open_streams_;
    counted_ = true;
    if (!svc_->accepting_ || svc_->draining_) {
      Fail(UnavailableError("server is shutting down"));
    } else if (open > svc_->opt_.max_streams) {
      Fail(ResourceExhaustedError("too many concurrent streams (" + std::to_string(svc_->opt_.max_streams) + ")"));
    } else if (StatusOr<const TokenGrant*> g = svc_->Authorize(ctx, std::nullopt); !g.ok()) {
      Fail(g.status());  // before the request is parsed: a caller without a token gets nothing of the service
    } else {
      client_ = *g ? (*g)->name : "";
      admitted_ = true;
    }
  }

  /// Synthesize: the request arrived with the call.
  void StartSynthesize(const grpc::ByteBuffer* bytes) {
    if (!admitted_) return;
    v1::SynthesizeRequest req;
    if (!ParseMessage(*bytes, &req))
      return Fail(NotParsed("Synthesize", "essgraph.v1.SynthesizeRequest", Size(*bytes)));
    Open(std::move(req), SessionMode{req.live(), false});
  }

  /// Drive: the first message is read, then commands until the client half-closes.
  void StartDrive() {
    if (!admitted_) return;
    reading_ = true;
    this->StartRead(&read_buf_);
  }

  /// Drive: a message read (DriveReactor::OnReadDone).
  void ReadDone(bool ok) {
    if constexpr (kDrive) {
      if (!ok) {  // the client half-closed (or went away): the stream plays out its plan
        std::lock_guard<std::mutex> lock(mu_);
        reading_ = false;
        return;
      }
      v1::DriveRequest cmd;
      const bool parsed = ParseMessage(read_buf_, &cmd);
      if (!opened_) {
        opened_ = true;
        if (!parsed) return Fail(NotParsed("Drive", "essgraph.v1.DriveRequest", Size(read_buf_)));
        if (!cmd.has_start()) return Fail(InvalidArgumentError("Drive: the first message must be 'start'"));
        this->StartRead(&read_buf_);
        return Open(std::move(*cmd.mutable_start()), SessionMode{true, true});
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (!parsed) {
          v1::SynthesizeResponse r;
          r.mutable_steer()->set_code(static_cast<int>(StatusCode::kInvalidArgument));
          r.mutable_steer()->set_message("command does not parse as essgraph.v1.DriveRequest");
          pending_.push_back(std::move(r));
        } else {
          commands_.push_back({std::move(cmd), Clock::now()});
        }
        MaybeScheduleLocked();
      }
      this->StartRead(&read_buf_);
      Pump();
    }
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      write_in_flight_ = false;
      if (!ok) SetEndLocked(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"), StatusCode::kCancelled);
    }
    Pump();
  }

  void OnCancel() override {
    cancelled_ = true;
    Pump();
  }

  void OnDone() override {
    if (counted_.exchange(false)) --svc_->open_streams_;
    svc_->metrics_.Finished(kMethod, code_);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0_).count();
    spdlog::info(
        "{} dataset={} constraint={} frames={} bytes={} ttff_ms={:.1f} duration_ms={:.1f} queue_ms={:.1f} "
        "plan_ms={:.1f} steers={}{}{} status={}{}{}",
        kMethod, dataset_, constraint_size_, frames_, bytes_, ttff_ms_, ms, queue_ms_, plan_ms_, steers_,
        client_.empty() ? "" : " client=", client_, StatusCodeName(code_),
        message_.empty() ? "" : " message=", message_);
    std::unique_lock<std::mutex> lock(mu_);
    grpc_done_ = true;
    if (refs_ == 0) {
      lock.unlock();
      delete this;
    }
  }

 private:
  struct Command {
    v1::DriveRequest cmd;
    Clock::time_point arrived;
  };
  static std::size_t Size(const grpc::ByteBuffer& b) { return b.Length(); }

  void Open(v1::SynthesizeRequest req, SessionMode mode) {
    dataset_ = req.dataset();
    // A routing header that names another dataset would have sent the call to the wrong replicas.
    const auto& md = ctx_->client_metadata();
    if (auto it = md.find(kDatasetHeader); it != md.end()) {
      ++svc_->dataset_header_streams_;
      if (std::string_view(it->second.data(), it->second.size()) != req.dataset())
        return Fail(InvalidArgumentError(std::string(kDatasetHeader) + " header '" +
                                         std::string(it->second.data(), it->second.size()) +
                                         "' differs from the request's dataset '" + req.dataset() + "'"));
    }
    if (StatusOr<const TokenGrant*> g = svc_->Authorize(ctx_, req.dataset()); !g.ok()) return Fail(g.status());
    auto ready = svc_->registry_.Ready(req.dataset());
    if (!ready.ok()) return Fail(ready.status());
    // The plan search runs on the plan pool, never on this (callback) thread: the threads that write
    // every stream's frames stay free while plans are searched. First horizons are needed now.
    std::lock_guard<std::mutex> lock(mu_);
    planning_ = true;
    ++refs_;
    svc_->plans_pool_.Submit(
        [this, req = std::move(req), mode, ds = std::move(*ready)]() mutable { Plan(std::move(ds), req, mode); }, t0_);
  }

  /// On a plan-pool thread: plan (live: the first horizon), then queue the header.
  void Plan(std::shared_ptr<const ServingDataset> ds, const v1::SynthesizeRequest& req, SessionMode mode) {
    const auto started = Clock::now();
    queue_ms_ = std::chrono::duration<double, std::milli>(started - t0_).count();
    StatusOr<std::unique_ptr<SynthSession>> session = InternalError("not planned");
    if (cancelled_ || svc_->draining_) {
      session = CancelledError("stream cancelled before planning");
    } else {
      try {
        session = SynthSession::Create(std::move(ds), req, &svc_->cache_, svc_->opt_.limits, &svc_->plans_, &cancelled_,
                                       mode);
      } catch (const std::exception& e) {
        session = InternalError(std::string("planning failed: ") + e.what());
      }
    }
    plan_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
    svc_->metrics_.PlanJob("first", queue_ms_ / 1e3, plan_ms_ / 1e3);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!session.ok()) {
        SetEndLocked(ToGrpc(session.status()), session.status().code());
      } else {
        session_ = std::move(*session);
        constraint_size_ = session_->constraint_size();
        v1::SynthesizeResponse r;
        *r.mutable_header() = session_->header();
        pending_.push_back(std::move(r));
        if (!session_->live() || session_->complete()) {
          // Whole plans: a Drive stream still gets an update saying so.
          if (kDrive) {
            v1::SynthesizeResponse u;
            u.mutable_plan_update()->set_planned_frames(session_->header().planned_frames());
            u.mutable_plan_update()->set_complete(true);
            pending_.push_back(std::move(u));
          }
        }
      }
    }
    JobDone();
  }

  /// On a plan-pool thread: the next horizon of a live plan.
  void PlanMore(Clock::time_point submitted) {
    const auto started = Clock::now();
    StatusOr<v1::PlanUpdate> u = InternalError("no plan");
    try {
      u = session_->PlanMore();
    } catch (const std::exception& e) {
      u = InternalError(std::string("planning failed: ") + e.what());
    }
    svc_->metrics_.PlanJob("more", std::chrono::duration<double>(started - submitted).count(),
                           std::chrono::duration<double>(Clock::now() - started).count());
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!u.ok()) {
        SetEndLocked(ToGrpc(u.status()), u.status().code());
      } else {
        QueueUpdateLocked(std::move(*u));
      }
    }
    JobDone();
  }

  /// On a plan-pool thread: a Drive command.
  void Steer(Command c) {
    const auto started = Clock::now();
    v1::PlanUpdate update;
    StatusOr<SteerOutcome> out = InternalError("no steer");
    try {
      out = session_->Steer(c.cmd, svc_->opt_.steer_margin_frames, &update);
    } catch (const std::exception& e) {
      out = InternalError(std::string("steering failed: ") + e.what());
    }
    svc_->metrics_.PlanJob("steer", std::chrono::duration<double>(started - c.arrived).count(),
                           std::chrono::duration<double>(Clock::now() - started).count());
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++steers_;
      v1::SynthesizeResponse r;
      v1::SteerResult* sr = r.mutable_steer();
      sr->set_command_id(c.cmd.command_id());
      sr->set_search_ms(std::chrono::duration<double, std::milli>(Clock::now() - c.arrived).count());
      if (out.ok()) {
        sr->set_accepted(true);
        sr->set_takes_over_at(out->takes_over_at);
        pending_.push_back(std::move(r));
        QueueUpdateLocked(std::move(update));
      } else {
        sr->set_code(static_cast<int>(out.status().code()));
        sr->set_message(out.status().message());
        pending_.push_back(std::move(r));
      }
    }
    JobDone();
  }

  /// The end of a pool job: the stream's next job may start, and writing what the job queued goes to
  /// the ticker (Kick); then the job's reference goes.
  void JobDone() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      planning_ = false;
      MaybeScheduleLocked();
    }
    Kick();
    ReleaseRef();
  }

  /// Pumps on a ticker thread, not this plan-pool one: writing a header (tens of KB of topology) and
  /// making the next frame would otherwise hold a plan thread that the next stream's first horizon needs.
  void Kick() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++refs_;
    }
    svc_->ticker_.At(Clock::now(), [this] {
      Pump();
      ReleaseRef();
    });
  }

  void QueueUpdateLocked(v1::PlanUpdate u) {
    const std::uint32_t frames = u.planned_frames();
    v1::SynthesizeResponse r;
    *r.mutable_plan_update() = std::move(u);
    pending_.push_back(std::move(r));
    session_->Release(frames);  // after the update is queued: it goes out before the frames it describes
  }

  /// Starts the stream's next pool job if it has none: a waiting command first, else the next horizon
  /// when the frames decided ahead run low (needed by the time the reader gets there at the frame rate).
  void MaybeScheduleLocked() {
    if (planning_ || !session_ || finished_ || grpc_done_) return;
    if (!commands_.empty()) {
      Command c = std::move(commands_.front());
      commands_.pop_front();
      planning_ = true;
      ++refs_;
      svc_->plans_pool_.Submit([this, c = std::move(c)]() mutable { Steer(std::move(c)); }, c.arrived);
      return;
    }
    if (!session_->live() || session_->complete()) return;
    const std::uint32_t ahead = session_->frames_ahead();
    if (ahead >= svc_->opt_.plan_ahead_frames) return;
    // Needed when a reader at the frame rate gets to the end of the decided frames (a reader with a
    // large window has the frames sent long before it shows them), a fifth of a second early.
    const double fps = std::max(1.0, session_->header().fps());
    const double decided_s = double(session_->next_index() + ahead) / fps - 0.2;
    const auto need = frames_ == 0
                          ? Clock::now()
                          : first_frame_at_ + std::chrono::microseconds(static_cast<long long>(1e6 * decided_s));
    planning_ = true;
    ++refs_;
    svc_->plans_pool_.Submit([this, submitted = Clock::now()] { PlanMore(submitted); }, need);
  }

  void SetEndLocked(const grpc::Status& g, StatusCode code) {
    if (end_) return;
    end_.emplace(g);
    code_ = code;
    if (!g.ok()) message_ = g.error_message();
  }

  /// Sends what is next, if nothing is in flight: queued messages first (header, updates, steer
  /// results), then a frame if one is released, else the end of the stream when there is one.
  void Pump() {
    std::unique_lock<std::mutex> lock(mu_);
    if (finished_ || write_in_flight_ || grpc_done_) return;
    if ((cancelled_ || svc_->draining_) && !end_)
      SetEndLocked(grpc::Status(grpc::StatusCode::CANCELLED, "stream cancelled"), StatusCode::kCancelled);
    if (end_) return FinishLocked(lock);
    if (!pending_.empty()) {
      out_ = SerializeMessage(pending_.front());
      pending_.pop_front();
      write_in_flight_ = true;
      lock.unlock();
      this->StartWrite(&out_);
      return;
    }
    if (!session_) return;  // still planning
    if (session_->done()) {
      // A Drive stream that still reads commands ends only when its plan is complete and sent, with no
      // command waiting (a command in flight may extend it).
      if (planning_ || !commands_.empty()) return;
      SetEndLocked(grpc::Status::OK, StatusCode::kOk);
      return FinishLocked(lock);
    }
    if (!session_->frame_ready()) {
      MaybeScheduleLocked();
      return;  // the planner pumps when it commits
    }
    if constexpr (kDrive) {
      // Paced: frame i is made (and sent) when it is due, lead frames before i / fps after the first, not
      // earlier, so that a command takes over at the very next frame.
      if (tick_pending_) return;
      if (frames_ > 0) {
        const double fps = std::max(1.0, session_->header().fps());
        const double at = (double(session_->next_index()) - double(svc_->opt_.drive_lead_frames)) / fps;
        const auto due = first_frame_at_ + std::chrono::microseconds(static_cast<long long>(1e6 * std::max(0.0, at)));
        if (due > Clock::now() + std::chrono::microseconds(500)) {
          tick_pending_ = true;
          ++refs_;
          lock.unlock();
          svc_->ticker_.At(due, [this] {
            {
              std::lock_guard<std::mutex> l(mu_);
              tick_pending_ = false;
            }
            Pump();
            ReleaseRef();
          });
          return;
        }
      }
    }
    write_in_flight_ = true;
    lock.unlock();
    StatusOr<v1::Frame> f = InternalError("no frame");
    try {
      f = session_->Next();
    } catch (const std::exception& e) {
      f = InternalError(std::string("synthesis failed: ") + e.what());
    }
    lock.lock();
    if (!f.ok()) {
      write_in_flight_ = false;
      SetEndLocked(ToGrpc(f.status()), f.status().code());
      return FinishLocked(lock);
    }
    const auto now = Clock::now();
    if (frames_ == 0) {
      ttff_ms_ = std::chrono::duration<double, std::milli>(now - t0_).count();
      first_frame_at_ = now;
      svc_->metrics_.FirstFrame(kMethod, ttff_ms_ / 1e3);
    }
    svc_->metrics_.FrameSent(kMethod, f->draco().size(),
                             frames_ == 0 ? -1.0 : std::chrono::duration<double>(now - last_frame_at_).count());
    last_frame_at_ = now;
    ++frames_;
    bytes_ += f->draco().size();
    ++svc_->frames_total_;
    svc_->bytes_total_ += f->draco().size();
    v1::SynthesizeResponse msg;
    *msg.mutable_frame() = std::move(*f);
    out_ = SerializeMessage(msg);
    MaybeScheduleLocked();
    lock.unlock();
    this->StartWrite(&out_);
  }

  /// Under mu_ (released here): frees the stream's slot, then sends the final status. The slot goes
  /// first so that a client that starts its next stream when it sees the end is never over the cap.
  void FinishLocked(std::unique_lock<std::mutex>& lock) {
    if (finished_) return;
    finished_ = true;
    const grpc::Status st = *end_;
    lock.unlock();
    if (counted_.exchange(false)) --svc_->open_streams_;
    this->Finish(st);
  }

  void Fail(const Status& s) {
    std::unique_lock<std::mutex> lock(mu_);
    SetEndLocked(ToGrpc(s), s.code());
    if (!write_in_flight_) FinishLocked(lock);
  }

  /// The end of a pool job or ticker callback (each holds a reference): the reactor is deleted once
  /// gRPC is done with it and no reference is left.
  void ReleaseRef() {
    std::unique_lock<std::mutex> lock(mu_);
    if (--refs_ == 0 && grpc_done_) {
      lock.unlock();
      delete this;
    }
  }

  EssGraphService* svc_;
  grpc::CallbackServerContext* ctx_;
  Clock::time_point t0_, first_frame_at_, last_frame_at_;
  std::string dataset_;
  std::string client_;  ///< the token's name (--auth-tokens), for the log line
  std::mutex mu_;
  std::unique_ptr<SynthSession> session_;
  std::deque<v1::SynthesizeResponse> pending_;
  std::deque<Command> commands_;
  grpc::ByteBuffer out_, read_buf_;
  std::optional<grpc::Status> end_;
  bool planning_ = false;  ///< a pool job of this stream is queued or running (one at a time)
  int refs_ = 0;           ///< pool jobs and ticker callbacks that still refer to this reactor
  bool write_in_flight_ = false, finished_ = false, grpc_done_ = false;
  bool tick_pending_ = false;  ///< Drive: the ticker will pump when the next frame is due
  bool admitted_ = false, opened_ = false, reading_ = false;
  std::atomic<bool> cancelled_{false}, counted_{false};
  std::uint64_t frames_ = 0, bytes_ = 0, steers_ = 0;
  std::size_t constraint_size_ = 0;
  double ttff_ms_ = -1, queue_ms_ = -1, plan_ms_ = -1;
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

class SynthesizeReactor final : public StreamReactor<grpc::ServerWriteReactor<grpc::ByteBuffer>> {
 public:
  using StreamReactor::StreamReactor;
};

class DriveReactor final : public StreamReactor<grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>> {
 public:
  using StreamReactor::StreamReactor;
  void OnReadDone(bool ok) override { ReadDone(ok); }
};

/// A unary call over raw bytes: parse, answer, serialize.
template <typename Req, typename Resp, typename Fn>
grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* ctx, const char* method, const grpc::ByteBuffer* in,
                                grpc::ByteBuffer* out, ServiceMetrics& metrics, Fn&& fn) {
  auto* r = ctx->DefaultReactor();
  Req req;
  grpc::Status st;
  if (!ParseMessage(*in, &req)) {
    st = ToGrpc(NotParsed(method, Req::descriptor()->full_name().c_str(), in->Length()));
  } else {
    Resp resp;
    st = fn(req, resp);
    if (st.ok()) *out = SerializeMessage(resp);
  }
  metrics.Finished(method, static_cast<StatusCode>(st.error_code()));
  r->Finish(st);
  return r;
}

EssGraphService::EssGraphService(DatasetRegistry& registry, const ServiceOptions& opt)
    : registry_(registry), opt_(opt), cache_(opt.encode_cache_bytes), plans_pool_(opt.plan_threads, opt.plan_nice) {}

StatusOr<const TokenGrant*> EssGraphService::Authorize(const grpc::CallbackServerContext* ctx,
                                                       std::optional<std::string_view> dataset) const {
  if (!opt_.tokens) return static_cast<const TokenGrant*>(nullptr);
  StatusOr<const TokenGrant*> g = dataset ? opt_.tokens->Authorize(ctx->client_metadata(), *dataset)
                                          : opt_.tokens->Authenticate(ctx->client_metadata());
  if (!g.ok()) spdlog::warn("refused a call from {}: {}", ctx->peer(), g.status().ToString());
  return g;
}

grpc::ServerUnaryReactor* EssGraphService::ListDatasets(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                                                        grpc::ByteBuffer* out) {
  return Unary<v1::ListDatasetsRequest, v1::ListDatasetsResponse>(
      ctx, "ListDatasets", in, out, metrics_, [&](const v1::ListDatasetsRequest&, v1::ListDatasetsResponse& resp) {
        StatusOr<const TokenGrant*> g = Authorize(ctx, std::nullopt);
        if (!g.ok()) return ToGrpc(g.status());
        for (const DatasetSnapshot& s : registry_.List())  // a token sees the datasets it may use
          if (!*g || (*g)->Allows(s.name)) FillInfo(s, resp.add_datasets());
        return grpc::Status::OK;
      });
}

grpc::ServerUnaryReactor* EssGraphService::GetDataset(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                                                      grpc::ByteBuffer* out) {
  return Unary<v1::GetDatasetRequest, v1::GetDatasetResponse>(
      ctx, "GetDataset", in, out, metrics_, [&](const v1::GetDatasetRequest& req, v1::GetDatasetResponse& resp) {
        // Permission before existence: a token learns nothing of datasets it may not use.
        if (StatusOr<const TokenGrant*> g = Authorize(ctx, req.name()); !g.ok()) return ToGrpc(g.status());
        auto s = registry_.Get(req.name());
        if (!s.ok()) return ToGrpc(s.status());
        FillInfo(*s, resp.mutable_dataset());
        if (s->ready) {
          const BuiltGraph& g = s->ready->graph;
          FillStats(g.stats, resp.mutable_graph());
          FillStats(g.baseline, resp.mutable_baseline());
          auto* p = resp.mutable_params();
          p->set_l_min(g.params.l_min);
          p->set_l_max(g.params.l_max);
          p->set_alpha_relative(g.params.alpha_relative);
          p->set_alpha(g.params.alpha);
          p->set_distance_scale(g.params.distance_scale);
          resp.set_baseline_common_pairs(g.baseline_common_pairs);
          resp.set_baseline_cost_ratio(g.baseline_cost_ratio);
          resp.set_distance_seconds(g.distance_seconds);
          resp.set_transition_seconds(g.transition_seconds);
          resp.set_baseline_seconds(g.baseline_seconds);
          resp.set_graph_from_cache(s->ready->from_cache);
        }
        return grpc::Status::OK;
      });
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* EssGraphService::Synthesize(grpc::CallbackServerContext* ctx,
                                                                        const grpc::ByteBuffer* req) {
  auto* r = new SynthesizeReactor(this, ctx);
  r->StartSynthesize(req);
  return r;
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* EssGraphService::Drive(grpc::CallbackServerContext* ctx) {
  auto* r = new DriveReactor(this, ctx);
  r->StartDrive();
  return r;
}

grpc::ServerUnaryReactor* EssGraphService::GetServerStats(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                                                          grpc::ByteBuffer* out) {
  return Unary<v1::GetServerStatsRequest, v1::GetServerStatsResponse>(
      ctx, "GetServerStats", in, out, metrics_,
      [&](const v1::GetServerStatsRequest&, v1::GetServerStatsResponse& resp) {
        if (StatusOr<const TokenGrant*> g = Authorize(ctx, std::nullopt); !g.ok()) return ToGrpc(g.status());
        resp.set_resident_memory_bytes(ResidentMemoryBytes());
        resp.set_open_streams(open_streams_);
        resp.set_streams_total(streams_total_);
        resp.set_frames_total(frames_total_);
        resp.set_bytes_total(bytes_total_);
        resp.set_uptime_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
        resp.set_encode_cache_bytes(cache_.bytes());
        resp.set_encode_cache_hits(cache_.hits());
        resp.set_encode_cache_misses(cache_.misses());
        resp.set_max_streams(opt_.max_streams);
        resp.set_plans_queued(plans_pool_.queued());
        resp.set_plans_running(plans_pool_.running());
        resp.set_plan_threads(plans_pool_.threads());
        resp.set_dataset_header_streams(dataset_header_streams_);
        return grpc::Status::OK;
      });
}

std::vector<prometheus::MetricFamily> EssGraphService::CollectState() const {
  using prometheus::MetricType;
  const auto one = [](double v) { return std::vector<Sample>{{{}, v}}; };
  return {
      Family("essgraph_streams_open", "Synthesize and Drive streams in progress", MetricType::Gauge,
             one(open_streams_)),
      Family("essgraph_streams_max", "the admission cap (--max-streams)", MetricType::Gauge, one(opt_.max_streams)),
      Family("essgraph_plan_queue_length", "plan-pool jobs waiting for a thread", MetricType::Gauge,
             one(double(plans_pool_.queued()))),
      Family("essgraph_plans_running", "plan-pool jobs searching now", MetricType::Gauge,
             one(double(plans_pool_.running()))),
      Family("essgraph_plan_threads", "threads of the plan pool", MetricType::Gauge, one(plans_pool_.threads())),
      Family("essgraph_encode_cache_bytes", "encoded frames held by the frame cache", MetricType::Gauge,
             one(double(cache_.bytes()))),
      Family("essgraph_encode_cache_budget_bytes", "the frame cache's budget (--encode-cache-mb)", MetricType::Gauge,
             one(double(opt_.encode_cache_bytes))),
      Family("essgraph_encode_cache_lookups_total",
             "frame cache lookups by result (hit: the frame was not encoded again)", MetricType::Counter,
             {{{{"result", "hit"}}, double(cache_.hits())}, {{{"result", "miss"}}, double(cache_.misses())}}),
      Family("essgraph_plan_cache_plans", "plans held by the plan cache", MetricType::Gauge,
             one(double(plans_.size()))),
      Family("essgraph_plan_cache_lookups_total", "plan cache lookups by result (hit: the request was not searched)",
             MetricType::Counter,
             {{{{"result", "hit"}}, double(plans_.hits())}, {{{"result", "miss"}}, double(plans_.misses())}}),
      Family("essgraph_resident_memory_bytes", "resident set size of the server process", MetricType::Gauge,
             one(double(ResidentMemoryBytes()))),
  };
}

}  // namespace essgraph::server
