// Prometheus metrics of the service (prometheus-cpp): what happens is counted where it happens
// (ServiceMetrics: requests by method and status, first frames, frame gaps, frames and bytes, plan
// searches), and what the server holds is read when Prometheus scrapes (StateCollector: streams open,
// plan queue, caches, graph builds). Served over HTTP by EssGraphServer with --metrics-listen.
#pragma once

#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph::server {

class ServiceMetrics {
 public:
  ServiceMetrics();
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }

  /// A call of `method` ended with `code` (streams: their final status).
  void Finished(std::string_view method, StatusCode code);
  /// A stream of `method` (Synthesize or Drive) sent its first frame, `seconds` after the call arrived.
  void FirstFrame(std::string_view method, double seconds);
  /// A frame of `bytes` went out, `gap_s` after the stream's previous frame (negative: the first).
  void FrameSent(std::string_view method, std::size_t bytes, double gap_s);
  /// A plan-pool job waited `queue_s`, then searched for `search_s` (kind: first, more, steer).
  void PlanJob(std::string_view kind, double queue_s, double search_s);

 private:
  struct PerStream {
    prometheus::Histogram* first_frame;
    prometheus::Histogram* frame_gap;
    prometheus::Counter* frames;
    prometheus::Counter* bytes;
  };
  const PerStream& Stream(std::string_view method) const;

  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>* requests_;
  prometheus::Family<prometheus::Histogram>* plan_queue_;
  prometheus::Family<prometheus::Histogram>* plan_search_;
  PerStream synthesize_{}, drive_{};
};

/// Metrics made at scrape time by a function (values the server already keeps: gauges of what it
/// holds, counters it maintains for GetServerStats).
class StateCollector final : public prometheus::Collectable {
 public:
  explicit StateCollector(std::function<std::vector<prometheus::MetricFamily>()> collect)
      : collect_(std::move(collect)) {}
  std::vector<prometheus::MetricFamily> Collect() const override { return collect_(); }

 private:
  std::function<std::vector<prometheus::MetricFamily>()> collect_;
};

/// One metric family of `type` whose samples are (labels, value) pairs; for StateCollector.
struct Sample {
  std::vector<std::pair<std::string, std::string>> labels;
  double value;
};
prometheus::MetricFamily Family(std::string name, std::string help, prometheus::MetricType type,
                                const std::vector<Sample>& samples);

}  // namespace essgraph::server
