// The Draco frame codec (proto/codec): what a frame costs on the wire and in CPU.
//
// Frames (made in code, deterministic):
//   sphere4k   deformed UV sphere, 4,034 vertices (64 rings x 64 segments), ring-major vertex order
//   sphere10k  deformed UV sphere, 9,902 vertices (100 x 100)
//   builtin    frame 0 of the built-in character's walk clip (core; real body-generator vertex order)
// Encodings at 11 / 14 / 16 quantisation bits:
//   Seq  order-preserving Draco point cloud (what the service sends), Draco speed 5 (its default)
//   SeqS0 / SeqS10  the same at speed 0 / 10 (entropy-coder effort), 14 bits only
//   EB   Draco edgebreaker mesh (reorders vertices; comparison only), speed 5; EBSpeed: 0 / 10 at 14 bits
//   Raw  float32 memcpy baseline (96 bits per vertex)
// Experiments (not wire formats): ClipIntra / TemporalResidual encode the whole built-in walk clip frame
// by frame vs as closed-loop residuals to the previous decoded frame (same error bound). The wire format
// that came of it is the temporal grid (integer deltas on one fixed grid, exact), measured on a real
// stream by bench/stream_codec_bench.
// Counters: bits_per_vertex (payload only: with Seq the topology is sent once per stream, with EB it is
// inside every frame), ratio_vs_raw, max_err_mm (max |decoded - input| over coordinates, in mm; EB
// matched by nearest vertex), bound_mm (range / 2^bits).
//
// ESSGRAPH_BENCH_MALLOPT=1 raises glibc's mmap/trim thresholds before running (TOOLCHAIN.md's trick);
// run once with and once without to compare.
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/data/builtin.h"

namespace {

namespace codec = essgraph::codec;

struct BenchFrame {
  std::string name;
  std::uint32_t num_vertices = 0;
  std::vector<float> xyz;
  std::vector<std::uint32_t> triangles;
};

BenchFrame DeformedSphere(const std::string& name, int rings, int segments) {
  BenchFrame m;
  m.name = name;
  const double pi = std::acos(-1.0);
  auto push = [&](double theta, double phi) {
    const double r = 0.9 * (1.0 + 0.08 * std::sin(5 * theta) * std::cos(3 * phi) + 0.03 * std::sin(17 * phi));
    m.xyz.push_back(float(r * std::sin(theta) * std::cos(phi)));
    m.xyz.push_back(float(1.0 + r * std::cos(theta)));
    m.xyz.push_back(float(r * std::sin(theta) * std::sin(phi)));
  };
  push(0, 0);
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) push(pi * i / rings, 2 * pi * j / segments);
  push(pi, 0);
  m.num_vertices = std::uint32_t(m.xyz.size() / 3);
  const std::uint32_t south = m.num_vertices - 1;
  auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) m.triangles.insert(m.triangles.end(), {0u, ring(1, j + 1), ring(1, j)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.insert(m.triangles.end(), {ring(i, j), ring(i, j + 1), ring(i + 1, j)});
      m.triangles.insert(m.triangles.end(), {ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  for (int j = 0; j < segments; ++j)
    m.triangles.insert(m.triangles.end(), {ring(rings - 1, j), ring(rings - 1, j + 1), south});
  return m;
}

BenchFrame Builtin() {
  const essgraph::Dataset& ds = essgraph::BuiltinDataset();
  BenchFrame m;
  m.name = "builtin";
  m.num_vertices = ds.num_vertices();
  const auto f = ds.clips[0].frame(0);
  m.xyz.assign(f.data(), f.data() + std::size_t(m.num_vertices) * 3);
  for (const auto& t : ds.topology.triangles) m.triangles.insert(m.triangles.end(), t.begin(), t.end());
  return m;
}

const BenchFrame& Frame(int id) {
  static const std::vector<BenchFrame> frames = {DeformedSphere("sphere4k", 64, 64),
                                                 DeformedSphere("sphere10k", 100, 100), Builtin()};
  return frames.at(std::size_t(id));
}

double MaxErr(const std::vector<float>& a, const std::vector<float>& b) {
  double e = 0;
  for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::abs(double(a[i]) - double(b[i])));
  return e;
}

// Edgebreaker reorders: match each decoded vertex to its nearest input vertex (grid hashing would be
// faster; this runs once per benchmark, outside the timed loop).
double MaxErrUnordered(const std::vector<float>& in, const std::vector<float>& out) {
  std::vector<std::uint32_t> order(in.size() / 3);
  for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return in[3 * a] < in[3 * b]; });
  std::vector<float> xs(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) xs[i] = in[3 * order[i]];
  double worst = 0;
  for (std::size_t q = 0; q < out.size() / 3; ++q) {
    const float* p = &out[3 * q];
    double best = 1e30;
    const long mid = std::min(long(std::lower_bound(xs.begin(), xs.end(), p[0]) - xs.begin()), long(xs.size()) - 1);
    for (long k = mid; k >= 0 && xs[std::size_t(k)] >= p[0] - best; --k) {
      const float* v = &in[3 * order[std::size_t(k)]];
      best = std::min(best, std::max({std::abs(double(v[0]) - p[0]), std::abs(double(v[1]) - p[1]),
                                      std::abs(double(v[2]) - p[2])}));
    }
    for (long k = mid + 1; k < long(xs.size()) && xs[std::size_t(k)] <= p[0] + best; ++k) {
      const float* v = &in[3 * order[std::size_t(k)]];
      best = std::min(best, std::max({std::abs(double(v[0]) - p[0]), std::abs(double(v[1]) - p[1]),
                                      std::abs(double(v[2]) - p[2])}));
    }
    worst = std::max(worst, best);
  }
  return worst;
}

void SetCounters(benchmark::State& state, const BenchFrame& m, std::size_t bytes, double max_err, int bits) {
  const double bpv = 8.0 * double(bytes) / m.num_vertices;
  state.counters["vertices"] = m.num_vertices;
  state.counters["bytes"] = double(bytes);
  state.counters["bits_per_vertex"] = bpv;
  state.counters["ratio_vs_raw"] = 96.0 / bpv;
  state.counters["max_err_mm"] = max_err * 1000.0;
  if (bits > 0)
    state.counters["bound_mm"] = codec::MaxQuantisationError(codec::QuantisationRange(m.xyz), bits) * 1000.0;
  state.SetLabel(m.name);
}

codec::EncodeOptions Options(int bits, int speed) {
  codec::EncodeOptions o;
  o.quantization_bits = bits;
  o.encoding_speed = speed;
  o.decoding_speed = speed;
  return o;
}

// args: frame id, bits, speed
void BM_SeqEncode(benchmark::State& state) {
  const BenchFrame& m = Frame(int(state.range(0)));
  const int bits = int(state.range(1));
  const auto opt = Options(bits, int(state.range(2)));
  codec::EncodedFrame enc;
  for (auto _ : state) {
    if (!codec::EncodePositions(m.xyz, m.num_vertices, opt, &enc).ok()) return state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(enc.bytes.data());
  }
  std::vector<float> out;
  if (!codec::DecodePositions(enc.bytes, m.num_vertices, &out).ok()) return state.SkipWithError("decode failed");
  SetCounters(state, m, enc.bytes.size(), MaxErr(m.xyz, out), bits);
}

void BM_SeqDecode(benchmark::State& state) {
  const BenchFrame& m = Frame(int(state.range(0)));
  const int bits = int(state.range(1));
  codec::EncodedFrame enc;
  if (!codec::EncodePositions(m.xyz, m.num_vertices, Options(bits, int(state.range(2))), &enc).ok())
    return state.SkipWithError("encode failed");
  std::vector<float> out;
  for (auto _ : state) {
    if (!codec::DecodePositions(enc.bytes, m.num_vertices, &out).ok()) return state.SkipWithError("decode failed");
    benchmark::DoNotOptimize(out.data());
  }
  SetCounters(state, m, enc.bytes.size(), MaxErr(m.xyz, out), bits);
}

void BM_EdgebreakerEncode(benchmark::State& state) {
  const BenchFrame& m = Frame(int(state.range(0)));
  const int bits = int(state.range(1));
  const auto opt = Options(bits, int(state.range(2)));
  codec::EncodedFrame enc;
  for (auto _ : state) {
    if (!codec::EncodeMeshEdgebreaker(m.xyz, m.num_vertices, m.triangles, opt, &enc).ok())
      return state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(enc.bytes.data());
  }
  std::vector<float> out;
  std::vector<std::uint32_t> tris;
  if (!codec::DecodeMeshUnordered(enc.bytes, &out, &tris).ok()) return state.SkipWithError("decode failed");
  SetCounters(state, m, enc.bytes.size(), MaxErrUnordered(m.xyz, out), bits);
}

void BM_EdgebreakerDecode(benchmark::State& state) {
  const BenchFrame& m = Frame(int(state.range(0)));
  const int bits = int(state.range(1));
  codec::EncodedFrame enc;
  if (!codec::EncodeMeshEdgebreaker(m.xyz, m.num_vertices, m.triangles, Options(bits, int(state.range(2))), &enc).ok())
    return state.SkipWithError("encode failed");
  std::vector<float> out;
  std::vector<std::uint32_t> tris;
  for (auto _ : state) {
    if (!codec::DecodeMeshUnordered(enc.bytes, &out, &tris).ok()) return state.SkipWithError("decode failed");
    benchmark::DoNotOptimize(out.data());
  }
  SetCounters(state, m, enc.bytes.size(), MaxErrUnordered(m.xyz, out), bits);
}

// Baseline: the positions as raw float32 (what a frame would cost without Draco).
void BM_RawCopy(benchmark::State& state) {
  const BenchFrame& m = Frame(int(state.range(0)));
  std::vector<std::uint8_t> wire;
  std::vector<float> out(m.xyz.size());
  for (auto _ : state) {
    wire.resize(m.xyz.size() * sizeof(float));
    std::memcpy(wire.data(), m.xyz.data(), wire.size());
    std::memcpy(out.data(), wire.data(), wire.size());
    benchmark::DoNotOptimize(out.data());
  }
  SetCounters(state, m, wire.size(), 0.0, 0);
}

// EXPERIMENT, not a wire format: closed-loop temporal prediction over the built-in walk clip (every
// frame of clip 0). Frame t is sent as the residual to the previously DECODED frame, as a sequential
// point cloud whose bits are chosen so that its quantisation step is no larger than the 14-bit (arg)
// step of the frame itself (same error bound as BM_SeqEncode, no drift). Frame 0 is a plain frame.
// Reports the mean bits per vertex over the clip and the time to encode + decode the whole clip.
void BM_TemporalResidualExperiment(benchmark::State& state) {
  const essgraph::Clip& clip = essgraph::BuiltinDataset().clips[0];
  const int bits = int(state.range(0));
  const std::uint32_t nv = clip.num_vertices;
  std::size_t total_bytes = 0;
  double max_err = 0;
  for (auto _ : state) {
    total_bytes = 0;
    max_err = 0;
    std::vector<float> prev, residual(std::size_t(nv) * 3), out;
    codec::EncodedFrame enc;
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      const float* cur = clip.positions.data() + std::size_t(f) * nv * 3;
      const std::vector<float> frame(cur, cur + std::size_t(nv) * 3);
      const double step = codec::QuantisationRange(frame) / (std::ldexp(1.0, bits) - 1);
      if (f == 0) {
        if (!codec::EncodePositions(frame, nv, Options(bits, 5), &enc).ok()) return state.SkipWithError("encode");
        if (!codec::DecodePositions(enc.bytes, nv, &out).ok()) return state.SkipWithError("decode");
      } else {
        for (std::size_t i = 0; i < residual.size(); ++i) residual[i] = frame[i] - prev[i];
        const double range = codec::QuantisationRange(residual);
        const int rbits = std::clamp(int(std::ceil(std::log2(range / step + 1))), 1, 30);
        if (!codec::EncodePositions(residual, nv, Options(rbits, 5), &enc).ok()) return state.SkipWithError("encode");
        if (!codec::DecodePositions(enc.bytes, nv, &out).ok()) return state.SkipWithError("decode");
        for (std::size_t i = 0; i < out.size(); ++i) out[i] += prev[i];
      }
      total_bytes += enc.bytes.size();
      max_err = std::max(max_err, MaxErr(frame, out));
      prev = out;
    }
  }
  const BenchFrame& m = Frame(2);
  SetCounters(state, m, total_bytes / clip.num_frames, max_err, bits);
  state.counters["clip_frames"] = clip.num_frames;
  state.SetLabel("builtin walk, temporal residual");
}

// The same clip frame by frame (no temporal prediction), for the comparison.
void BM_ClipIntraExperiment(benchmark::State& state) {
  const essgraph::Clip& clip = essgraph::BuiltinDataset().clips[0];
  const int bits = int(state.range(0));
  const std::uint32_t nv = clip.num_vertices;
  std::size_t total_bytes = 0;
  double max_err = 0;
  for (auto _ : state) {
    total_bytes = 0;
    max_err = 0;
    std::vector<float> out;
    codec::EncodedFrame enc;
    for (std::uint32_t f = 0; f < clip.num_frames; ++f) {
      const float* cur = clip.positions.data() + std::size_t(f) * nv * 3;
      const std::vector<float> frame(cur, cur + std::size_t(nv) * 3);
      if (!codec::EncodePositions(frame, nv, Options(bits, 5), &enc).ok()) return state.SkipWithError("encode");
      if (!codec::DecodePositions(enc.bytes, nv, &out).ok()) return state.SkipWithError("decode");
      total_bytes += enc.bytes.size();
      max_err = std::max(max_err, MaxErr(frame, out));
    }
  }
  SetCounters(state, Frame(2), total_bytes / clip.num_frames, max_err, bits);
  state.counters["clip_frames"] = clip.num_frames;
  state.SetLabel("builtin walk, frame by frame");
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"frame", "bits", "speed"});
  for (int frame : {0, 1, 2})
    for (int bits : {11, 14, 16}) b->Args({frame, bits, 5});
  b->Unit(benchmark::kMicrosecond);
}

void SpeedArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"frame", "bits", "speed"});
  for (int frame : {0, 1, 2})
    for (int speed : {0, 10}) b->Args({frame, 14, speed});
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_SeqEncode)->Apply(Args);
BENCHMARK(BM_SeqDecode)->Apply(Args);
BENCHMARK(BM_SeqEncode)->Name("BM_SeqEncodeSpeed")->Apply(SpeedArgs);
BENCHMARK(BM_SeqDecode)->Name("BM_SeqDecodeSpeed")->Apply(SpeedArgs);
BENCHMARK(BM_EdgebreakerEncode)->Apply(Args);
BENCHMARK(BM_EdgebreakerDecode)->Apply(Args);
BENCHMARK(BM_EdgebreakerEncode)->Name("BM_EdgebreakerEncodeSpeed")->Apply(SpeedArgs);
BENCHMARK(BM_EdgebreakerDecode)->Name("BM_EdgebreakerDecodeSpeed")->Apply(SpeedArgs);
BENCHMARK(BM_ClipIntraExperiment)->ArgName("bits")->Arg(11)->Arg(14)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TemporalResidualExperiment)->ArgName("bits")->Arg(11)->Arg(14)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawCopy)->ArgName("frame")->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (const char* v = std::getenv("ESSGRAPH_BENCH_MALLOPT"); v != nullptr && std::string(v) == "1") {
    mallopt(M_MMAP_THRESHOLD, 64 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    benchmark::AddCustomContext("mallopt", "M_MMAP_THRESHOLD 64 MiB, M_TRIM_THRESHOLD 256 MiB");
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
