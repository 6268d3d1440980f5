// Frames of a real stream on the wire (issue 5): the built-in character along
// docs/examples/walk_then_run.json, every frame, exactly as essgraph-server sends them (the server's
// SynthSession), in the two order-preserving encodings at 11 / 12 / 14 / 16 bits, in one run:
//   Seq   FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD (each frame alone, per-frame quantisation cube)
//   Grid  FRAME_ENCODING_TEMPORAL_GRID (the default: keyframes + first/second-order deltas on the
//         dataset's fixed grid, keyframe interval 30)
//
// Counters of BM_StreamSize (one pass, no timing of interest):
//   bits_per_vertex  Frame.draco payload per frame, bits per vertex
//   wire_bpv         whole SynthesizeResponse messages per frame (Frame fields + protobuf framing),
//                    with the Header message (topology, plan, trajectory) amortised over the frames
//   ratio_vs_raw     96 / wire_bpv (raw float32 positions: 12 bytes per vertex)
//   max_err_mm       max |decoded - plan| per coordinate in the frames' local coordinates, mm
//   bound_mm         the documented bound: Grid step / 2; Seq max over frames of range / 2^bits
//   world_err_mm     max Euclidean distance decoded -> plan frame in world space (placement applied as
//                    the clients do; the plan's frames from MotionStream, blends placed from target
//                    coordinates), mm
//   keyframes, second_order: Grid frames of each kind
// BM_StreamEncode / BM_StreamDecode: the codec work per frame (per_frame: CPU seconds per frame) over
//   the same frames:
//   encode = Seq EncodePositions; Grid QuantiseToGrid + EncodeKeyframe / EncodeDelta (both orders tried
//   where the server tries both), with the stream's own keyframe decisions. Synthesis of blends is not
//   included (it is cached per (edge, step) and measured elsewhere). Decode = FrameStreamDecoder::Decode
//   (Draco + integer reconstruction + dequantisation), what a client does per frame.
// BM_KeyframePolicy (14 bits, codec only): payload bits per vertex if keyframes were placed otherwise,
//   to justify the server's choice: 0 = the server's (first, segment starts, placement changes, every
//   30), 1 = without the segment-start rule, 2..5 = intervals 10 / 60 / 120 / never.
//
// Needs the built-in graph: <build>/testdata/builtin_default.esg (ctest -R build_builtin_graph makes it;
// ESSGRAPH_TEST_DATA overrides the folder); otherwise the graph is built first (minutes).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/data/builtin.h"
#include "essgraph/data/dataset_file.h"
#include "essgraph/graph/graph_file.h"
#include "essgraph/graph/graph_load.h"
#include "essgraph/synth/constraints.h"
#include "essgraph/synth/motion_stream.h"
#include "synth_session.h"

namespace {

namespace fs = std::filesystem;
namespace codec = essgraph::codec;
namespace v1 = essgraph::v1;
using essgraph::server::ServingDataset;

constexpr int kEncodings[] = {v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD, v1::FRAME_ENCODING_TEMPORAL_GRID};

std::shared_ptr<const ServingDataset> Serving() {
  static const std::shared_ptr<const ServingDataset> sd = []() -> std::shared_ptr<const ServingDataset> {
    auto s = std::make_shared<ServingDataset>();
    s->dataset = essgraph::BuiltinDataset();
    s->content_hash = essgraph::DatasetContentHash(s->dataset);
    const char* dir = std::getenv("ESSGRAPH_TEST_DATA");
    const fs::path graph = fs::path(dir ? dir : ESSGRAPH_TEST_DATA_DEFAULT) / "builtin_default.esg";
    auto loaded = essgraph::LoadOrBuildGraph(s->dataset, graph, essgraph::LoadOrBuildOptions{.write = false});
    if (!loaded.ok()) return nullptr;
    s->graph = std::move(loaded->graph);
    auto idx = essgraph::BuildSynthesisIndex(s->dataset, s->graph);
    const essgraph::Dataset& ds = s->dataset;
    auto ctx = essgraph::InterpolationContext::Create(ds.topology, ds.clips[0].frame(0));
    if (!idx.ok() || !ctx.ok()) return nullptr;
    s->index = std::move(*idx);
    s->interpolation.emplace(std::move(*ctx));
    return s;
  }();
  return sd;
}

// docs/examples/walk_then_run.json as the request essgraph-client would send for it.
v1::SynthesizeRequest Request(int encoding, int bits) {
  v1::SynthesizeRequest req;
  req.set_dataset("builtin");
  std::ifstream f(fs::path(ESSGRAPH_SOURCE_DIR) / "docs" / "examples" / "walk_then_run.json");
  std::stringstream text;
  text << f.rdbuf();
  auto path = essgraph::ParsePathJson(text.str());
  if (!path.ok()) return req;
  for (const Eigen::Vector3d& p : path->points)
    for (int k = 0; k < 3; ++k) req.mutable_path()->add_points_xyz(p[k]);
  for (const essgraph::BehaviourInterval& b : path->behaviours) {
    auto* pb = req.mutable_path()->add_behaviours();
    pb->set_label(b.label);
    pb->set_from_m(b.from_m);
    pb->set_to_m(b.to_m);
  }
  req.mutable_path()->set_speed_mps(path->speed_mps);
  req.mutable_encoding()->set_quantization_bits(static_cast<std::uint32_t>(bits));
  req.mutable_encoding()->set_encoding(static_cast<v1::FrameEncoding>(encoding));
  req.set_search_budget_ms(10000);  // every horizon completes: the same plan in every run
  return req;
}

struct Stream {
  bool ok = false;
  v1::Header header;
  std::vector<v1::Frame> frames;
};

// The server's frames for (encoding, bits), made once.
const Stream& Streamed(int encoding, int bits) {
  static std::map<std::pair<int, int>, Stream> memo;
  Stream& s = memo[{encoding, bits}];
  if (s.ok || !Serving()) return s;
  essgraph::server::EncodedFrameCache cache(std::size_t(1) << 30);
  auto session = essgraph::server::SynthSession::Create(Serving(), Request(encoding, bits), &cache,
                                                        essgraph::server::SessionLimits{});
  if (!session.ok()) return s;
  s.header = (*session)->header();
  while (!(*session)->done()) {
    auto f = (*session)->Next();
    if (!f.ok()) return s;
    s.frames.push_back(std::move(*f));
  }
  s.ok = true;
  return s;
}

// The plan's frames computed independently of the server: local coordinates (what is encoded) and
// world (MotionStream; blends: the target-coordinate blend placed, which MotionStream matches to float
// rounding).
struct PlanFrames {
  std::vector<std::vector<float>> local, world;
};
const PlanFrames& Plan() {
  static const PlanFrames plan = [] {
    PlanFrames out;
    const auto sd = Serving();
    if (!sd) return out;
    const v1::SynthesizeRequest req = Request(v1::FRAME_ENCODING_TEMPORAL_GRID, 14);
    auto path = essgraph::server::PathFromProto(req.path());
    if (!path.ok()) return out;
    auto p = essgraph::PlanPath(sd->dataset, sd->graph, sd->index, *path,
                                essgraph::SearchOptionsForBudget(req.search_budget_ms()));
    if (!p.ok()) return out;
    auto meta = essgraph::MotionStream::Create(sd->dataset, sd->graph, sd->index, *sd->interpolation, *p);
    auto world = essgraph::MotionStream::Create(sd->dataset, sd->graph, sd->index, *sd->interpolation, *p);
    if (!meta.ok() || !world.ok()) return out;
    while (!meta->done()) {
      auto m = meta->Next(false);
      auto w = world->Next(true);
      if (!m.ok() || !w.ok()) return PlanFrames{};
      essgraph::FramePositions local;
      if (m->blended) {
        auto l = essgraph::TransitionFrameLocal(sd->dataset, sd->graph, sd->index, *sd->interpolation,
                                                std::size_t(m->edge), m->step);
        if (!l.ok()) return PlanFrames{};
        local = std::move(*l);
      } else {
        local = essgraph::FramePositions(sd->dataset.frame(essgraph::FrameId(m->source)));
      }
      const essgraph::FramePositions placed =
          m->blended ? essgraph::PlaceFrame(essgraph::FrameView(local.data(), local.rows(), 3), m->placement)
                     : w->positions;
      out.local.emplace_back(local.data(), local.data() + local.size());
      out.world.emplace_back(placed.data(), placed.data() + placed.size());
    }
    return out;
  }();
  return plan;
}

std::span<const std::uint8_t> Bytes(const v1::Frame& f) {
  return {reinterpret_cast<const std::uint8_t*>(f.draco().data()), f.draco().size()};
}

essgraph::Status Start(codec::FrameStreamDecoder& dec, const v1::Header& h) {
  return dec.Start(static_cast<codec::FrameEncoding>(h.encoding().encoding()), h.vertex_count(), h.grid_step_m());
}

void Place(const v1::Placement& p, std::vector<float>& xyz) {  // as client/frame_output.cpp does
  const double c = std::cos(p.yaw_rad()), s = std::sin(p.yaw_rad());
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const double x = xyz[i], z = xyz[i + 2];
    xyz[i] = static_cast<float>(c * x + s * z + p.x_m());
    xyz[i + 2] = static_cast<float>(-s * x + c * z + p.z_m());
  }
}

// args: encoding, bits
void BM_StreamSize(benchmark::State& state) {
  const int encoding = int(state.range(0)), bits = int(state.range(1));
  const Stream& s = Streamed(encoding, bits);
  const PlanFrames& plan = Plan();
  if (!s.ok || plan.local.size() != s.frames.size()) return state.SkipWithError("no stream (graph or plan missing)");
  for (auto _ : state) benchmark::DoNotOptimize(s.frames.size());
  const double nv = s.header.vertex_count(), frames = double(s.frames.size());
  v1::SynthesizeResponse msg;
  *msg.mutable_header() = s.header;
  double payload = 0, wire = double(msg.ByteSizeLong());
  codec::FrameStreamDecoder dec;
  if (!Start(dec, s.header).ok()) return state.SkipWithError("header");
  double err = 0, bound = 0, world_err = 0, keyframes = 0, second = 0;
  std::vector<float> xyz;
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    const v1::Frame& f = s.frames[k];
    payload += double(f.draco().size());
    *msg.mutable_frame() = f;
    wire += double(msg.ByteSizeLong());
    keyframes += f.keyframe();
    second += f.delta_order() == 2;
    if (!dec.Decode(Bytes(f), f.keyframe(), f.delta_order(), &xyz).ok()) return state.SkipWithError("decode");
    bound = std::max(bound, dec.ErrorBound(bits));
    for (std::size_t i = 0; i < xyz.size(); ++i) err = std::max(err, double(std::abs(xyz[i] - plan.local[k][i])));
    Place(f.placement(), xyz);
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
      const double dx = xyz[i] - plan.world[k][i], dy = xyz[i + 1] - plan.world[k][i + 1],
                   dz = xyz[i + 2] - plan.world[k][i + 2];
      world_err = std::max(world_err, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
  }
  state.counters["frames"] = frames;
  state.counters["vertices"] = nv;
  state.counters["bits_per_vertex"] = 8 * payload / frames / nv;
  state.counters["wire_bpv"] = 8 * wire / frames / nv;
  state.counters["ratio_vs_raw"] = 96.0 / (8 * wire / frames / nv);
  state.counters["max_err_mm"] = 1e3 * err;
  state.counters["bound_mm"] = 1e3 * bound;
  state.counters["world_err_mm"] = 1e3 * world_err;
  if (encoding == v1::FRAME_ENCODING_TEMPORAL_GRID) {
    state.counters["keyframes"] = keyframes;
    state.counters["second_order"] = second;
  }
  state.SetLabel(encoding == v1::FRAME_ENCODING_TEMPORAL_GRID ? "grid" : "seq");
}

// The codec work the server does per frame on a cache miss, with the stream's own decisions.
void BM_StreamEncode(benchmark::State& state) {
  const int encoding = int(state.range(0)), bits = int(state.range(1));
  const Stream& s = Streamed(encoding, bits);
  const PlanFrames& plan = Plan();
  if (!s.ok || plan.local.size() != s.frames.size()) return state.SkipWithError("no stream");
  const std::uint32_t nv = s.header.vertex_count();
  codec::EncodeOptions opt;
  opt.quantization_bits = bits;
  const double step = s.header.grid_step_m();
  codec::EncodedFrame enc;
  std::vector<std::int32_t> q[3];  // current, previous, the one before
  std::size_t bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    bool prev_key = true;
    for (std::size_t k = 0; k < s.frames.size(); ++k) {
      const v1::Frame& f = s.frames[k];
      if (encoding == v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD) {
        if (!codec::EncodePositions(plan.local[k], nv, opt, &enc).ok()) return state.SkipWithError("encode");
      } else {
        std::swap(q[2], q[1]);
        std::swap(q[1], q[0]);
        if (!codec::QuantiseToGrid(plan.local[k], step, &q[0]).ok()) return state.SkipWithError("quantise");
        int order = 0;
        const bool second = !f.keyframe() && !prev_key && k >= 2;
        const essgraph::Status st = f.keyframe() ? codec::EncodeKeyframe(q[0], nv, opt, &enc)
                                                 : codec::EncodeDelta(q[0], q[1],
                                                                      second ? std::span<const std::int32_t>(q[2])
                                                                             : std::span<const std::int32_t>(),
                                                                      nv, opt, &enc, &order);
        if (!st.ok()) return state.SkipWithError("encode");
        prev_key = f.keyframe();
      }
      bytes += enc.bytes.size();
    }
  }
  std::size_t sent = 0;
  for (const v1::Frame& f : s.frames) sent += f.draco().size();
  if (bytes != sent) return state.SkipWithError("re-encoding gave other bytes than the server sent");
  state.counters["per_frame"] = benchmark::Counter(
      double(s.frames.size()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(encoding == v1::FRAME_ENCODING_TEMPORAL_GRID ? "grid" : "seq");
}

void BM_StreamDecode(benchmark::State& state) {
  const int encoding = int(state.range(0)), bits = int(state.range(1));
  const Stream& s = Streamed(encoding, bits);
  if (!s.ok) return state.SkipWithError("no stream");
  codec::FrameStreamDecoder dec;
  std::vector<float> xyz;
  for (auto _ : state) {
    if (!Start(dec, s.header).ok()) return state.SkipWithError("header");
    for (const v1::Frame& f : s.frames)
      if (!dec.Decode(Bytes(f), f.keyframe(), f.delta_order(), &xyz).ok()) return state.SkipWithError("decode");
    benchmark::DoNotOptimize(xyz.data());
  }
  state.counters["per_frame"] = benchmark::Counter(
      double(s.frames.size()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(encoding == v1::FRAME_ENCODING_TEMPORAL_GRID ? "grid" : "seq");
}

// Payload at 14 bits under other keyframe placements (arg: policy, see the file comment).
void BM_KeyframePolicy(benchmark::State& state) {
  const int policy = int(state.range(0));
  const Stream& s = Streamed(v1::FRAME_ENCODING_TEMPORAL_GRID, 14);
  const PlanFrames& plan = Plan();
  if (!s.ok || plan.local.size() != s.frames.size()) return state.SkipWithError("no stream");
  const std::uint32_t interval = policy <= 1 ? 30 : policy == 2 ? 10 : policy == 3 ? 60 : policy == 4 ? 120 : 1u << 30;
  std::vector<std::uint32_t> starts;
  for (const auto& seg : s.header.segments()) starts.push_back(seg.start_index());
  const std::uint32_t nv = s.header.vertex_count();
  std::size_t bytes = 0;
  double keyframes = 0;
  for (auto _ : state) {
    bytes = 0;
    keyframes = 0;
    std::vector<std::int32_t> q[3];
    bool prev_key = true;
    std::uint32_t since = 0;
    codec::EncodedFrame enc;
    for (std::size_t k = 0; k < s.frames.size(); ++k) {
      const v1::Frame& f = s.frames[k];
      const bool moved = k == 0 || f.placement().yaw_rad() != s.frames[k - 1].placement().yaw_rad() ||
                         f.placement().x_m() != s.frames[k - 1].placement().x_m() ||
                         f.placement().z_m() != s.frames[k - 1].placement().z_m();
      const bool start = policy != 1 && std::binary_search(starts.begin(), starts.end(), f.index());
      const bool key = moved || start || since >= interval;
      std::swap(q[2], q[1]);
      std::swap(q[1], q[0]);
      if (!codec::QuantiseToGrid(plan.local[k], s.header.grid_step_m(), &q[0]).ok()) return state.SkipWithError("q");
      int order = 0;
      const bool second = !key && !prev_key && k >= 2;
      const essgraph::Status st =
          key ? codec::EncodeKeyframe(q[0], nv, {}, &enc)
              : codec::EncodeDelta(q[0], q[1],
                                   second ? std::span<const std::int32_t>(q[2]) : std::span<const std::int32_t>(), nv,
                                   {}, &enc, &order);
      if (!st.ok()) return state.SkipWithError("encode");
      bytes += enc.bytes.size();
      keyframes += key;
      since = key ? 1 : since + 1;
      prev_key = key;
    }
  }
  state.counters["bits_per_vertex"] = 8.0 * double(bytes) / double(s.frames.size()) / nv;
  state.counters["keyframes"] = keyframes;
  static const char* names[] = {"server",      "no segment-start rule", "interval 10",
                                "interval 60", "interval 120",          "no interval"};
  state.SetLabel(names[policy]);
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"encoding", "bits"});
  for (int bits : {11, 12, 14, 16})
    for (int e : kEncodings) b->Args({e, bits});
}

BENCHMARK(BM_StreamSize)->Apply(Args)->Iterations(1);
BENCHMARK(BM_StreamEncode)->Apply(Args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreamDecode)->Apply(Args)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KeyframePolicy)->ArgName("policy")->DenseRange(0, 5)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
