#include "grpc_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fstream>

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

/// One Synthesize stream: header, then frames, one write in flight (the next frame is made only when
/// the previous write completed, so a slow client never makes the server buffer).
class SynthesizeReactor final : public grpc::ServerWriteReactor<v1::SynthesizeResponse> {
 public:
  SynthesizeReactor(EssGraphService* svc, grpc::CallbackServerContext* ctx, const v1::SynthesizeRequest* req)
      : svc_(svc), ctx_(ctx), t0_(std::chrono::steady_clock::now()) {
    dataset_ = req->dataset();
    ++svc_->streams_total_;
    const std::uint32_t open = ++svc_->open_streams_;
    counted_ = true;
    if (!svc_->accepting_ || svc_->draining_) {
      Fail(UnavailableError("server is shutting down"));
      return;
    }
    if (open > svc_->opt_.max_streams) {
      Fail(ResourceExhaustedError("too many concurrent streams (" + std::to_string(svc_->opt_.max_streams) + ")"));
      return;
    }
    // A routing header that names another dataset would have sent the call to the wrong replicas.
    const auto& md = ctx->client_metadata();
    if (auto it = md.find(kDatasetHeader); it != md.end()) {
      ++svc_->dataset_header_streams_;
      if (std::string_view(it->second.data(), it->second.size()) != req->dataset()) {
        Fail(InvalidArgumentError(std::string(kDatasetHeader) + " header '" +
                                  std::string(it->second.data(), it->second.size()) +
                                  "' differs from the request's dataset '" + req->dataset() + "'"));
        return;
      }
    }
    auto ready = svc_->registry_.Ready(req->dataset());
    if (!ready.ok()) {
      Fail(ready.status());
      return;
    }
    // The plan search runs on the plan pool, never on this (callback) thread: the threads that write
    // every stream's frames stay free while plans are searched. The request lives until OnDone.
    svc_->plans_pool_.Submit([this, req, ds = std::move(*ready)]() mutable { PlanAndStart(std::move(ds), *req); });
  }

  void OnWriteDone(bool ok) override {
    if (!ok) return End(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"), StatusCode::kCancelled);
    if (cancelled_ || svc_->draining_)
      return End(grpc::Status(grpc::StatusCode::CANCELLED, "stream cancelled"), StatusCode::kCancelled);
    if (session_->done()) return End(grpc::Status::OK, StatusCode::kOk);
    StatusOr<v1::Frame> f = InternalError("no frame");
    try {
      f = session_->Next();
    } catch (const std::exception& e) {
      f = InternalError(std::string("synthesis failed: ") + e.what());
    }
    if (!f.ok()) return End(ToGrpc(f.status()), f.status().code());
    if (frames_ == 0)
      ttff_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
    ++frames_;
    bytes_ += f->draco().size();
    ++svc_->frames_total_;
    svc_->bytes_total_ += f->draco().size();
    msg_.Clear();
    *msg_.mutable_frame() = std::move(*f);
    StartWrite(&msg_);
  }

  void OnCancel() override { cancelled_ = true; }

  /// On a plan-pool thread: plan (cancelled with the stream), then send the header.
  void PlanAndStart(std::shared_ptr<const ServingDataset> ds, const v1::SynthesizeRequest& req) {
    const auto started = std::chrono::steady_clock::now();
    queue_ms_ = std::chrono::duration<double, std::milli>(started - t0_).count();
    if (cancelled_ || svc_->draining_)
      return End(grpc::Status(grpc::StatusCode::CANCELLED, "stream cancelled before planning"), StatusCode::kCancelled);
    try {
      auto session =
          SynthSession::Create(std::move(ds), req, &svc_->cache_, svc_->opt_.limits, &svc_->plans_, &cancelled_);
      plan_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
      if (!session.ok()) return Fail(session.status());
      session_ = std::move(*session);
    } catch (const std::exception& e) {
      return Fail(InternalError(std::string("planning failed: ") + e.what()));
    }
    *msg_.mutable_header() = session_->header();
    StartWrite(&msg_);
  }

  void OnDone() override {
    if (counted_) --svc_->open_streams_;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
    spdlog::info(
        "Synthesize dataset={} constraint={} frames={} bytes={} ttff_ms={:.1f} duration_ms={:.1f} queue_ms={:.1f} "
        "plan_ms={:.1f} status={}{}{}",
        dataset_, session_ ? session_->constraint_size() : 0, frames_, bytes_, ttff_ms_, ms, queue_ms_, plan_ms_,
        StatusCodeName(code_), message_.empty() ? "" : " message=", message_);
    delete this;
  }

 private:
  void Fail(const Status& s) { End(ToGrpc(s), s.code()); }
  void End(const grpc::Status& g, StatusCode code) {
    code_ = code;
    if (!g.ok()) message_ = g.error_message();
    Finish(g);
  }

  EssGraphService* svc_;
  grpc::CallbackServerContext* ctx_;
  std::chrono::steady_clock::time_point t0_;
  std::string dataset_;
  std::unique_ptr<SynthSession> session_;
  v1::SynthesizeResponse msg_;
  std::atomic<bool> cancelled_{false};
  bool counted_ = false;
  std::uint64_t frames_ = 0, bytes_ = 0;
  double ttff_ms_ = -1, queue_ms_ = -1, plan_ms_ = -1;
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

EssGraphService::EssGraphService(DatasetRegistry& registry, const ServiceOptions& opt)
    : registry_(registry), opt_(opt), cache_(opt.encode_cache_bytes), plans_pool_(opt.plan_threads) {}

grpc::ServerUnaryReactor* EssGraphService::ListDatasets(grpc::CallbackServerContext* ctx,
                                                        const v1::ListDatasetsRequest*,
                                                        v1::ListDatasetsResponse* resp) {
  for (const DatasetSnapshot& s : registry_.List()) FillInfo(s, resp->add_datasets());
  auto* r = ctx->DefaultReactor();
  r->Finish(grpc::Status::OK);
  return r;
}

grpc::ServerUnaryReactor* EssGraphService::GetDataset(grpc::CallbackServerContext* ctx,
                                                      const v1::GetDatasetRequest* req, v1::GetDatasetResponse* resp) {
  auto* r = ctx->DefaultReactor();
  auto s = registry_.Get(req->name());
  if (!s.ok()) {
    r->Finish(ToGrpc(s.status()));
    return r;
  }
  FillInfo(*s, resp->mutable_dataset());
  if (s->ready) {
    const BuiltGraph& g = s->ready->graph;
    FillStats(g.stats, resp->mutable_graph());
    FillStats(g.baseline, resp->mutable_baseline());
    auto* p = resp->mutable_params();
    p->set_l_min(g.params.l_min);
    p->set_l_max(g.params.l_max);
    p->set_alpha_relative(g.params.alpha_relative);
    p->set_alpha(g.params.alpha);
    p->set_distance_scale(g.params.distance_scale);
    resp->set_baseline_common_pairs(g.baseline_common_pairs);
    resp->set_baseline_cost_ratio(g.baseline_cost_ratio);
    resp->set_distance_seconds(g.distance_seconds);
    resp->set_transition_seconds(g.transition_seconds);
    resp->set_baseline_seconds(g.baseline_seconds);
    resp->set_graph_from_cache(s->ready->from_cache);
  }
  r->Finish(grpc::Status::OK);
  return r;
}

grpc::ServerWriteReactor<v1::SynthesizeResponse>* EssGraphService::Synthesize(grpc::CallbackServerContext* ctx,
                                                                              const v1::SynthesizeRequest* req) {
  return new SynthesizeReactor(this, ctx, req);
}

grpc::ServerUnaryReactor* EssGraphService::GetServerStats(grpc::CallbackServerContext* ctx,
                                                          const v1::GetServerStatsRequest*,
                                                          v1::GetServerStatsResponse* resp) {
  resp->set_resident_memory_bytes(ResidentMemoryBytes());
  resp->set_open_streams(open_streams_);
  resp->set_streams_total(streams_total_);
  resp->set_frames_total(frames_total_);
  resp->set_bytes_total(bytes_total_);
  resp->set_uptime_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  resp->set_encode_cache_bytes(cache_.bytes());
  resp->set_encode_cache_hits(cache_.hits());
  resp->set_encode_cache_misses(cache_.misses());
  resp->set_max_streams(opt_.max_streams);
  resp->set_plans_queued(plans_pool_.queued());
  resp->set_plans_running(plans_pool_.running());
  resp->set_plan_threads(plans_pool_.threads());
  resp->set_dataset_header_streams(dataset_header_streams_);
  auto* r = ctx->DefaultReactor();
  r->Finish(grpc::Status::OK);
  return r;
}

}  // namespace essgraph::server
