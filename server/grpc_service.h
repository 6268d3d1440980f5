// The gRPC wiring of essgraph.v1.EssGraph (callback API): thin, over DatasetRegistry and SynthSession.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>

#include "essgraph/v1/essgraph.grpc.pb.h"
#include "plan_pool.h"
#include "registry.h"
#include "synth_session.h"

namespace essgraph::server {

struct ServiceOptions {
  std::uint32_t max_streams = 64;  ///< concurrent Synthesize streams
  std::size_t encode_cache_bytes = std::size_t(256) << 20;
  unsigned plan_threads = 0;  ///< plan-search pool (0: one per hardware thread)
  SessionLimits limits;
};

/// Request header naming a call's dataset, for proxies that route by dataset (docs/deploy.md).
inline constexpr char kDatasetHeader[] = "x-essgraph-dataset";

/// Maps a core status onto gRPC's (same codes).
grpc::Status ToGrpc(const Status& s);

class EssGraphService final : public v1::EssGraph::CallbackService {
 public:
  EssGraphService(DatasetRegistry& registry, const ServiceOptions& opt);

  grpc::ServerUnaryReactor* ListDatasets(grpc::CallbackServerContext* ctx, const v1::ListDatasetsRequest* req,
                                         v1::ListDatasetsResponse* resp) override;
  grpc::ServerUnaryReactor* GetDataset(grpc::CallbackServerContext* ctx, const v1::GetDatasetRequest* req,
                                       v1::GetDatasetResponse* resp) override;
  grpc::ServerWriteReactor<v1::SynthesizeResponse>* Synthesize(grpc::CallbackServerContext* ctx,
                                                               const v1::SynthesizeRequest* req) override;
  grpc::ServerUnaryReactor* GetServerStats(grpc::CallbackServerContext* ctx, const v1::GetServerStatsRequest* req,
                                           v1::GetServerStatsResponse* resp) override;

  /// New streams get UNAVAILABLE from now on; streams in progress continue.
  void StopAccepting() { accepting_ = false; }
  /// Streams in progress are told to stop (CANCELLED after their current write).
  void Drain() { draining_ = true; }
  std::uint32_t open_streams() const { return open_streams_; }
  unsigned plan_threads() const { return plans_pool_.threads(); }

 private:
  friend class SynthesizeReactor;
  DatasetRegistry& registry_;
  ServiceOptions opt_;
  EncodedFrameCache cache_;
  PlanCache plans_{256};
  std::atomic<std::uint32_t> open_streams_{0};
  std::atomic<std::uint64_t> streams_total_{0}, frames_total_{0}, bytes_total_{0}, dataset_header_streams_{0};
  std::atomic<bool> accepting_{true}, draining_{false};
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  PlanPool plans_pool_;  // last: its destructor joins the workers before anything they use goes
};

/// Resident set size of this process, bytes (from /proc/self/statm).
std::uint64_t ResidentMemoryBytes();

}  // namespace essgraph::server
