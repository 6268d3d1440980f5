// The gRPC wiring of essgraph.v1.EssGraph (callback API): thin, over DatasetRegistry and SynthSession.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string_view>

#include "auth.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "metrics.h"
#include "plan_pool.h"
#include "registry.h"
#include "synth_session.h"
#include "ticker.h"

namespace essgraph::server {

struct ServiceOptions {
  std::uint32_t max_streams = 64;  ///< concurrent Synthesize and Drive streams
  std::size_t encode_cache_bytes = std::size_t(256) << 20;
  unsigned plan_threads = 0;  ///< plan-search pool (0: one per hardware thread)
  int plan_nice = 5;          ///< the pool's threads' nice value (PlanPool)
  SessionLimits limits;
  /// Live streams: frames decided ahead of the last one sent before the next horizon is searched.
  std::uint32_t plan_ahead_frames = 40;
  /// Drive: frames sent ahead of real time (the stream is paced at its frame rate: each frame is made
  /// when it is due), and how many frames after the next one a steering command takes over. A reader at
  /// the frame rate sees the new plan about (1 + lead + margin) / fps after it sent the command, at
  /// most half of that on average, plus what is left of a transition in progress. 0 and 0: steer latency
  /// p50 33 ms, p99 38 ms for 64 streams at 30 fps (BENCHMARKS.md "Live streams").
  std::uint32_t drive_lead_frames = 0;
  std::uint32_t steer_margin_frames = 0;
  /// --auth-tokens: every essgraph.v1 call needs a token that allows its dataset (health and
  /// reflection stay open: probes and tools need no secret). Null: no authentication.
  std::shared_ptr<const TokenTable> tokens;
};

/// Request header naming a call's dataset, for proxies that route by dataset (docs/deploy.md).
inline constexpr char kDatasetHeader[] = "x-essgraph-dataset";

/// Maps a core status onto gRPC's (same codes).
grpc::Status ToGrpc(const Status& s);

/// Every method is registered raw (ByteBuffer in and out) so that the service parses requests itself:
/// bytes that are not the request message get INVALID_ARGUMENT with a message, and a log line (the
/// generated typed handlers answer such calls with an empty UNIMPLEMENTED).
using RawEssGraphService =
    v1::EssGraph::WithRawCallbackMethod_ListDatasets<v1::EssGraph::WithRawCallbackMethod_GetDataset<
        v1::EssGraph::WithRawCallbackMethod_Synthesize<v1::EssGraph::WithRawCallbackMethod_GetServerStats<
            v1::EssGraph::WithRawCallbackMethod_Drive<v1::EssGraph::Service>>>>>;

class EssGraphService final : public RawEssGraphService {
 public:
  EssGraphService(DatasetRegistry& registry, const ServiceOptions& opt);

  grpc::ServerUnaryReactor* ListDatasets(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                         grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* GetDataset(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                       grpc::ByteBuffer* resp) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* Synthesize(grpc::CallbackServerContext* ctx,
                                                         const grpc::ByteBuffer* req) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* Drive(grpc::CallbackServerContext* ctx) override;
  grpc::ServerUnaryReactor* GetServerStats(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                           grpc::ByteBuffer* resp) override;

  /// New streams get UNAVAILABLE from now on; streams in progress continue.
  void StopAccepting() { accepting_ = false; }
  /// Streams in progress are told to stop (CANCELLED after their current write).
  void Drain() { draining_ = true; }
  std::uint32_t open_streams() const { return open_streams_; }
  unsigned plan_threads() const { return plans_pool_.threads(); }
  ServiceMetrics& metrics() { return metrics_; }
  /// Gauges and counters of what the service holds now (streams, plan pool, caches), for a scrape.
  std::vector<prometheus::MetricFamily> CollectState() const;

 private:
  /// The call's grant when tokens are required (else nullptr): UNAUTHENTICATED without a known token,
  /// PERMISSION_DENIED when `dataset` is given and the token may not use it.
  StatusOr<const TokenGrant*> Authorize(const grpc::CallbackServerContext* ctx,
                                        std::optional<std::string_view> dataset) const;

  template <typename Base>
  friend class StreamReactor;
  DatasetRegistry& registry_;
  ServiceOptions opt_;
  EncodedFrameCache cache_;
  PlanCache plans_{256};
  std::atomic<std::uint32_t> open_streams_{0};
  std::atomic<std::uint64_t> streams_total_{0}, frames_total_{0}, bytes_total_{0}, dataset_header_streams_{0};
  std::atomic<bool> accepting_{true}, draining_{false};
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  ServiceMetrics metrics_;
  Ticker ticker_;        // paces Drive streams
  PlanPool plans_pool_;  // last: its destructor joins the workers before anything they use goes
};

/// Resident set size of this process, bytes (from /proc/self/statm).
std::uint64_t ResidentMemoryBytes();

}  // namespace essgraph::server
