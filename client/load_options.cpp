#include "load_options.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "client_common.h"
#include "constraint_json.h"
#include "essgraph/base/json_error.h"
#include "essgraph/v1/essgraph.grpc.pb.h"

namespace essgraph::load {
namespace {

namespace fs = std::filesystem;
namespace v1 = essgraph::v1;
using client::InvalidArgument;
using nlohmann::json;

void ApplyCommon(std::uint32_t frames, std::uint32_t bits, std::uint32_t budget_ms, bool live,
                 v1::SynthesizeRequest* req) {
  req->mutable_encoding()->set_quantization_bits(bits);  // encoding UNSPECIFIED: the server's default
  if (live) req->set_live(true);
  if (frames > 0) {
    req->mutable_range()->set_first(0);
    req->mutable_range()->set_count(frames);
  }
  req->set_search_budget_ms(budget_ms);
}

std::uint32_t U32Field(const json& e, const char* key, std::uint32_t fallback, const std::string& where,
                       grpc::Status* st) {
  if (!e.contains(key)) return fallback;
  const json& v = e.at(key);
  if (!v.is_number_unsigned() || v.get<std::uint64_t>() > 0xFFFFFFFFull) {
    *st = InvalidArgument(where + ": '" + key + "' must be a non-negative integer");
    return fallback;
  }
  return v.get<std::uint32_t>();
}

/// One entry of a mix file: {"dataset": NAME, "path": FILE | {...}, "poses": FILE | {...}, "weight": w,
/// "frames": n, "bits": b, "budget_ms": ms}; exactly one of path / poses.
grpc::Status ParseMixEntry(const LoadOptions& opt, const json& e, const fs::path& base, const std::string& where,
                           RequestTemplate* t) {
  if (!e.is_object()) return InvalidArgument(where + ": an entry must be an object");
  const bool has_path = e.contains("path"), has_poses = e.contains("poses");
  if (has_path == has_poses) return InvalidArgument(where + ": give exactly one of 'path' or 'poses'");
  t->request.set_dataset(opt.dataset);
  if (e.contains("dataset")) {
    if (!e.at("dataset").is_string() || e.at("dataset").get<std::string>().empty())
      return InvalidArgument(where + ": 'dataset' must be a non-empty string");
    t->request.set_dataset(e.at("dataset").get<std::string>());
  }
  if (e.contains("weight")) {
    if (!e.at("weight").is_number() || !(e.at("weight").get<double>() > 0) ||
        !std::isfinite(e.at("weight").get<double>()))
      return InvalidArgument(where + ": 'weight' must be a positive number");
    t->weight = e.at("weight").get<double>();
  }
  const json& c = has_path ? e.at("path") : e.at("poses");
  grpc::Status st;
  if (c.is_string()) {
    const fs::path file =
        fs::path(c.get<std::string>()).is_absolute() ? fs::path(c.get<std::string>()) : base / c.get<std::string>();
    st = has_path ? client::LoadPathFile(file.string(), t->request.mutable_path())
                  : client::LoadPosesFile(file.string(), t->request.mutable_poses());
    t->label = std::string(has_path ? "path:" : "poses:") + file.filename().string();
  } else if (c.is_object()) {
    st = has_path ? client::ParsePathText(c.dump(), t->request.mutable_path())
                  : client::ParsePosesText(c.dump(), base.string(), t->request.mutable_poses());
    if (!st.ok()) st = InvalidArgument(where + ": " + st.error_message());
    t->label = std::string(has_path ? "path:" : "poses:") + "inline";
  } else {
    return InvalidArgument(where + ": '" + std::string(has_path ? "path" : "poses") +
                           "' must be a file name or an object");
  }
  if (!st.ok()) return st;
  grpc::Status field;
  const std::uint32_t frames = U32Field(e, "frames", opt.frames, where, &field);
  const std::uint32_t bits = U32Field(e, "bits", opt.bits, where, &field);
  const std::uint32_t budget = U32Field(e, "budget_ms", opt.budget_ms, where, &field);
  if (!field.ok()) return field;
  ApplyCommon(frames, bits, budget, opt.live, &t->request);
  return grpc::Status::OK;
}

grpc::Status LoadMix(const LoadOptions& opt, std::vector<RequestTemplate>* out) {
  std::string text;
  if (grpc::Status st = client::ReadFileBytes(opt.mix_file, &text); !st.ok()) return st;
  std::string syntax;
  std::optional<json> parsed = ParseJsonText(text, &syntax);
  if (!parsed) return InvalidArgument(opt.mix_file + ": " + syntax);
  json j = std::move(*parsed);
  if (j.is_object() && j.contains("requests")) j = j.at("requests");
  if (!j.is_array() || j.empty())
    return InvalidArgument(opt.mix_file + ": expected a non-empty list of {dataset, path|poses, weight}");
  const fs::path base = fs::path(opt.mix_file).parent_path();
  for (std::size_t i = 0; i < j.size(); ++i) {
    RequestTemplate t;
    const std::string where = opt.mix_file + ": [" + std::to_string(i) + "]";
    if (grpc::Status st = ParseMixEntry(opt, j[i], base, where, &t); !st.ok()) return st;
    out->push_back(std::move(t));
  }
  return grpc::Status::OK;
}

}  // namespace

grpc::Status BuildTemplates(const LoadOptions& opt, std::vector<RequestTemplate>* out) {
  out->clear();
  if (!opt.path_file.empty()) {
    RequestTemplate t;
    t.label = "path:" + fs::path(opt.path_file).filename().string();
    t.request.set_dataset(opt.dataset);
    if (grpc::Status st = client::LoadPathFile(opt.path_file, t.request.mutable_path()); !st.ok()) return st;
    ApplyCommon(opt.frames, opt.bits, opt.budget_ms, opt.live, &t.request);
    out->push_back(std::move(t));
  }
  if (!opt.poses_file.empty()) {
    RequestTemplate t;
    t.label = "poses:" + fs::path(opt.poses_file).filename().string();
    t.request.set_dataset(opt.dataset);
    if (grpc::Status st = client::LoadPosesFile(opt.poses_file, t.request.mutable_poses()); !st.ok()) return st;
    ApplyCommon(opt.frames, opt.bits, opt.budget_ms, opt.live, &t.request);
    out->push_back(std::move(t));
  }
  if (!opt.mix_file.empty())
    if (grpc::Status st = LoadMix(opt, out); !st.ok()) return st;
  if (out->empty()) return InvalidArgument("no requests: give --path, --poses or --mix");
  return grpc::Status::OK;
}

v1::SynthesizeRequest VaryRequest(const v1::SynthesizeRequest& t, double u1, double u2, double u3) {
  v1::SynthesizeRequest r = t;
  if (r.has_path()) {
    v1::PathConstraint* p = r.mutable_path();
    const double yaw = 2 * M_PI * u1, scale = 0.8 + 0.45 * u2;
    const double c = std::cos(yaw) * scale, s = std::sin(yaw) * scale;
    auto turn = [&](double& x, double& z, double x0, double z0) {
      const double dx = x - x0, dz = z - z0;
      x = x0 + c * dx + s * dz;
      z = z0 - s * dx + c * dz;
    };
    if (p->points_xyz_size() >= 3) {
      const double x0 = p->points_xyz(0), z0 = p->points_xyz(2);
      for (int i = 0; i + 2 < p->points_xyz_size(); i += 3) {
        double x = p->points_xyz(i), z = p->points_xyz(i + 2);
        turn(x, z, x0, z0);
        p->set_points_xyz(i, x);
        p->set_points_xyz(i + 2, z);
      }
    } else if (p->points_size() > 0) {
      const double x0 = p->points(0).x(), z0 = p->points(0).z();
      for (auto& v : *p->mutable_points()) {
        double x = v.x(), z = v.z();
        turn(x, z, x0, z0);
        v.set_x(x);
        v.set_z(z);
      }
    }
    for (auto& b : *p->mutable_behaviours()) {
      b.set_from_m(b.from_m() * scale);
      b.set_to_m(b.to_m() * scale);
    }
  } else if (r.has_poses()) {
    const double scale = 0.85 + 0.3 * u3;
    for (auto& pt : *r.mutable_poses()->mutable_poses()) pt.set_time_s(pt.time_s() * scale);
  }
  return r;
}

grpc::Status ValidateOptions(const LoadOptions& opt) {
  if (opt.concurrency == 0) return InvalidArgument("--concurrency must be at least 1");
  if (opt.connections == 0) return InvalidArgument("--connections must be at least 1");
  if (opt.connections > opt.concurrency)
    return InvalidArgument("--connections (" + std::to_string(opt.connections) + ") is more than --concurrency (" +
                           std::to_string(opt.concurrency) + "): some connections would carry no stream");
  if (!(opt.duration_s >= 0) || !std::isfinite(opt.duration_s)) return InvalidArgument("--duration must be >= 0");
  if (!(opt.warmup_s >= 0) || !std::isfinite(opt.warmup_s)) return InvalidArgument("--warmup must be >= 0");
  if (!(opt.rate >= 0) || !std::isfinite(opt.rate)) return InvalidArgument("--rate must be >= 0");
  if (!(opt.ramp_s >= 0) || !std::isfinite(opt.ramp_s)) return InvalidArgument("--ramp must be >= 0");
  if (!(opt.backoff_ms >= 0) || !std::isfinite(opt.backoff_ms)) return InvalidArgument("--backoff-ms must be >= 0");
  if (opt.slow_readers > opt.concurrency)
    return InvalidArgument("--slow-readers (" + std::to_string(opt.slow_readers) + ") is more than --concurrency");
  if (opt.slow_readers > 0 && !(opt.slow_fps > 0)) return InvalidArgument("--slow-readers needs --slow-fps > 0");
  if (!(opt.cancel_fraction >= 0 && opt.cancel_fraction <= 1))
    return InvalidArgument("--cancel-fraction must be in [0, 1]");
  if (opt.cancel_random && opt.cancel_after < 0) return InvalidArgument("--cancel-random needs --cancel-after");
  if (!(opt.deadline_s > 0)) return InvalidArgument("--deadline-s must be > 0");
  if (!(opt.sample_interval_s > 0)) return InvalidArgument("--sample-interval must be > 0");
  if (opt.burst && opt.warmup_s > 0) return InvalidArgument("--burst starts every stream at once: no --warmup");
  if (opt.burst && opt.ramp_s > 0) return InvalidArgument("--burst starts every stream at once: no --ramp");
  if (opt.burst && opt.rate > 0) return InvalidArgument("--burst starts every stream at once: no --rate");
  if (opt.steer_every_s && !(*opt.steer_every_s > 0 && std::isfinite(*opt.steer_every_s)))
    return InvalidArgument("--steer-every must be a number of seconds > 0");
  return grpc::Status::OK;
}

void ResolveDefaults(LoadOptions* opt) {
  if (opt->duration_s > 0 || opt->requests > 0) return;
  if (opt->burst)
    opt->requests = opt->concurrency;
  else
    opt->duration_s = 10;
}

grpc::Status ValidateTemplates(const LoadOptions& opt, const std::vector<RequestTemplate>& templates) {
  if (!opt.steer_every_s) return grpc::Status::OK;
  for (const RequestTemplate& t : templates)
    if (!t.request.has_path())
      return InvalidArgument("--steer-every steers along paths: request '" + t.label + "' is not a path");
  return grpc::Status::OK;
}

double PathLength(const v1::PathConstraint& p) {
  double length = 0;
  const auto& xyz = p.points_xyz();
  for (int i = 3; i + 2 < xyz.size(); i += 3) length += std::hypot(xyz[i] - xyz[i - 3], xyz[i + 2] - xyz[i - 1]);
  for (int i = 1; i < p.points_size(); ++i)
    length += std::hypot(p.points(i).x() - p.points(i - 1).x(), p.points(i).z() - p.points(i - 1).z());
  return length;
}

v1::PathConstraint SteerPath(const v1::PathConstraint& tmpl, double travelled_m, const client::CharacterFrame& frame,
                             double turn_rad, double min_length_m) {
  const double length = std::max(min_length_m, PathLength(tmpl) - travelled_m);
  std::vector<double> xyz = client::LocalArc(length, turn_rad);
  client::LocalToWorld(frame, xyz);
  v1::PathConstraint p;
  p.mutable_points_xyz()->Add(xyz.begin(), xyz.end());
  for (const v1::BehaviourInterval& b : tmpl.behaviours()) {
    const double from = std::max(0.0, b.from_m() - travelled_m), to = std::min(length, b.to_m() - travelled_m);
    if (!(to > from)) continue;
    v1::BehaviourInterval* nb = p.add_behaviours();
    nb->set_label(b.label());
    nb->set_from_m(from);
    nb->set_to_m(to);
  }
  p.set_speed_mps(tmpl.speed_mps());
  return p;
}

grpc::Status LearnTopologyHashes(const LoadOptions& opt, std::vector<RequestTemplate>* templates) {
  auto stub = v1::EssGraph::NewStub(client::MakeChannel(opt.server, opt.security, grpc::ChannelArguments()));
  std::map<std::string, std::uint64_t> hash;
  for (RequestTemplate& t : *templates) {
    const std::string& name = t.request.dataset();
    if (!hash.count(name)) {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      v1::GetDatasetRequest req;
      req.set_name(name);
      v1::GetDatasetResponse resp;
      if (grpc::Status st = stub->GetDataset(&ctx, req, &resp); !st.ok())
        return client::Error(st.error_code(), "GetDataset " + name + ": " + st.error_message());
      hash[name] = resp.dataset().content_hash();
    }
    t.request.set_topology_hash(hash[name]);
  }
  return grpc::Status::OK;
}

}  // namespace essgraph::load
