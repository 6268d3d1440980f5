// essgraph-web: the preview page and gRPC-Web for browsers, on one port, without Envoy.
//
// Browsers cannot speak gRPC (HTTP/2 trailers), so the page speaks gRPC-Web (the ecosystem's standard:
// length-prefixed messages in an HTTP/1.1 body, the status in a final trailer frame), exactly what
// Envoy's grpc_web filter accepts in deploy/. This gateway turns each gRPC-Web call into a gRPC call to
// essgraph-server and streams the answers back as they arrive, and serves the page's static files. It
// is a thin client like essgraph-client (proto + gRPC + civetweb, never core), so the server stays a
// plain gRPC service and one page works both ways: here locally, through Envoy in a cluster.
//
// Supported: unary ListDatasets, GetDataset, GetServerStats and server-streaming Synthesize, content
// types application/grpc-web and application/grpc-web+proto. Drive (client streaming) cannot be carried
// by gRPC-Web from a browser and answers UNIMPLEMENTED.
#include <civetweb.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstring>
#include <string>
#include <thread>

#include "client_common.h"
#include "essgraph/v1/essgraph.grpc.pb.h"

namespace {

namespace v1 = essgraph::v1;
namespace client = essgraph::client;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

constexpr long long kMaxRequestBytes = 8 << 20;  // as essgraph-server's --max-request-bytes default

struct Gateway {
  std::unique_ptr<v1::EssGraph::Stub> stub;
  std::string allow_origin;
  double deadline_s = 600;
  bool forward_authorization = true;  // the page's token, unless the gateway has its own
  std::atomic<std::uint64_t> calls{0};
};

/// One gRPC-Web frame: flag byte (0x00 message, 0x80 trailers), 32-bit big-endian length, bytes.
std::string Frame(unsigned char flag, const std::string& payload) {
  std::string f(5, '\0');
  f[0] = static_cast<char>(flag);
  const auto n = static_cast<std::uint32_t>(payload.size());
  f[1] = static_cast<char>(n >> 24);
  f[2] = static_cast<char>(n >> 16);
  f[3] = static_cast<char>(n >> 8);
  f[4] = static_cast<char>(n);
  return f + payload;
}

/// The status as a trailer frame; the message percent-encoded as gRPC's HTTP/2 mapping says (bytes
/// outside printable ASCII, and '%').
std::string Trailers(const grpc::Status& st) {
  std::string msg;
  for (const char ch : st.error_message()) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c <= 0x7e && c != '%') {
      msg += ch;
    } else {
      static constexpr char kHex[] = "0123456789ABCDEF";
      msg += {'%', kHex[c >> 4], kHex[c & 15]};
    }
  }
  std::string t = "grpc-status:" + std::to_string(static_cast<int>(st.error_code())) + "\r\n";
  if (!msg.empty()) t += "grpc-message:" + msg + "\r\n";
  return Frame(0x80, t);
}

void CorsHeaders(mg_connection* conn, const Gateway& g) {
  mg_printf(conn,
            "Access-Control-Allow-Origin: %s\r\n"
            "Access-Control-Expose-Headers: grpc-status, grpc-message\r\n",
            g.allow_origin.c_str());
}

/// The response head: 200 with a chunked gRPC-Web body (errors travel as grpc-status in the trailers).
void StartResponse(mg_connection* conn, const Gateway& g) {
  mg_printf(conn,
            "HTTP/1.1 200 OK\r\n"
            "Content-Type: application/grpc-web+proto\r\n"
            "Cache-Control: no-cache, no-store\r\n"
            "Transfer-Encoding: chunked\r\n");
  CorsHeaders(conn, g);
  mg_printf(conn, "\r\n");
}

bool Send(mg_connection* conn, const std::string& bytes) {
  return mg_send_chunk(conn, bytes.data(), static_cast<unsigned>(bytes.size())) > 0;
}

void Finish(mg_connection* conn, const grpc::Status& st) {
  Send(conn, Trailers(st));
  mg_send_chunk(conn, "", 0);
}

/// Reads the body: one gRPC-Web message frame. False (and *error) when it is not one.
bool ReadRequest(mg_connection* conn, std::string* message, std::string* error) {
  const mg_request_info* ri = mg_get_request_info(conn);
  if (ri->content_length > kMaxRequestBytes) {
    *error = "request over " + std::to_string(kMaxRequestBytes) + " bytes";
    return false;
  }
  std::string body;
  char buf[16384];
  int n;
  while ((n = mg_read(conn, buf, sizeof buf)) > 0) {
    body.append(buf, static_cast<std::size_t>(n));
    if (static_cast<long long>(body.size()) > kMaxRequestBytes) {
      *error = "request over " + std::to_string(kMaxRequestBytes) + " bytes";
      return false;
    }
  }
  if (body.size() < 5 || (static_cast<unsigned char>(body[0]) & 0x80) != 0) {
    *error = "the body is not a gRPC-Web message frame";
    return false;
  }
  const std::uint32_t len = (std::uint32_t(static_cast<unsigned char>(body[1])) << 24) |
                            (std::uint32_t(static_cast<unsigned char>(body[2])) << 16) |
                            (std::uint32_t(static_cast<unsigned char>(body[3])) << 8) |
                            std::uint32_t(static_cast<unsigned char>(body[4]));
  if (static_cast<unsigned char>(body[0]) != 0 || body.size() != 5 + std::size_t(len)) {
    *error = "the body is not exactly one uncompressed gRPC-Web message";
    return false;
  }
  *message = body.substr(5);
  return true;
}

void ForwardMetadata(mg_connection* conn, const Gateway& g, grpc::ClientContext& ctx) {
  for (const char* h : {"x-essgraph-dataset", "authorization"}) {
    if (std::strcmp(h, "authorization") == 0 && !g.forward_authorization) continue;
    if (const char* v = mg_get_header(conn, h)) ctx.AddMetadata(h, v);
  }
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                                          std::chrono::duration<double>(g.deadline_s)));
}

template <class Req, class Resp, class Call>
grpc::Status Unary(mg_connection* conn, Gateway& g, const std::string& bytes, Call call) {
  Req req;
  if (!req.ParseFromString(bytes))
    return client::InvalidArgument("request does not parse as " + Req::descriptor()->full_name());
  grpc::ClientContext ctx;
  ForwardMetadata(conn, g, ctx);
  Resp resp;
  grpc::Status st = call(&ctx, req, &resp);
  if (st.ok() && !Send(conn, Frame(0, resp.SerializeAsString())))
    return grpc::Status(grpc::StatusCode::CANCELLED, "the browser went away");
  return st;
}

grpc::Status Synthesize(mg_connection* conn, Gateway& g, const std::string& bytes) {
  v1::SynthesizeRequest req;
  if (!req.ParseFromString(bytes))
    return client::InvalidArgument("request does not parse as essgraph.v1.SynthesizeRequest");
  grpc::ClientContext ctx;
  ForwardMetadata(conn, g, ctx);
  if (!mg_get_header(conn, "x-essgraph-dataset")) ctx.AddMetadata("x-essgraph-dataset", req.dataset());
  auto reader = g.stub->Synthesize(&ctx, req);
  v1::SynthesizeResponse msg;
  std::string out;
  while (reader->Read(&msg)) {
    msg.SerializeToString(&out);
    if (!Send(conn, Frame(0, out))) {  // the browser went away: stop the server's stream
      ctx.TryCancel();
      while (reader->Read(&msg)) {
      }
      reader->Finish();
      return grpc::Status(grpc::StatusCode::CANCELLED, "the browser went away");
    }
  }
  return reader->Finish();
}

int HandleCall(mg_connection* conn, void* data) {
  auto& g = *static_cast<Gateway*>(data);
  const mg_request_info* ri = mg_get_request_info(conn);
  if (std::strcmp(ri->request_method, "OPTIONS") == 0) {  // CORS preflight
    mg_printf(conn, "HTTP/1.1 204 No Content\r\n");
    CorsHeaders(conn, g);
    mg_printf(conn,
              "Access-Control-Allow-Methods: POST, OPTIONS\r\n"
              "Access-Control-Allow-Headers: content-type, x-grpc-web, x-user-agent, grpc-timeout, authorization, "
              "x-essgraph-dataset\r\n"
              "Access-Control-Max-Age: 86400\r\nContent-Length: 0\r\n\r\n");
    return 204;
  }
  const std::string uri = ri->local_uri ? ri->local_uri : "";
  const char* type = mg_get_header(conn, "Content-Type");
  const std::string ctype = type ? type : "";
  if (std::strcmp(ri->request_method, "POST") != 0 ||
      (ctype != "application/grpc-web" && ctype != "application/grpc-web+proto")) {
    mg_send_http_error(conn, 415, "essgraph-web: POST application/grpc-web+proto here (got %s %s)", ri->request_method,
                       ctype.c_str());
    return 415;
  }
  ++g.calls;
  const auto t0 = std::chrono::steady_clock::now();
  std::string request, error;
  StartResponse(conn, g);
  grpc::Status st;
  const std::string method = uri.substr(uri.rfind('/') + 1);
  if (!ReadRequest(conn, &request, &error)) {
    st = client::InvalidArgument(error);
  } else if (method == "Synthesize") {
    st = Synthesize(conn, g, request);
  } else if (method == "ListDatasets") {
    st = Unary<v1::ListDatasetsRequest, v1::ListDatasetsResponse>(
        conn, g, request, [&](auto* c, const auto& q, auto* r) { return g.stub->ListDatasets(c, q, r); });
  } else if (method == "GetDataset") {
    st = Unary<v1::GetDatasetRequest, v1::GetDatasetResponse>(
        conn, g, request, [&](auto* c, const auto& q, auto* r) { return g.stub->GetDataset(c, q, r); });
  } else if (method == "GetServerStats") {
    st = Unary<v1::GetServerStatsRequest, v1::GetServerStatsResponse>(
        conn, g, request, [&](auto* c, const auto& q, auto* r) { return g.stub->GetServerStats(c, q, r); });
  } else {
    st = grpc::Status(grpc::StatusCode::UNIMPLEMENTED,
                      "essgraph-web carries ListDatasets, GetDataset, GetServerStats and Synthesize (gRPC-Web has no "
                      "client streaming, so Drive needs a gRPC client)");
  }
  Finish(conn, st);
  spdlog::info("{} {} status={} ms={:.1f}", method, ri->remote_addr, client::StatusCodeName(st.error_code()),
               client::MsSince(t0));
  return 200;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"essgraph-web: the preview page and gRPC-Web for browsers, forwarded to essgraph-server"};
  std::string listen = "127.0.0.1:8080", static_dir = ESSGRAPH_WEB_DEFAULT_DIR, allow_origin = "*";
  int threads = 64;
  client::ConnectionOptions conn;
  app.add_option("--listen", listen,
                 "HOST:PORT of the page and gRPC-Web (default 127.0.0.1:8080; port 0: any free port)");
  app.add_option("--server", conn.server, "HOST:PORT of essgraph-server (default localhost:50051)")
      ->envname("ESSGRAPH_SERVER");
  app.add_option("--static", static_dir, "folder of the page's files (default: the build's web/ folder)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--allow-origin", allow_origin, "CORS: origins allowed to call (default *)");
  app.add_option("--threads", threads, "concurrent calls (each stream holds one; default 64)")
      ->check(CLI::Range(2, 4096));
  app.add_option("--deadline-s", conn.deadline_s, "deadline of each forwarded call in seconds (default 600)")
      ->check(CLI::PositiveNumber);
  conn.deadline_s = 600;
  client::AddSecurityOptions(app, conn.security);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (grpc::Status st = client::LoadSecurity(conn.security); !st.ok()) return client::ReportError(st) + 1;

  Gateway g;
  g.stub = v1::EssGraph::NewStub(client::MakeChannel(conn));
  g.allow_origin = allow_origin;
  g.deadline_s = conn.deadline_s;
  g.forward_authorization = conn.security.token.empty();

  mg_init_library(0);
  const std::string thread_count = std::to_string(threads);
  const char* options[] = {"listening_ports",
                           listen.c_str(),
                           "document_root",
                           static_dir.c_str(),
                           "num_threads",
                           thread_count.c_str(),
                           "enable_directory_listing",
                           "no",
                           "additional_header",
                           "X-Content-Type-Options: nosniff",
                           nullptr};
  mg_callbacks callbacks{};
  mg_context* ctx = mg_start(&callbacks, &g, options);
  if (!ctx) {
    std::fprintf(stderr, "essgraph-web: cannot listen on %s\n", listen.c_str());
    return 1;
  }
  mg_set_request_handler(ctx, "/essgraph.v1.EssGraph/", HandleCall, &g);
  mg_server_port ports[4];
  const int n = mg_get_server_ports(ctx, 4, ports);
  const int port = n > 0 ? ports[0].port : 0;
  spdlog::info("essgraph-web on http://{}:{}/ (page: {}), gRPC-Web to {}", listen.substr(0, listen.rfind(':')), port,
               static_dir, conn.server);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  mg_stop(ctx);
  mg_exit_library();
  spdlog::info("stopped after {} calls", g.calls.load());
  return 0;
}
