// Prometheus metrics (--metrics-listen) on a real server in-process: the endpoint is scraped over HTTP
// as Prometheus does, its text parses as the exposition format, and its numbers are those of the
// traffic the test made (calls by method and status, frames and bytes, first frames and gaps, plan
// jobs, caches, graph state).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "in_process_server.h"
#include "stream_util.h"

namespace essgraph::server {
namespace {

/// GET http://127.0.0.1:port/path; the body ("" on failure). HTTP/1.0, so the server closes at the end.
std::string HttpGet(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string response;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string req = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (::send(fd, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size())) {
      char buf[8192];
      ssize_t n;
      while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) response.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  const auto body = response.find("\r\n\r\n");
  if (response.rfind("HTTP/1.", 0) != 0 || response.find(" 200 ") == std::string::npos || body == std::string::npos)
    return "";
  return response.substr(body + 4);
}

/// The samples of an exposition text: "name{k="v",...}" (labels as written) -> value. Fails the test
/// on a line that is neither a comment nor a sample.
std::map<std::string, double> Samples(const std::string& text) {
  static const std::regex sample(R"(^([a-zA-Z_:][a-zA-Z0-9_:]*(\{[^}]*\})?) (-?[0-9.eE+-]+|[Nn][Aa][Nn]|[+-]Inf)$)");
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::smatch m;
    if (!std::regex_match(line, m, sample)) {
      ADD_FAILURE() << "not a Prometheus sample: " << line;
      continue;
    }
    out[m[1]] = std::stod(m[3]);
  }
  return out;
}

double At(const std::map<std::string, double>& s, const std::string& key) {
  const auto it = s.find(key);
  if (it == s.end()) {
    ADD_FAILURE() << "no sample " << key;
    return -1;
  }
  return it->second;
}

class Metrics : public inproc::SharedServerTest<Metrics> {
 public:
  static ServerOptions Options() {
    ServerOptions o;
    o.metrics_listen = "127.0.0.1:0";
    return o;
  }
};

TEST_F(Metrics, TheScrapeCountsTheTrafficItSaw) {
  ASSERT_GT(server_->metrics_port(), 0);
  auto stub = v1::EssGraph::NewStub(channel_);
  const e2e::Received clip = e2e::Receive(*stub, inproc::WalkRequest(3.0));
  ASSERT_TRUE(clip.status.ok()) << clip.status.error_message();
  v1::SynthesizeRequest unknown = inproc::WalkRequest(3.0);
  unknown.set_dataset("nobody");
  EXPECT_EQ(e2e::Receive(*stub, unknown).status.error_code(), grpc::StatusCode::NOT_FOUND);
  {
    grpc::ClientContext ctx;
    v1::ListDatasetsResponse resp;
    ASSERT_TRUE(stub->ListDatasets(&ctx, {}, &resp).ok());
  }
  double bytes = 0;
  for (const v1::Frame& f : clip.frames) bytes += double(f.draco().size());
  const double frames = double(clip.frames.size());

  // A stream's call ends on the server just after the client read its status: poll until it has.
  std::map<std::string, double> s;
  for (int i = 0; i < 100; ++i) {
    s = Samples(HttpGet(server_->metrics_port(), "/metrics"));
    if (s[R"(essgraph_requests_total{code="NOT_FOUND",method="Synthesize"})"] == 1 && s["essgraph_streams_open"] == 0)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(s.empty()) << "nothing scraped from port " << server_->metrics_port();
  EXPECT_EQ(At(s, R"(essgraph_requests_total{code="OK",method="Synthesize"})"), 1);
  EXPECT_EQ(At(s, R"(essgraph_requests_total{code="NOT_FOUND",method="Synthesize"})"), 1);
  EXPECT_EQ(At(s, R"(essgraph_requests_total{code="OK",method="ListDatasets"})"), 1);
  EXPECT_EQ(At(s, R"(essgraph_frames_sent_total{method="Synthesize"})"), frames);
  EXPECT_EQ(At(s, R"(essgraph_frame_bytes_sent_total{method="Synthesize"})"), bytes);
  EXPECT_EQ(At(s, R"(essgraph_frames_sent_total{method="Drive"})"), 0);
  EXPECT_EQ(At(s, R"(essgraph_time_to_first_frame_seconds_count{method="Synthesize"})"), 1);
  EXPECT_GT(At(s, R"(essgraph_time_to_first_frame_seconds_sum{method="Synthesize"})"), 0);
  EXPECT_EQ(At(s, R"(essgraph_frame_gap_seconds_count{method="Synthesize"})"), frames - 1);
  EXPECT_EQ(At(s, R"(essgraph_frame_gap_seconds_bucket{method="Synthesize",le="+Inf"})"), frames - 1);
  EXPECT_EQ(At(s, R"(essgraph_plan_search_seconds_count{kind="first"})"), 1);  // the unknown dataset is not planned
  EXPECT_EQ(At(s, R"(essgraph_plan_queue_seconds_count{kind="first"})"), 1);
  EXPECT_EQ(At(s, "essgraph_streams_open"), 0);
  EXPECT_EQ(At(s, "essgraph_streams_max"), 64);
  EXPECT_EQ(At(s, "essgraph_plan_queue_length"), 0);
  EXPECT_GE(At(s, R"(essgraph_encode_cache_lookups_total{result="hit"})") +
                At(s, R"(essgraph_encode_cache_lookups_total{result="miss"})"),
            frames);
  EXPECT_GT(At(s, "essgraph_encode_cache_bytes"), 0);
  EXPECT_EQ(At(s, "essgraph_plan_cache_plans"), 1);
  EXPECT_EQ(At(s, R"(essgraph_graph_ready{dataset="builtin"})"), 1);
  EXPECT_EQ(At(s, R"(essgraph_graph_build_progress{dataset="builtin"})"), 1);
  EXPECT_EQ(At(s, R"(essgraph_graph_failed{dataset="builtin"})"), 0);
  EXPECT_GT(At(s, "essgraph_resident_memory_bytes"), 10e6);
}

TEST(MetricsEndpoint, AnAddressInUseStopsTheStartWithAMessage) {
  ServerOptions o;
  o.metrics_listen = "127.0.0.1:0";
  auto first = inproc::StartSeededServer(o);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  o.metrics_listen = "127.0.0.1:" + std::to_string((*first)->metrics_port());
  auto second = inproc::StartSeededServer(o);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find("--metrics-listen"), std::string::npos) << second.status().ToString();
}

}  // namespace
}  // namespace essgraph::server
