// essgraph-client datasets / stats / health: one unary call each, printed as text or JSON.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace essgraph::client {
namespace {

namespace v1 = essgraph::v1;
namespace health = grpc::health::v1;
using nlohmann::json;

const char* GraphStateName(v1::GraphState s) {
  switch (s) {
    case v1::GRAPH_STATE_BUILDING:
      return "building";
    case v1::GRAPH_STATE_READY:
      return "ready";
    case v1::GRAPH_STATE_FAILED:
      return "failed";
    default:
      return "unspecified";
  }
}

std::string Hex16(std::uint64_t v) {
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

json Vec3Json(const v1::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

json ClipJson(const v1::ClipInfo& c) {
  return {{"name", c.name()},
          {"frames", c.frames()},
          {"fps", c.fps()},
          {"labels", json(std::vector<std::string>(c.labels().begin(), c.labels().end()))},
          {"cyclic", c.cyclic()},
          {"duration_s", c.duration_s()},
          {"root_path_m", c.root_path_m()},
          {"first_frame", c.first_frame()}};
}

json DatasetJson(const v1::DatasetInfo& d) {
  json clips = json::array();
  for (const v1::ClipInfo& c : d.clips()) clips.push_back(ClipJson(c));
  return {{"name", d.name()},
          {"source", d.source()},
          {"vertices", d.vertex_count()},
          {"triangles", d.triangle_count()},
          {"frames", d.frame_count()},
          {"content_hash", Hex16(d.content_hash())},
          {"bbox", {{"min", Vec3Json(d.bbox().min())}, {"max", Vec3Json(d.bbox().max())}}},
          {"graph",
           {{"state", GraphStateName(d.graph_status().state())},
            {"progress", d.graph_status().progress()},
            {"message", d.graph_status().message()}}},
          {"clips", clips}};
}

std::string Labels(const v1::ClipInfo& c) {
  std::string s;
  for (const std::string& l : c.labels()) s += (s.empty() ? "" : ",") + l;
  return s.empty() ? "-" : s;
}

void PrintDataset(const v1::DatasetInfo& d) {
  const v1::GraphStatus& g = d.graph_status();
  std::printf("%s: %u vertices, %u triangles, %u frames, %d clips; graph %s", d.name().c_str(), d.vertex_count(),
              d.triangle_count(), d.frame_count(), d.clips_size(), GraphStateName(g.state()));
  if (g.state() == v1::GRAPH_STATE_BUILDING) std::printf(" %.0f%%", 100.0 * g.progress());
  if (!g.message().empty()) std::printf(" (%s)", g.message().c_str());
  std::printf("\n");
  for (const v1::ClipInfo& c : d.clips())
    std::printf("  %-20s %5u frames  %5.1f fps  %6.2f s  first frame %-6u labels %s%s\n", c.name().c_str(), c.frames(),
                c.fps(), c.duration_s(), c.first_frame(), Labels(c).c_str(), c.cyclic() ? "  cyclic" : "");
}

json StatsJson(const v1::GetServerStatsResponse& s) {
  return {{"resident_memory_bytes", s.resident_memory_bytes()},
          {"open_streams", s.open_streams()},
          {"max_streams", s.max_streams()},
          {"streams_total", s.streams_total()},
          {"frames_total", s.frames_total()},
          {"bytes_total", s.bytes_total()},
          {"uptime_s", s.uptime_s()},
          {"encode_cache_bytes", s.encode_cache_bytes()},
          {"encode_cache_hits", s.encode_cache_hits()},
          {"encode_cache_misses", s.encode_cache_misses()},
          {"plan_threads", s.plan_threads()},
          {"plans_queued", s.plans_queued()},
          {"plans_running", s.plans_running()},
          {"dataset_header_streams", s.dataset_header_streams()}};
}

const char* ServingName(health::HealthCheckResponse::ServingStatus s) {
  switch (s) {
    case health::HealthCheckResponse::SERVING:
      return "SERVING";
    case health::HealthCheckResponse::NOT_SERVING:
      return "NOT_SERVING";
    case health::HealthCheckResponse::SERVICE_UNKNOWN:
      return "SERVICE_UNKNOWN";
    default:
      return "UNKNOWN";
  }
}

}  // namespace

int RunDatasets(const ConnectionOptions& conn, bool as_json) {
  auto stub = v1::EssGraph::NewStub(MakeChannel(conn));
  grpc::ClientContext ctx;
  SetDeadline(ctx, conn);
  v1::ListDatasetsResponse resp;
  if (grpc::Status st = stub->ListDatasets(&ctx, v1::ListDatasetsRequest(), &resp); !st.ok()) return ReportError(st);
  if (as_json) {
    json all = json::array();
    for (const v1::DatasetInfo& d : resp.datasets()) all.push_back(DatasetJson(d));
    std::printf("%s\n", json{{"datasets", all}}.dump(2).c_str());
    return 0;
  }
  if (resp.datasets().empty()) std::printf("no datasets\n");
  for (const v1::DatasetInfo& d : resp.datasets()) PrintDataset(d);
  return 0;
}

int RunStats(const ConnectionOptions& conn, bool as_json) {
  auto stub = v1::EssGraph::NewStub(MakeChannel(conn));
  grpc::ClientContext ctx;
  SetDeadline(ctx, conn);
  v1::GetServerStatsResponse resp;
  if (grpc::Status st = stub->GetServerStats(&ctx, v1::GetServerStatsRequest(), &resp); !st.ok())
    return ReportError(st);
  const json j = StatsJson(resp);
  if (as_json) {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  for (const auto& [key, value] : j.items()) std::printf("%-22s %s\n", key.c_str(), value.dump().c_str());
  return 0;
}

int RunHealth(const ConnectionOptions& conn, const std::string& service) {
  auto stub = health::Health::NewStub(MakeChannel(conn));
  grpc::ClientContext ctx;
  SetDeadline(ctx, conn);
  health::HealthCheckRequest req;
  req.set_service(service);
  health::HealthCheckResponse resp;
  if (grpc::Status st = stub->Check(&ctx, req, &resp); !st.ok()) return ReportError(st);
  std::printf("%s\n", ServingName(resp.status()));
  return resp.status() == health::HealthCheckResponse::SERVING ? 0 : 1;
}

}  // namespace essgraph::client
