#include "server.h"

#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <thread>

#include "reflection_v1.h"

namespace essgraph::server {

StatusOr<std::unique_ptr<EssGraphServer>> EssGraphServer::Start(const ServerOptions& opt) {
  auto s = std::unique_ptr<EssGraphServer>(new EssGraphServer());
  s->opt_ = opt;
  s->registry_ = std::make_unique<DatasetRegistry>(opt.cache_dir, opt.build_threads);
  ESSGRAPH_RETURN_IF_ERROR(s->registry_->Add("builtin", "builtin"));
  if (!opt.datasets_file.empty()) ESSGRAPH_RETURN_IF_ERROR(s->registry_->AddFromConfig(opt.datasets_file));
  s->service_ = std::make_unique<EssGraphService>(*s->registry_, opt.service);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  SetReflection(builder, opt.reflection);  // grpc.reflection.v1 and v1alpha, or neither
  builder.AddListeningPort(opt.listen, grpc::InsecureServerCredentials(), &s->port_);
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
  if (!s->server_ || s->port_ == 0) return UnavailableError("cannot listen on " + opt.listen);
  s->server_->GetHealthCheckService()->SetServingStatus(false);
  s->server_->GetHealthCheckService()->SetServingStatus(kHealthServiceName, false);
  s->registry_->StartBuilding();
  spdlog::info(
      "essgraph-server listening on {} (port {}), cache {}, max {} streams, {} plan threads, default plan "
      "budget {} ms, reflection {}",
      opt.listen, s->port_, opt.cache_dir, opt.service.max_streams, s->service_->plan_threads(),
      opt.service.limits.default_budget_ms, opt.reflection ? "on" : "off");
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
  spdlog::info("stopped");
}

EssGraphServer::~EssGraphServer() { Shutdown(); }

}  // namespace essgraph::server
