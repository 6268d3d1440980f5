#include "metrics.h"

namespace essgraph::server {
namespace {

// Seconds. First frames: a fresh request on an idle server takes ~10-40 ms, a burst on a busy one up to
// seconds. Frame gaps: 30-fps readers see ~33 ms, a fast reader well under 1 ms.
const prometheus::Histogram::BucketBoundaries kLatency{0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10};
const prometheus::Histogram::BucketBoundaries kGap{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.035,
                                                   0.05,   0.1,   0.2,    0.5,   1,    2};

}  // namespace

ServiceMetrics::ServiceMetrics() : registry_(std::make_shared<prometheus::Registry>()) {
  requests_ = &prometheus::BuildCounter()
                   .Name("essgraph_requests_total")
                   .Help("essgraph.v1 calls that ended, by method and gRPC status code")
                   .Register(*registry_);
  auto& first = prometheus::BuildHistogram()
                    .Name("essgraph_time_to_first_frame_seconds")
                    .Help("from a stream's arrival to its first frame written")
                    .Register(*registry_);
  auto& gap = prometheus::BuildHistogram()
                  .Name("essgraph_frame_gap_seconds")
                  .Help("between consecutive frames of a stream, as written by the server")
                  .Register(*registry_);
  auto& frames = prometheus::BuildCounter()
                     .Name("essgraph_frames_sent_total")
                     .Help("frames written to streams")
                     .Register(*registry_);
  auto& bytes = prometheus::BuildCounter()
                    .Name("essgraph_frame_bytes_sent_total")
                    .Help("encoded frame bytes (Draco) written to streams")
                    .Register(*registry_);
  plan_queue_ = &prometheus::BuildHistogram()
                     .Name("essgraph_plan_queue_seconds")
                     .Help(
                         "time a plan-pool job waited for a thread, by kind (first: a stream's first horizon "
                         "or whole plan; more: a live stream's next horizon; steer: a Drive command)")
                     .Register(*registry_);
  plan_search_ = &prometheus::BuildHistogram()
                      .Name("essgraph_plan_search_seconds")
                      .Help("time a plan-pool job searched, by kind")
                      .Register(*registry_);
  for (auto [method, s] : {std::pair{"Synthesize", &synthesize_}, std::pair{"Drive", &drive_}}) {
    const prometheus::Labels l{{"method", method}};
    s->first_frame = &first.Add(l, kLatency);
    s->frame_gap = &gap.Add(l, kGap);
    s->frames = &frames.Add(l);
    s->bytes = &bytes.Add(l);
  }
}

const ServiceMetrics::PerStream& ServiceMetrics::Stream(std::string_view method) const {
  return method == "Drive" ? drive_ : synthesize_;
}

void ServiceMetrics::Finished(std::string_view method, StatusCode code) {
  requests_->Add({{"method", std::string(method)}, {"code", StatusCodeName(code)}}).Increment();
}

void ServiceMetrics::FirstFrame(std::string_view method, double seconds) {
  Stream(method).first_frame->Observe(seconds);
}

void ServiceMetrics::FrameSent(std::string_view method, std::size_t bytes, double gap_s) {
  const PerStream& s = Stream(method);
  s.frames->Increment();
  s.bytes->Increment(static_cast<double>(bytes));
  if (gap_s >= 0) s.frame_gap->Observe(gap_s);
}

void ServiceMetrics::PlanJob(std::string_view kind, double queue_s, double search_s) {
  const prometheus::Labels l{{"kind", std::string(kind)}};
  plan_queue_->Add(l, kLatency).Observe(queue_s);
  plan_search_->Add(l, kLatency).Observe(search_s);
}

prometheus::MetricFamily Family(std::string name, std::string help, prometheus::MetricType type,
                                const std::vector<Sample>& samples) {
  prometheus::MetricFamily f{std::move(name), std::move(help), type, {}};
  for (const Sample& s : samples) {
    prometheus::ClientMetric m;
    for (const auto& [k, v] : s.labels) m.label.push_back({k, v});
    if (type == prometheus::MetricType::Counter)
      m.counter.value = s.value;
    else
      m.gauge.value = s.value;
    f.metric.push_back(std::move(m));
  }
  return f;
}

}  // namespace essgraph::server
