#include "client_common.h"

#include <grpcpp/support/client_interceptor.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace essgraph::client {

// A header carries the whole topology (a 100k-triangle mesh is about 1 MB); 256 MiB bounds what a
// misbehaving server can make us buffer per message, far above any real frame or header.
constexpr int kMaxReceiveBytes = 256 << 20;

const char* StatusCodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

int ReportError(const grpc::Status& status) {
  std::fflush(stdout);
  std::fprintf(stderr, "essgraph-client: error: %s: %s\n", StatusCodeName(status.error_code()),
               status.error_message().c_str());
  return 1;
}

void AddSecurityOptions(CLI::App& app, Security& s) {
  app.add_flag("--tls", s.tls, "connect with TLS (the server's certificate checked against the system's CAs)");
  app.add_option("--tls-ca", s.ca_file, "connect with TLS, checking the server's certificate against this CA (PEM)");
  app.add_option("--tls-cert", s.cert_file, "mutual TLS: this client's certificate (PEM), with --tls-key");
  app.add_option("--tls-key", s.key_file, "mutual TLS: this client's private key (PEM)");
  app.add_option("--tls-server-name", s.server_name,
                 "TLS: the name the server's certificate must carry (default: the host of --server)");
  app.add_option("--token", s.token, "bearer token for a server with --auth-tokens")->envname("ESSGRAPH_TOKEN");
}

grpc::Status LoadSecurity(Security& s) {
  const auto read = [](const char* flag, const std::string& file, std::string* pem) {
    if (file.empty()) return grpc::Status::OK;
    std::ifstream in(file, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in) return InvalidArgument(std::string(flag) + " " + file + ": cannot read");
    *pem = text.str();
    if (pem->find("-----BEGIN ") == std::string::npos)
      return InvalidArgument(std::string(flag) + " " + file + ": not a PEM file (no -----BEGIN line)");
    return grpc::Status::OK;
  };
  if (s.cert_file.empty() != s.key_file.empty())
    return InvalidArgument("mutual TLS needs both --tls-cert and --tls-key");
  for (const auto& [flag, file, pem] :
       {std::tuple{"--tls-ca", &s.ca_file, &s.ca_pem}, std::tuple{"--tls-cert", &s.cert_file, &s.cert_pem},
        std::tuple{"--tls-key", &s.key_file, &s.key_pem}}) {
    if (grpc::Status st = read(flag, *file, pem); !st.ok()) return st;
    if (!file->empty()) s.tls = true;
  }
  if (!s.server_name.empty()) s.tls = true;
  for (const char c : s.token)
    if (c <= ' ' || c > '~') return InvalidArgument("--token: printable ASCII without spaces");
  return grpc::Status::OK;
}

namespace {

/// Adds "authorization: Bearer <token>" to every call of a channel, over TLS or plaintext alike (gRPC's
/// own call credentials refuse plaintext channels, and a TLS-terminating proxy in front of the server
/// is a common deployment).
class BearerToken final : public grpc::experimental::Interceptor {
 public:
  explicit BearerToken(std::string header) : header_(std::move(header)) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    if (m->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA))
      m->GetSendInitialMetadata()->emplace("authorization", header_);
    m->Proceed();
  }

 private:
  std::string header_;
};

class BearerTokenFactory final : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerTokenFactory(std::string token) : header_("Bearer " + std::move(token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(grpc::experimental::ClientRpcInfo*) override {
    return new BearerToken(header_);
  }

 private:
  std::string header_;
};

}  // namespace

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& server, const Security& s, grpc::ChannelArguments args) {
  std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
  if (s.tls) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = s.ca_pem;  // empty: gRPC's default roots (GRPC_DEFAULT_SSL_ROOTS_FILE_PATH, the system's)
    ssl.pem_cert_chain = s.cert_pem;
    ssl.pem_private_key = s.key_pem;
    creds = grpc::SslCredentials(ssl);
    if (!s.server_name.empty()) args.SetSslTargetNameOverride(s.server_name);
  }
  if (s.token.empty()) return grpc::CreateCustomChannel(server, creds, args);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<BearerTokenFactory>(s.token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(server, creds, args, std::move(interceptors));
}

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& opt) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxReceiveBytes);
  args.SetMaxSendMessageSize(kMaxReceiveBytes);
  return MakeChannel(opt.server, opt.security, std::move(args));
}

void SetDeadline(grpc::ClientContext& ctx, const ConnectionOptions& opt) {
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                                          std::chrono::duration<double>(opt.deadline_s)));
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace essgraph::client
