// Transport security and access on a real server in-process: TLS and mutual TLS (--tls-cert, --tls-key,
// --tls-client-ca) and bearer tokens with per-dataset grants (--auth-tokens), reached through the
// clients' own channel code (client/client_common.h: --tls-ca, --tls-cert/--tls-key, --token).
// Certificates come from tests/e2e/make_test_certs.sh, run at build time.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "client_common.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "in_process_server.h"
#include "stream_util.h"

namespace essgraph::server {
namespace {

namespace fs = std::filesystem;
const fs::path kCerts = ESSGRAPH_TEST_CERT_DIR;
constexpr char kGameToken[] = "game-backend-token-0123456789";
constexpr char kOperatorToken[] = "operator-token-abcdefghijklmnop";
constexpr char kViewerToken[] = "viewer-token-abcdefghijklmnop";

/// A tokens file: the game backend may use "builtin" and a dataset that does not exist, the operator
/// every dataset, the viewer only the one that does not exist.
fs::path TokensFile() {
  const fs::path p = fs::path(ESSGRAPH_E2E_WORK_DIR) / "security-tokens.json";
  fs::create_directories(p.parent_path());
  std::ofstream(p) << R"({"tokens": [
    {"name": "game-backend", "token": ")"
                   << kGameToken << R"(", "datasets": ["builtin", "walks"]},
    {"name": "operator", "token": ")"
                   << kOperatorToken << R"(", "datasets": ["*"]},
    {"name": "viewer", "token": ")"
                   << kViewerToken << R"(", "datasets": ["walks"]}]})";
  return p;
}

client::Security Tls(std::string token = {}) {
  client::Security s;
  s.ca_file = (kCerts / "ca.pem").string();
  s.token = std::move(token);
  return s;
}

client::Security MutualTls(const std::string& who, std::string token = {}) {
  client::Security s = Tls(std::move(token));
  s.cert_file = (kCerts / (who + ".pem")).string();
  s.key_file = (kCerts / (who + ".key")).string();
  return s;
}

std::shared_ptr<grpc::Channel> Channel(const EssGraphServer& server, client::Security s,
                                       const std::string& host = "localhost") {
  EXPECT_TRUE(client::LoadSecurity(s).ok());
  return client::MakeChannel(host + ":" + std::to_string(server.port()), s, grpc::ChannelArguments());
}

grpc::Status List(const std::shared_ptr<grpc::Channel>& ch, v1::ListDatasetsResponse* out = nullptr) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::ListDatasetsResponse resp;
  const grpc::Status st = v1::EssGraph::NewStub(ch)->ListDatasets(&ctx, {}, &resp);
  if (out) *out = resp;
  return st;
}

grpc::StatusCode Health(const std::shared_ptr<grpc::Channel>& ch) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  grpc::health::v1::HealthCheckResponse resp;
  return grpc::health::v1::Health::NewStub(ch)->Check(&ctx, {}, &resp).error_code();
}

class TlsAndTokens : public inproc::SharedServerTest<TlsAndTokens> {
 public:
  static ServerOptions Options() {
    ServerOptions o;
    o.tls_cert_file = (kCerts / "server.pem").string();
    o.tls_key_file = (kCerts / "server.key").string();
    o.auth_tokens_file = TokensFile().string();
    return o;
  }
};

TEST_F(TlsAndTokens, TlsWithATokenStreamsAClip) {
  auto stub = v1::EssGraph::NewStub(Channel(*server_, Tls(kGameToken)));
  const e2e::Received r = e2e::Receive(*stub, inproc::WalkRequest(2.0));
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_GT(r.frames.size(), 10u);
  EXPECT_EQ(r.header.frame_count(), r.frames.size());
}

TEST_F(TlsAndTokens, PlaintextIsRefused) {
  EXPECT_EQ(List(inproc::ChannelTo(*server_)).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(TlsAndTokens, AServerCertificateNotSignedByTheGivenCaIsRefused) {
  client::Security s = Tls(kGameToken);
  s.ca_file = (kCerts / "other-ca.pem").string();
  EXPECT_EQ(List(Channel(*server_, s)).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(TlsAndTokens, TheServerNameIsChecked) {
  // The certificate names localhost and 127.0.0.1; asking for another name fails the handshake.
  client::Security s = Tls(kGameToken);
  s.server_name = "essgraph.example.com";
  EXPECT_EQ(List(Channel(*server_, s)).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_TRUE(List(Channel(*server_, Tls(kGameToken), "127.0.0.1")).ok());
}

TEST_F(TlsAndTokens, NoTokenOrAWrongOneIsUnauthenticated) {
  for (const std::string token : {"", "not-a-token-of-this-server", "game-backend-token-012345678"}) {
    SCOPED_TRACE(token);
    const auto ch = Channel(*server_, Tls(token));
    EXPECT_EQ(List(ch).error_code(), grpc::StatusCode::UNAUTHENTICATED);
    auto stub = v1::EssGraph::NewStub(ch);
    const e2e::Received r = e2e::Receive(*stub, inproc::WalkRequest(2.0));
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << r.status.error_message();
    EXPECT_TRUE(r.frames.empty());
  }
}

TEST_F(TlsAndTokens, ADatasetOutsideTheGrantIsPermissionDenied) {
  auto stub = v1::EssGraph::NewStub(Channel(*server_, Tls(kGameToken)));
  v1::SynthesizeRequest req = inproc::WalkRequest(2.0);
  req.set_dataset("studio-secret");
  const e2e::Received r = e2e::Receive(*stub, req);
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(r.status.error_message().find("game-backend"), std::string::npos) << r.status.error_message();
  grpc::ClientContext ctx;
  v1::GetDatasetRequest get;
  get.set_name("studio-secret");
  v1::GetDatasetResponse resp;
  EXPECT_EQ(stub->GetDataset(&ctx, get, &resp).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  // A granted name that does not exist is NOT_FOUND: the grant, not the registry, answers first.
  grpc::ClientContext ctx2;
  get.set_name("walks");
  EXPECT_EQ(stub->GetDataset(&ctx2, get, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(TlsAndTokens, ListingShowsTheGrantedDatasets) {
  v1::ListDatasetsResponse resp;
  ASSERT_TRUE(List(Channel(*server_, Tls(kOperatorToken)), &resp).ok());
  ASSERT_EQ(resp.datasets_size(), 1);
  EXPECT_EQ(resp.datasets(0).name(), "builtin");
  ASSERT_TRUE(List(Channel(*server_, Tls(kViewerToken)), &resp).ok());
  EXPECT_EQ(resp.datasets_size(), 0);
}

TEST_F(TlsAndTokens, HealthNeedsNoToken) {
  // Kubernetes probes and load balancers check health without a secret.
  EXPECT_EQ(Health(Channel(*server_, Tls())), grpc::StatusCode::OK);
}

class MutualTlsServer : public inproc::SharedServerTest<MutualTlsServer> {
 public:
  static ServerOptions Options() {
    ServerOptions o = TlsAndTokens::Options();
    o.tls_client_ca_file = (kCerts / "ca.pem").string();
    return o;
  }
};

TEST_F(MutualTlsServer, AClientCertificateFromTheCaIsAccepted) {
  EXPECT_TRUE(List(Channel(*server_, MutualTls("client", kGameToken))).ok());
}

TEST_F(MutualTlsServer, NoClientCertificateOrAStrangerIsRefused) {
  EXPECT_EQ(List(Channel(*server_, Tls(kGameToken))).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(List(Channel(*server_, MutualTls("stranger", kGameToken))).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST(ServerSecurityOptions, BadFilesStopTheStartWithAMessage) {
  ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.cache_dir = (fs::path(ESSGRAPH_E2E_WORK_DIR) / "security-cache").string();
  o.tls_cert_file = (kCerts / "server.pem").string();
  auto s = EssGraphServer::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--tls-cert and --tls-key"), std::string::npos) << s.status().ToString();

  o.tls_key_file = (kCerts / "server.pem").string();  // a certificate where the key should be
  s = EssGraphServer::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--tls-key"), std::string::npos) << s.status().ToString();

  o.tls_cert_file = o.tls_key_file = "";
  o.auth_tokens_file = (kCerts / "ca.pem").string();  // not JSON
  s = EssGraphServer::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--auth-tokens"), std::string::npos) << s.status().ToString();
  EXPECT_NE(s.status().message().find("not valid JSON at line 1"), std::string::npos) << s.status().ToString();
}

}  // namespace
}  // namespace essgraph::server
