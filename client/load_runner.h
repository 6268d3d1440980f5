// essgraph-load: the engine. C slots run Synthesize streams back to back (closed loop) over K
// channels with the gRPC callback API (one ClientReadReactor per stream, no thread per stream); one
// scheduler thread starts streams (ramp, --rate) and issues the delayed reads of slow readers; one
// sampler thread follows the server's memory and open streams.
#pragma once

#include <grpcpp/support/status.h>

#include <cstdint>
#include <string>
#include <vector>

#include "load_options.h"
#include "load_stats.h"

namespace essgraph::load {

/// What we know of the server at one instant (-1: unknown).
struct ServerProbe {
  std::int64_t rss_bytes = -1;           ///< from /proc/PID/status VmRSS (--server-pid) or GetServerStats
  std::int64_t open_streams = -1;        ///< GetServerStats.open_streams
  std::int64_t max_streams = -1;         ///< GetServerStats.max_streams
  std::int64_t streams_total = -1;       ///< GetServerStats.streams_total
  std::int64_t encode_cache_bytes = -1;  ///< GetServerStats.encode_cache_bytes (bounded by the server's budget)
  double cpu_s = -1;                     ///< user + system seconds of the server (--server-pid only)
};

struct LoadResult {
  LoadOptions options;
  std::vector<std::string> templates;  ///< labels of the request mix
  GroupStats normal, slow;             ///< normal readers / the --slow-readers slots
  double elapsed_s = 0;                ///< measurement window: start to the end of --duration (or the last stream)
  ServerProbe start, end;
  std::int64_t rss_max_bytes = -1;  ///< largest RSS sampled during the run
  std::string rss_source;           ///< "pid" or "stats" (or "none")
  std::vector<TimelineSample> timeline;
  double client_cpu_s = 0;           ///< this process's user + system seconds over the window
  double server_cpu_s = -1;          ///< the server's over the window (--server-pid; -1: unknown)
  double machine_cpu_s = -1;         ///< busy CPU seconds of the whole machine over the window (/proc/stat)
  std::uint32_t machine_cpus = 0;    ///< online CPUs
  std::uint32_t client_threads = 0;  ///< threads of this process at the end (gRPC's pool included)
};

/// Connects (every channel must become ready within 10 s), runs the load, probes the server before and
/// after. Fails only when the run cannot start (no connection); stream failures are counted in `out`.
grpc::Status RunLoad(const LoadOptions& opt, const std::vector<RequestTemplate>& templates, LoadResult* out);

}  // namespace essgraph::load
