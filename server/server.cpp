#include "server.h"

#include <grpcpp/health_check_service_interface.h>
#include <prometheus/exposer.h>
#include <spdlog/spdlog.h>

#include <thread>

#include "essgraph/util/file_util.h"
#include "reflection_v1.h"

namespace essgraph::server {
namespace {

/// Plaintext, TLS, or mutual TLS, from the PEM files the options name.
StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerOptions& opt) {
  if (opt.tls_cert_file.empty() && opt.tls_key_file.empty()) {
    if (!opt.tls_client_ca_file.empty())
      return InvalidArgumentError("--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is TLS first)");
    return grpc::InsecureServerCredentials();
  }
  if (opt.tls_cert_file.empty() || opt.tls_key_file.empty())
    return InvalidArgumentError("TLS needs both --tls-cert and --tls-key");
  const auto read = [](const std::string& flag, const std::string& file) -> StatusOr<std::string> {
    StatusOr<std::string> pem = ReadFileText(file);
    if (!pem.ok()) return Status(pem.status().code(), flag + ": " + pem.status().message());
    if (pem->find("-----BEGIN ") == std::string::npos)
      return InvalidArgumentError(flag + " " + file + ": not a PEM file (no -----BEGIN line)");
    return pem;
  };
  grpc::SslServerCredentialsOptions ssl;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  ESSGRAPH_ASSIGN_OR_RETURN(pair.cert_chain, read("--tls-cert", opt.tls_cert_file));
  ESSGRAPH_ASSIGN_OR_RETURN(pair.private_key, read("--tls-key", opt.tls_key_file));
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  if (!opt.tls_client_ca_file.empty()) {
    ESSGRAPH_ASSIGN_OR_RETURN(ssl.pem_root_certs, read("--tls-client-ca", opt.tls_client_ca_file));
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}

/// Graph builds per dataset, for a scrape.
std::vector<prometheus::MetricFamily> GraphFamilies(const DatasetRegistry& registry) {
  std::vector<Sample> progress, ready, failed;
  for (const DatasetSnapshot& s : registry.List()) {
    const std::vector<std::pair<std::string, std::string>> l{{"dataset", s.name}};
    progress.push_back({l, s.state == GraphState::kReady ? 1.0 : s.progress});
    ready.push_back({l, s.state == GraphState::kReady ? 1.0 : 0.0});
    failed.push_back({l, s.state == GraphState::kFailed ? 1.0 : 0.0});
  }
  using prometheus::MetricType;
  return {Family("essgraph_graph_build_progress", "progress of each dataset's graph build, 0..1 (1: ready)",
                 MetricType::Gauge, progress),
          Family("essgraph_graph_ready", "1 when the dataset's graph is ready to serve", MetricType::Gauge, ready),
          Family("essgraph_graph_failed", "1 when the dataset's graph could not be made", MetricType::Gauge, failed)};
}

const char* TransportName(const ServerOptions& opt) {
  if (opt.tls_cert_file.empty()) return "plaintext";
  return opt.tls_client_ca_file.empty() ? "TLS" : "mutual TLS";
}

}  // namespace

StatusOr<std::unique_ptr<EssGraphServer>> EssGraphServer::Start(const ServerOptions& opt) {
  auto s = std::unique_ptr<EssGraphServer>(new EssGraphServer());
  s->opt_ = opt;
  ESSGRAPH_ASSIGN_OR_RETURN(const std::shared_ptr<grpc::ServerCredentials> credentials, Credentials(opt));
  if (!opt.auth_tokens_file.empty()) {
    StatusOr<std::shared_ptr<const TokenTable>> tokens = TokenTable::Load(opt.auth_tokens_file);
    if (!tokens.ok()) return Status(tokens.status().code(), "--auth-tokens: " + tokens.status().message());
    s->opt_.service.tokens = std::move(*tokens);
  }
  s->registry_ = std::make_unique<DatasetRegistry>(opt.cache_dir, opt.build_threads);
  ESSGRAPH_RETURN_IF_ERROR(s->registry_->Add("builtin", "builtin"));
  if (!opt.datasets_file.empty()) ESSGRAPH_RETURN_IF_ERROR(s->registry_->AddFromConfig(opt.datasets_file));
  s->service_ = std::make_unique<EssGraphService>(*s->registry_, s->opt_.service);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  SetReflection(builder, opt.reflection);  // grpc.reflection.v1 and v1alpha, or neither
  builder.AddListeningPort(opt.listen, credentials, &s->port_);
  builder.SetMaxReceiveMessageSize(opt.max_request_bytes);
  if (opt.max_connection_idle_s > 0)
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, static_cast<int>(opt.max_connection_idle_s * 1000));
  if (opt.max_connection_age_s > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, static_cast<int>(opt.max_connection_age_s * 1000));
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               static_cast<int>(opt.max_connection_age_grace_s * 1000));
  }
  builder.RegisterService(s->service_.get());
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0)
    return UnavailableError("cannot listen on " + opt.listen +
                            (opt.tls_cert_file.empty() ? std::string()
                                                       : " (with TLS: are --tls-cert and --tls-key a certificate and "
                                                         "its private key?)"));
  s->server_->GetHealthCheckService()->SetServingStatus(false);
  s->server_->GetHealthCheckService()->SetServingStatus(kHealthServiceName, false);
  if (!opt.metrics_listen.empty()) {
    try {
      s->metrics_ = std::make_unique<prometheus::Exposer>(opt.metrics_listen, 1);
    } catch (const std::exception& e) {  // civetweb cannot bind: the address is taken or not local
      return UnavailableError("--metrics-listen: cannot listen on " + opt.metrics_listen);
    }
    const auto ports = s->metrics_->GetListeningPorts();
    s->metrics_port_ = ports.empty() ? 0 : ports.front();
    EssGraphServer* self = s.get();
    s->state_metrics_ = std::make_shared<StateCollector>([self] {
      std::vector<prometheus::MetricFamily> f = self->service_->CollectState();
      for (prometheus::MetricFamily& g : GraphFamilies(*self->registry_)) f.push_back(std::move(g));
      return f;
    });
    s->metrics_->RegisterCollectable(s->service_->metrics().registry());
    s->metrics_->RegisterCollectable(s->state_metrics_);
    spdlog::info("metrics on http://{}/metrics (port {})", opt.metrics_listen, s->metrics_port_);
  }
  s->registry_->StartBuilding();
  spdlog::info(
      "essgraph-server listening on {} (port {}), cache {}, max {} streams, {} plan threads, default plan "
      "budget {} ms, reflection {}, {}, {}",
      opt.listen, s->port_, opt.cache_dir, opt.service.max_streams, s->service_->plan_threads(),
      opt.service.limits.default_budget_ms, opt.reflection ? "on" : "off", TransportName(opt),
      s->opt_.service.tokens ? std::to_string(s->opt_.service.tokens->size()) + " tokens" : "no authentication");
  return s;
}

void EssGraphServer::UpdateHealth() {
  if (stopped_) return;
  const bool ready = registry_->AllReady();
  if (ready != serving_) {
    serving_ = ready;
    server_->GetHealthCheckService()->SetServingStatus(ready);
    server_->GetHealthCheckService()->SetServingStatus(kHealthServiceName, ready);
    spdlog::info("health: {}", ready ? "SERVING" : "NOT_SERVING");
  }
}

void EssGraphServer::Shutdown() {
  if (stopped_) return;
  stopped_ = true;
  if (!server_) {  // Start failed before the server ran
    if (registry_) registry_->Stop();
    return;
  }
  spdlog::info("shutting down: health NOT_SERVING, new streams refused, {} streams in flight get {:.1f} s",
               service_->open_streams(), opt_.shutdown_grace_s);
  service_->StopAccepting();
  server_->GetHealthCheckService()->SetServingStatus(false);
  server_->GetHealthCheckService()->SetServingStatus(kHealthServiceName, false);
  registry_->Stop();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(opt_.shutdown_grace_s * 1000));
  // Let streams finish within the grace period, then cancel what is left.
  while (service_->open_streams() > 0 && std::chrono::system_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  service_->Drain();
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  server_->Wait();
  metrics_.reset();  // no scrape reads the service after this
  spdlog::info("stopped");
}

EssGraphServer::~EssGraphServer() { Shutdown(); }

}  // namespace essgraph::server
