// essgraph-load: what a run measures. A log-linear latency histogram (1 us resolution below 128 us,
// then 64 sub-buckets per power of two: under 1.6 % relative error, exact max) and the per-group
// counters. Each slot owns one GroupStats that only its current stream touches; the runner merges them.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace essgraph::load {

class LatencyHistogram {
 public:
  void Add(double ms) {
    if (!(ms >= 0)) ms = 0;
    const std::uint64_t us = static_cast<std::uint64_t>(ms * 1000.0 + 0.5);
    ++counts_[Index(us)];
    ++n_;
    sum_ += ms;
    max_ = std::max(max_, ms);
  }
  void Merge(const LatencyHistogram& o) {
    for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += o.counts_[i];
    n_ += o.n_;
    sum_ += o.sum_;
    max_ = std::max(max_, o.max_);
  }
  std::uint64_t count() const { return n_; }
  double max_ms() const { return max_; }
  double mean_ms() const { return n_ ? sum_ / double(n_) : 0.0; }
  /// The p-quantile (p in [0, 1]) in milliseconds: the middle of the bucket holding rank ceil(p n), capped
  /// by the exact maximum. 0 for an empty histogram.
  double Percentile(double p) const {
    if (n_ == 0) return 0;
    const std::uint64_t rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(p * double(n_))));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      seen += counts_[i];
      if (seen >= rank) return std::min(max_, Middle(i) / 1000.0);
    }
    return max_;
  }

 private:
  static constexpr int kSubBits = 6;
  static constexpr std::uint64_t kSub = 1u << kSubBits;  // 64 sub-buckets per power of two
  static constexpr std::size_t kBuckets = kSub * 40;     // up to 2^45 us (~1 year)

  static std::size_t Index(std::uint64_t us) {
    if (us < 2 * kSub) return static_cast<std::size_t>(us);
    const int msb = 63 - std::countl_zero(us);
    const int shift = msb - kSubBits;
    const std::size_t i = std::size_t(shift + 1) * kSub + std::size_t((us >> shift) - kSub);
    return std::min(i, kBuckets - 1);
  }
  static double Middle(std::size_t i) {
    if (i < 2 * kSub) return double(i);
    const int shift = int(i / kSub) - 1;
    const double lo = double((i % kSub + kSub) << shift);
    return lo + double(std::uint64_t(1) << shift) / 2.0;
  }

  std::vector<std::uint64_t> counts_ = std::vector<std::uint64_t>(kBuckets, 0);
  std::uint64_t n_ = 0;
  double sum_ = 0, max_ = 0;
};

/// Counters of one group of streams (normal readers, slow readers).
struct GroupStats {
  std::uint64_t started = 0;      ///< streams started
  std::uint64_t ok = 0;           ///< ended with OK and every announced frame (live: ended with OK)
  std::uint64_t cancelled = 0;    ///< cancelled on purpose by --cancel-after (not a failure)
  std::uint64_t interrupted = 0;  ///< still running at the end of --duration, cancelled then (not a failure)
  std::map<std::string, std::uint64_t> failed;        ///< status code name -> count (everything else)
  std::map<std::string, std::string> failed_example;  ///< status code name -> the first message seen
  std::uint64_t frames = 0;                           ///< frame messages received
  std::uint64_t bytes = 0;                            ///< bytes of every message received (serialized size)
  std::uint64_t payload_bytes = 0;                    ///< Draco bytes of the frames
  std::uint64_t decoded = 0;                          ///< frames decoded (--decode)
  LatencyHistogram ttff;                              ///< call start -> first Frame message
  LatencyHistogram header;                            ///< call start -> Header message
  LatencyHistogram plan;       ///< the server's plan search time (Header.search_ms): the planning part of TTFF
  LatencyHistogram gap;        ///< between consecutive Frame messages of a stream (arrival to arrival)
  LatencyHistogram wait;       ///< from asking for the next frame (StartRead) to getting it: stalls of a paced reader
  LatencyHistogram fail_time;  ///< call start -> end, of the failed streams (how fast a rejection comes back)
  std::vector<float> stream_fps;  ///< per stream with >= 10 frames: (frames - 1) / (last - first arrival)
  // --steer-every (Drive streams):
  LatencyHistogram steer;                 ///< command sent -> first frame with index >= SteerResult.takes_over_at
  std::uint64_t steers = 0;               ///< path commands sent
  std::uint64_t steers_refused = 0;       ///< answered with accepted = false
  std::uint64_t takeovers_checked = 0;    ///< accepted takeovers whose step was measured for continuity
  std::uint64_t continuity_failures = 0;  ///< of those, the ones over the bound (client/continuity.h)

  std::uint64_t failed_total() const {
    std::uint64_t n = 0;
    for (const auto& [k, v] : failed) n += v;
    return n;
  }
  void Merge(const GroupStats& o) {
    started += o.started;
    ok += o.ok;
    cancelled += o.cancelled;
    interrupted += o.interrupted;
    for (const auto& [k, v] : o.failed) failed[k] += v;
    for (const auto& [k, v] : o.failed_example) failed_example.emplace(k, v);
    frames += o.frames;
    bytes += o.bytes;
    payload_bytes += o.payload_bytes;
    decoded += o.decoded;
    ttff.Merge(o.ttff);
    header.Merge(o.header);
    plan.Merge(o.plan);
    gap.Merge(o.gap);
    wait.Merge(o.wait);
    fail_time.Merge(o.fail_time);
    stream_fps.insert(stream_fps.end(), o.stream_fps.begin(), o.stream_fps.end());
    steer.Merge(o.steer);
    steers += o.steers;
    steers_refused += o.steers_refused;
    takeovers_checked += o.takeovers_checked;
    continuity_failures += o.continuity_failures;
  }
};

/// One sample of the run's timeline.
struct TimelineSample {
  double t_s = 0;                        ///< seconds since the start of the run
  std::uint64_t frames = 0;              ///< frames received so far (all groups)
  std::uint64_t finished = 0;            ///< streams finished so far (any outcome)
  std::uint64_t failed = 0;              ///< streams failed so far
  std::int64_t rss_bytes = -1;           ///< server resident memory (-1: unknown)
  std::int64_t open_streams = -1;        ///< server's open_streams (-1: GetServerStats failed)
  std::int64_t encode_cache_bytes = -1;  ///< server's encoded-frame cache
};

}  // namespace essgraph::load
