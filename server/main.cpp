// essgraph-server: thin wiring of flags, signals and EssGraphServer.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <thread>

#include "server.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  essgraph::server::ServerOptions opt;
  CLI::App app{"essgraph-server: essential-graph motion synthesis over gRPC (essgraph.v1)"};
  app.add_option("--listen", opt.listen, "HOST:PORT to listen on (default 127.0.0.1:50051, loopback only)");
  std::string reflection = "on";
  app.add_option("--reflection", reflection, "serve gRPC server reflection, v1 and v1alpha (on|off, default on)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--tls-cert", opt.tls_cert_file, "TLS: the server's certificate chain (PEM); with --tls-key")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", opt.tls_key_file, "TLS: the certificate's private key (PEM)")->check(CLI::ExistingFile);
  app.add_option("--tls-client-ca", opt.tls_client_ca_file,
                 "mutual TLS: clients must present a certificate signed by this CA (PEM)")
      ->check(CLI::ExistingFile);
  app.add_option("--auth-tokens", opt.auth_tokens_file,
                 "bearer tokens, each with the datasets it may use: {\"tokens\": [{\"name\", \"token\", "
                 "\"datasets\": [...]}]} (docs/security.md)")
      ->check(CLI::ExistingFile);
  app.add_option("--metrics-listen", opt.metrics_listen,
                 "serve Prometheus metrics at http://HOST:PORT/metrics (docs/deploy.md \"Metrics\"; default: none)");
  app.add_option("--cache-dir", opt.cache_dir, "where graph files are cached (default ./essgraph-cache)");
  app.add_option("--datasets", opt.datasets_file, "datasets config: {\"datasets\": [{\"name\": ..., \"spec\": ...}]}");
  app.add_option("--max-streams", opt.service.max_streams, "concurrent Synthesize streams (default 64)")
      ->check(CLI::Range(1u, 1u << 20));
  app.add_option("--max-request-bytes", opt.max_request_bytes, "largest accepted request (default 8 MiB)")
      ->check(CLI::PositiveNumber);
  app.add_option("--shutdown-grace", opt.shutdown_grace_s, "seconds in-flight streams get on SIGTERM (default 5)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--plan-threads", opt.service.plan_threads,
                 "threads that search plans, at lower priority than frame writing (default: one per core)")
      ->check(CLI::Range(0u, 4096u));
  app.add_option("--plan-nice", opt.service.plan_nice,
                 "nice value of the plan-search threads relative to frame writing (default 5; 0: equal priority)")
      ->check(CLI::Range(0, 19));
  app.add_option("--drive-lead-frames", opt.service.drive_lead_frames,
                 "Drive streams: frames sent ahead of real time (default 0)")
      ->check(CLI::Range(0u, 300u));
  app.add_option(
         "--steer-margin-frames", opt.service.steer_margin_frames,
         "Drive streams: a command takes over this many frames after the next one to send, or later (default 0)")
      ->check(CLI::Range(0u, 300u));
  app.add_option("--build-threads", opt.build_threads, "threads of a graph build (default: one per core)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--search-budget-ms", opt.service.limits.default_budget_ms,
                 "plan search budget of a request that does not set one (default 50)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-search-budget-ms", opt.service.limits.max_budget_ms,
                 "largest search budget a request may ask for (default 10000)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-connection-age", opt.max_connection_age_s,
                 "seconds after which a connection is closed (GOAWAY) so clients rebalance (default 0: never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-connection-idle", opt.max_connection_idle_s,
                 "close a connection with no call for this many seconds (default 60; 0: never)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--max-connection-age-grace", opt.max_connection_age_grace_s,
                 "seconds streams of an aged connection get to finish (default 30)")
      ->check(CLI::NonNegativeNumber);
  std::size_t encode_cache_mb = opt.service.encode_cache_bytes >> 20;
  app.add_option("--encode-cache-mb", encode_cache_mb, "encoded-frame cache budget in MiB (default 256)")
      ->check(CLI::Range(std::size_t{0}, std::size_t{1} << 20));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  opt.service.encode_cache_bytes = encode_cache_mb << 20;
  opt.reflection = reflection == "on";
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  auto server = essgraph::server::EssGraphServer::Start(opt);
  if (!server.ok()) {
    spdlog::error("cannot start: {}", server.status().ToString());
    return 1;
  }
  while (!g_stop) {
    (*server)->UpdateHealth();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  (*server)->Shutdown();
  return 0;
}
