// essgraph-load: load generator for essgraph-server (issue 6). Opens C concurrent Synthesize streams
// over K connections for a duration or a number of requests, with a request mix, an optional target
// rate and ramp (or a burst: all at once), slow readers and cancellers, live streams, steered Drive
// streams, and reports ok / failed by status code, frames/s, MB/s, time to first frame and frame gaps,
// steer latency and continuity at takeovers, and the server's resident memory at start and end.
//
// Thin like essgraph-client: the wire contract, the Draco codec (--decode), gRPC, nlohmann_json, CLI11;
// never essgraph core.
//
// Exit codes: 0 the run completed (whatever its streams' outcomes: read the report), 1 it could not
// run (no connection, unreadable mix), 2 the command line is wrong.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "client_common.h"
#include "load_options.h"
#include "load_report.h"
#include "load_runner.h"

namespace {

int Fail(const grpc::Status& st) {
  std::fflush(stdout);
  std::fprintf(stderr, "essgraph-load: error: %s: %s\n", essgraph::client::StatusCodeName(st.error_code()),
               st.error_message().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using essgraph::load::LoadOptions;
  LoadOptions o;
  CLI::App app{"essgraph-load: load generator for essgraph-server (Synthesize streams; essgraph.v1)"};
  app.set_version_flag("--version", "essgraph-load 0.1.0");
  app.add_option("--server", o.server, "HOST:PORT of essgraph-server (default localhost:50051)")
      ->envname("ESSGRAPH_SERVER");
  essgraph::client::AddSecurityOptions(app, o.security);
  app.add_option("--dataset", o.dataset, "dataset of the --path / --poses requests (default builtin)");
  app.add_option("--path", o.path_file, "path constraint JSON (README \"Constraint files\")");
  app.add_option("--poses", o.poses_file, "pose/time constraint JSON; with --path: a 50/50 mix");
  app.add_option("--mix", o.mix_file,
                 "request mix: JSON list of {\"dataset\", \"path\" | \"poses\" (file or inline object), \"weight\"}");
  app.add_option("--concurrency,-c", o.concurrency, "C: concurrent streams (default 1)")->check(CLI::PositiveNumber);
  app.add_option("--connections,-k", o.connections, "K: HTTP/2 connections the C streams share (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--duration", o.duration_s,
                 "seconds to run; streams still open at the end are cancelled (not failures)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--warmup", o.warmup_s,
                 "seconds of load before measuring: streams started and frames received then are not counted")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--requests", o.requests, "stop after this many streams were started (and wait for them)");
  app.add_option("--rate", o.rate,
                 "target stream starts per second over all slots (default: closed loop, as fast as streams end)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--ramp", o.ramp_s, "seconds over which the C slots start one after the other")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--backoff-ms", o.backoff_ms,
                 "a slot whose stream failed waits this long before its next stream (default 0)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--slow-readers", o.slow_readers, "N of the C slots read at --slow-fps frames per second");
  app.add_option("--slow-fps", o.slow_fps, "frames per second of a slow reader")->check(CLI::PositiveNumber);
  app.add_option("--cancel-after", o.cancel_after,
                 "cancel streams after F frames (0: right after the header); see --cancel-fraction, --cancel-random")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--cancel-fraction", o.cancel_fraction, "fraction of streams cancelled (default 1)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--cancel-random", o.cancel_random,
               "draw each cancel point uniformly from {before the header, 0, ..., F frames}");
  app.add_option("--frames", o.frames, "request only the first N frames of each clip (FrameRange; default all)");
  app.add_option("--bits", o.bits, "quantisation bits, 1..30 (default: the server's, 14)")->check(CLI::Range(1, 30));
  app.add_option("--budget-ms", o.budget_ms, "plan search budget in ms (default: the server's)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--vary", o.vary,
               "make every request distinct: paths turned and scaled at random, pose times scaled (defeats the "
               "server's plan cache)");
  app.add_flag("--decode", o.decode, "Draco-decode every frame (include the client's decode cost)");
  app.add_option("--window-kb", o.window_kb,
                 "per-stream HTTP/2 receive window in KiB, BDP probing off (default: gRPC's, grown by BDP probing)");
  app.add_option("--server-pid", o.server_pid,
                 "read the server's RSS and CPU from /proc/PID (else RSS from GetServerStats)")
      ->check(CLI::PositiveNumber);
  app.add_option("--deadline-s", o.deadline_s, "deadline of each stream in seconds (default 600)")
      ->check(CLI::PositiveNumber);
  app.add_option("--settle-s", o.settle_s,
                 "after the run, wait up to this long for open_streams to return to its start level (default 5)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--sample-interval", o.sample_interval_s,
                 "seconds between timeline samples of server memory (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", o.seed, "seed of the random choices (mix entries, cancel points)");
  app.add_flag("--json", o.json, "print the report as JSON on stdout (the table goes to stderr)");
  app.add_flag("--live", o.live,
               "live streams (SynthesizeRequest.live): frames while planning, counted to the end of each stream");
  app.add_flag("--reuse-topology", o.reuse_topology,
               "ask each dataset's content hash once (GetDataset) and send it as topology_hash, so headers omit the "
               "triangles the generator already has (as a client that starts many streams of one character would)");
  app.add_flag("--burst", o.burst,
               "start all C streams at once (no --warmup, --ramp or --rate); one stream per slot unless --duration or "
               "--requests asks for more");
  double steer_every = 0;
  CLI::Option* steer = app.add_option(
      "--steer-every", steer_every,
      "steer every stream (Drive RPC; path templates only) every SECONDS of stream time with a new path from "
      "where the character is; reports steer_ms and continuity_failures");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (steer->count() > 0) o.steer_every_s = steer_every;
  if (grpc::Status st = essgraph::client::LoadSecurity(o.security); !st.ok()) {
    std::fprintf(stderr, "essgraph-load: %s\n", st.error_message().c_str());
    return 2;
  }
  if (o.burst) {
    for (const char* flag : {"--warmup", "--ramp", "--rate"})
      if (app.count(flag) > 0) {
        std::fprintf(stderr, "essgraph-load: --burst starts every stream at once: no %s\n", flag);
        return 2;
      }
  }
  if (o.path_file.empty() && o.poses_file.empty() && o.mix_file.empty()) {
    std::fprintf(stderr, "essgraph-load: no requests: give --path, --poses or --mix\n");
    return 2;
  }
  essgraph::load::ResolveDefaults(&o);
  if (grpc::Status st = essgraph::load::ValidateOptions(o); !st.ok()) {
    std::fprintf(stderr, "essgraph-load: %s\n", st.error_message().c_str());
    return 2;
  }
  std::vector<essgraph::load::RequestTemplate> templates;
  if (grpc::Status st = essgraph::load::BuildTemplates(o, &templates); !st.ok()) return Fail(st);
  if (grpc::Status st = essgraph::load::ValidateTemplates(o, templates); !st.ok()) {
    std::fprintf(stderr, "essgraph-load: %s\n", st.error_message().c_str());
    return 2;
  }
  if (o.reuse_topology)
    if (grpc::Status st = essgraph::load::LearnTopologyHashes(o, &templates); !st.ok()) return Fail(st);
  essgraph::load::LoadResult result;
  if (grpc::Status st = essgraph::load::RunLoad(o, templates, &result); !st.ok()) return Fail(st);
  if (o.json) {
    PrintTable(stderr, result);
    std::printf("%s\n", essgraph::load::ResultJson(result).dump(2).c_str());
  } else {
    PrintTable(stdout, result);
  }
  return 0;
}
