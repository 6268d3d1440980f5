#include "load_report.h"

#include <algorithm>
#include <string>

namespace essgraph::load {
namespace {

using nlohmann::json;

json HistJson(const LatencyHistogram& h) {
  return {{"p50", h.Percentile(0.50)}, {"p90", h.Percentile(0.90)}, {"p99", h.Percentile(0.99)},
          {"max", h.max_ms()},         {"mean", h.mean_ms()},       {"count", h.count()}};
}

/// Quantile of per-stream frame rates (low quantiles are the ones that matter).
double FpsQuantile(std::vector<float> v, double p) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * double(v.size())));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

json FpsJson(const std::vector<float>& v) {
  if (v.empty()) return {{"count", 0}};
  return {{"count", v.size()},
          {"p50", FpsQuantile(v, 0.5)},
          {"p10", FpsQuantile(v, 0.1)},
          {"min", *std::min_element(v.begin(), v.end())}};
}

json FailedJson(const GroupStats& g) {
  json f = json::object();
  for (const auto& [k, v] : g.failed) f[k] = v;
  return f;
}

double PerS(double x, double s) { return s > 0 ? x / s : 0.0; }

json GroupJson(const GroupStats& g, double s) {
  return {{"started", g.started},
          {"ok", g.ok},
          {"failed", FailedJson(g)},
          {"cancelled", g.cancelled},
          {"interrupted", g.interrupted},
          {"frames", g.frames},
          {"frames_per_s", PerS(double(g.frames), s)},
          {"mb_per_s", PerS(double(g.bytes) / 1e6, s)},
          {"ttff_ms", HistJson(g.ttff)},
          {"gap_ms", HistJson(g.gap)},
          {"read_wait_ms", HistJson(g.wait)},
          {"header_ms", HistJson(g.header)},
          {"plan_search_ms", HistJson(g.plan)},
          {"fail_ms", HistJson(g.fail_time)},
          {"stream_fps", FpsJson(g.stream_fps)},
          {"steer_ms", HistJson(g.steer)},
          {"steers", g.steers},
          {"steers_refused", g.steers_refused},
          {"takeovers_checked", g.takeovers_checked},
          {"continuity_failures", g.continuity_failures}};
}

json OrNull(std::int64_t v) { return v >= 0 ? json(v) : json(nullptr); }
json OrNull(double v) { return v >= 0 ? json(v) : json(nullptr); }

std::string Mb(std::int64_t b) {
  if (b < 0) return "?";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", double(b) / 1e6);
  return buf;
}

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

json ResultJson(const LoadResult& r) {
  GroupStats all;
  all.Merge(r.normal);
  all.Merge(r.slow);
  const double s = r.elapsed_s;
  const LoadOptions& o = r.options;
  json j = GroupJson(all, s);
  json examples = json::object();
  for (const auto& [k, v] : all.failed_example) examples[k] = v;
  j["failed_examples"] = examples;
  j["failed_total"] = all.failed_total();
  j["payload_mb_per_s"] = PerS(double(all.payload_bytes) / 1e6, s);
  j["bytes"] = all.bytes;
  j["decoded_frames"] = all.decoded;
  j["requests_per_s"] = PerS(double(all.started), s);
  j["duration_s"] = s;
  j["concurrency"] = o.concurrency;
  j["connections"] = o.connections;
  j["server"] = o.server;
  j["templates"] = r.templates;
  j["options"] = {{"duration_s", o.duration_s},
                  {"requests", o.requests},
                  {"warmup_s", o.warmup_s},
                  {"rate", o.rate},
                  {"ramp_s", o.ramp_s},
                  {"backoff_ms", o.backoff_ms},
                  {"slow_readers", o.slow_readers},
                  {"slow_fps", o.slow_fps},
                  {"cancel_after", o.cancel_after},
                  {"cancel_fraction", o.cancel_fraction},
                  {"cancel_random", o.cancel_random},
                  {"frames", o.frames},
                  {"bits", o.bits},
                  {"budget_ms", o.budget_ms},
                  {"decode", o.decode},
                  {"vary", o.vary},
                  {"window_kb", o.window_kb},
                  {"seed", o.seed},
                  {"live", o.live},
                  {"reuse_topology", o.reuse_topology},
                  {"burst", o.burst},
                  {"steer_every_s", o.steer_every_s ? json(*o.steer_every_s) : json(nullptr)}};
  j["rss_source"] = r.rss_source;
  j["rss_start_bytes"] = OrNull(r.start.rss_bytes);
  j["rss_end_bytes"] = OrNull(r.end.rss_bytes);
  j["rss_max_bytes"] = OrNull(r.rss_max_bytes);
  j["rss_growth"] = r.start.rss_bytes > 0 && r.end.rss_bytes >= 0
                        ? json(double(r.end.rss_bytes - r.start.rss_bytes) / double(r.start.rss_bytes))
                        : json(nullptr);
  j["encode_cache_bytes_start"] = OrNull(r.start.encode_cache_bytes);
  j["encode_cache_bytes_end"] = OrNull(r.end.encode_cache_bytes);
  j["open_streams_start"] = OrNull(r.start.open_streams);
  j["open_streams_end"] = OrNull(r.end.open_streams);
  j["server_max_streams"] = OrNull(r.start.max_streams);
  j["server_cpu_s"] = OrNull(r.server_cpu_s);
  j["client_cpu_s"] = r.client_cpu_s;
  j["machine_cpu_s"] = OrNull(r.machine_cpu_s);
  j["machine_cpus"] = r.machine_cpus;
  // Busy CPU of everything else on the machine (other processes): a noisy-neighbour indicator.
  j["other_cpu_s"] = r.machine_cpu_s >= 0 && r.server_cpu_s >= 0
                         ? json(std::max(0.0, r.machine_cpu_s - r.server_cpu_s - r.client_cpu_s))
                         : json(nullptr);
  j["client_cpu_per_frame_us"] = all.frames ? 1e6 * r.client_cpu_s / double(all.frames) : 0.0;
  j["client_threads"] = r.client_threads;
  json groups = json::object();
  if (r.normal.started) groups["normal"] = GroupJson(r.normal, s);
  if (r.slow.started) groups["slow"] = GroupJson(r.slow, s);
  j["groups"] = groups;
  json tl = json::array();
  for (const TimelineSample& t : r.timeline)
    tl.push_back({{"t_s", t.t_s},
                  {"frames", t.frames},
                  {"finished", t.finished},
                  {"failed", t.failed},
                  {"rss_bytes", OrNull(t.rss_bytes)},
                  {"open_streams", OrNull(t.open_streams)},
                  {"encode_cache_bytes", OrNull(t.encode_cache_bytes)}});
  j["timeline"] = tl;
  return j;
}

void PrintTable(std::FILE* out, const LoadResult& r) {
  const LoadOptions& o = r.options;
  GroupStats all;
  all.Merge(r.normal);
  all.Merge(r.slow);
  const double s = r.elapsed_s;
  std::fprintf(out, "essgraph-load: %s, %u streams over %u connections, %.1f s measured", o.server.c_str(),
               o.concurrency, o.connections, s);
  if (o.warmup_s > 0) std::fprintf(out, " after %.1f s of warm-up", o.warmup_s);
  if (o.burst) std::fprintf(out, ", started at once (burst)");
  if (o.live) std::fprintf(out, ", live");
  if (o.steer_every_s) std::fprintf(out, ", steered every %.1f s (Drive)", *o.steer_every_s);
  if (o.rate > 0) std::fprintf(out, ", target %.1f streams/s", o.rate);
  if (o.slow_readers) std::fprintf(out, ", %u slow readers at %.1f fps", o.slow_readers, o.slow_fps);
  if (o.cancel_after >= 0)
    std::fprintf(out, ", cancel %s%lld frames (%.0f%% of streams)", o.cancel_random ? "at random up to " : "after ",
                 static_cast<long long>(o.cancel_after), 100 * o.cancel_fraction);
  std::fprintf(out, "\n");

  struct Col {
    const char* name;
    const GroupStats* g;
  };
  std::vector<Col> cols{{"all", &all}};
  if (r.slow.started && r.normal.started) {
    cols.push_back({"normal", &r.normal});
    cols.push_back({"slow", &r.slow});
  }
  auto row = [&](const char* label, auto fn) {
    std::fprintf(out, "  %-26s", label);
    for (const Col& c : cols) std::fprintf(out, " %14s", fn(*c.g).c_str());
    std::fprintf(out, "\n");
  };
  std::fprintf(out, "  %-26s", "");
  for (const Col& c : cols) std::fprintf(out, " %14s", c.name);
  std::fprintf(out, "\n");
  auto num = [](std::uint64_t v) { return std::to_string(v); };
  row("streams started", [&](const GroupStats& g) { return num(g.started); });
  row("ok", [&](const GroupStats& g) { return num(g.ok); });
  row("failed", [&](const GroupStats& g) { return num(g.failed_total()); });
  row("cancelled (--cancel-after)", [&](const GroupStats& g) { return num(g.cancelled); });
  row("cut at end of --duration", [&](const GroupStats& g) { return num(g.interrupted); });
  row("frames", [&](const GroupStats& g) { return num(g.frames); });
  row("frames/s", [&](const GroupStats& g) { return Fmt("%.1f", PerS(double(g.frames), s)); });
  row("MB/s", [&](const GroupStats& g) { return Fmt("%.2f", PerS(double(g.bytes) / 1e6, s)); });
  row("per-stream fps p50", [&](const GroupStats& g) { return Fmt("%.1f", FpsQuantile(g.stream_fps, 0.5)); });
  row("per-stream fps p10", [&](const GroupStats& g) { return Fmt("%.1f", FpsQuantile(g.stream_fps, 0.1)); });
  row("TTFF ms p50", [&](const GroupStats& g) { return Fmt("%.1f", g.ttff.Percentile(0.5)); });
  row("TTFF ms p90", [&](const GroupStats& g) { return Fmt("%.1f", g.ttff.Percentile(0.9)); });
  row("TTFF ms p99", [&](const GroupStats& g) { return Fmt("%.1f", g.ttff.Percentile(0.99)); });
  row("TTFF ms max", [&](const GroupStats& g) { return Fmt("%.1f", g.ttff.max_ms()); });
  row("server plan search ms p99", [&](const GroupStats& g) { return Fmt("%.1f", g.plan.Percentile(0.99)); });
  row("server plan search ms max", [&](const GroupStats& g) { return Fmt("%.1f", g.plan.max_ms()); });
  row("frame gap ms p50", [&](const GroupStats& g) { return Fmt("%.2f", g.gap.Percentile(0.5)); });
  row("frame gap ms p99", [&](const GroupStats& g) { return Fmt("%.2f", g.gap.Percentile(0.99)); });
  row("frame gap ms max", [&](const GroupStats& g) { return Fmt("%.2f", g.gap.max_ms()); });
  row("read stall ms p99", [&](const GroupStats& g) { return Fmt("%.2f", g.wait.Percentile(0.99)); });
  row("read stall ms max", [&](const GroupStats& g) { return Fmt("%.2f", g.wait.max_ms()); });
  if (o.steer_every_s) {
    row("steers sent", [&](const GroupStats& g) { return num(g.steers); });
    row("steers refused", [&](const GroupStats& g) { return num(g.steers_refused); });
    row("steer ms p50", [&](const GroupStats& g) { return Fmt("%.1f", g.steer.Percentile(0.5)); });
    row("steer ms p99", [&](const GroupStats& g) { return Fmt("%.1f", g.steer.Percentile(0.99)); });
    row("steer ms max", [&](const GroupStats& g) { return Fmt("%.1f", g.steer.max_ms()); });
    row("takeovers checked", [&](const GroupStats& g) { return num(g.takeovers_checked); });
    row("continuity failures", [&](const GroupStats& g) { return num(g.continuity_failures); });
  }
  if (!all.failed.empty()) {
    row("failure returned ms p50", [&](const GroupStats& g) { return Fmt("%.1f", g.fail_time.Percentile(0.5)); });
    row("failure returned ms p99", [&](const GroupStats& g) { return Fmt("%.1f", g.fail_time.Percentile(0.99)); });
    std::fprintf(out, "  failed by status:");
    for (const auto& [k, v] : all.failed) std::fprintf(out, " %s %llu", k.c_str(), static_cast<unsigned long long>(v));
    std::fprintf(out, "\n");
    for (const auto& [k, v] : all.failed_example) std::fprintf(out, "    %s: %s\n", k.c_str(), v.c_str());
  }
  std::fprintf(out, "  server RSS (%s): start %s, end %s", r.rss_source.c_str(), Mb(r.start.rss_bytes).c_str(),
               Mb(r.end.rss_bytes).c_str());
  if (r.start.rss_bytes > 0 && r.end.rss_bytes >= 0)
    std::fprintf(out, " (%+.1f%%)", 100.0 * double(r.end.rss_bytes - r.start.rss_bytes) / double(r.start.rss_bytes));
  std::fprintf(out, ", max %s; open streams start %lld, end %lld; encode cache %s -> %s\n", Mb(r.rss_max_bytes).c_str(),
               static_cast<long long>(r.start.open_streams), static_cast<long long>(r.end.open_streams),
               Mb(r.start.encode_cache_bytes).c_str(), Mb(r.end.encode_cache_bytes).c_str());
  std::fprintf(out, "  load generator CPU %.2f s (%.0f%% of one core, %.1f us per frame, %u threads)", r.client_cpu_s,
               PerS(100 * r.client_cpu_s, s), all.frames ? 1e6 * r.client_cpu_s / double(all.frames) : 0.0,
               r.client_threads);
  if (r.server_cpu_s >= 0)
    std::fprintf(out, "; server CPU %.2f s (%.0f%% of one core)", r.server_cpu_s, PerS(100 * r.server_cpu_s, s));
  std::fprintf(out, "\n");
  if (r.machine_cpu_s >= 0) {
    std::fprintf(out, "  machine: %u CPUs, %.0f%% busy", r.machine_cpus,
                 PerS(100 * r.machine_cpu_s, s * std::max(1u, r.machine_cpus)));
    if (r.server_cpu_s >= 0)
      std::fprintf(out, " (other processes %.2f CPU-s)",
                   std::max(0.0, r.machine_cpu_s - r.server_cpu_s - r.client_cpu_s));
    std::fprintf(out, "\n");
  }
}

}  // namespace essgraph::load
