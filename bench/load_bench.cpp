// Loading is on the critical path of a server start. Measures, in one run so ratios are meaningful:
//   raw read of the crane OBJ bytes  vs  essgraph's OBJ loader  vs  OpenMesh's OBJ reader
//   raw read of the crane .esd bytes vs  ReadDatasetFile (checksum + decode)
// Needs the crane frames extracted (ctest does it into <build>/testdata; or set ESSGRAPH_TEST_DATA).
#include <benchmark/benchmark.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <cstdlib>
#include <filesystem>

#include "essgraph/data/dataset_file.h"
#include "essgraph/data/dataset_loader.h"
#include "essgraph/data/mesh_io.h"
#include "essgraph/util/file_util.h"

namespace {

namespace fs = std::filesystem;

fs::path CraneDir() {
  const char* p = std::getenv("ESSGRAPH_TEST_DATA");
  return fs::path(p ? p : ESSGRAPH_TEST_DATA_DEFAULT) / "crane";
}

std::vector<fs::path> CraneFiles() {
  auto files = essgraph::ListFrameFiles(CraneDir());
  return files.ok() ? *files : std::vector<fs::path>{};
}

fs::path CraneEsd() {
  static const fs::path path = [] {
    const fs::path out = fs::temp_directory_path() / "essgraph_bench_crane.esd";
    auto ds = essgraph::LoadDataset(CraneDir().string());
    if (ds.ok()) (void)essgraph::WriteDatasetFile(*ds, out);
    return out;
  }();
  return path;
}

void BM_RawReadCraneObj(benchmark::State& state) {
  const auto files = CraneFiles();
  if (files.empty()) return state.SkipWithError("crane frames not found; run ctest once to extract them");
  std::size_t bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    for (const auto& f : files) bytes += essgraph::ReadFileBytes(f)->size();
  }
  state.SetBytesProcessed(static_cast<int64_t>(bytes * state.iterations()));
}

void BM_EssgraphLoadCraneObj(benchmark::State& state) {
  const auto files = CraneFiles();
  if (files.empty()) return state.SkipWithError("crane frames not found");
  std::size_t bytes = 0;
  for (const auto& f : files) bytes += fs::file_size(f);
  for (auto _ : state) {
    auto ds = essgraph::LoadDataset(CraneDir().string());
    if (!ds.ok()) return state.SkipWithError(ds.status().ToString().c_str());
    benchmark::DoNotOptimize(ds->clips[0].positions.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(bytes * state.iterations()));
}

void BM_OpenMeshLoadCraneObj(benchmark::State& state) {
  const auto files = CraneFiles();
  if (files.empty()) return state.SkipWithError("crane frames not found");
  std::size_t bytes = 0;
  for (const auto& f : files) bytes += fs::file_size(f);
  OpenMesh::IO::Options opt;
  for (auto _ : state) {
    for (const auto& f : files) {
      OpenMesh::TriMesh_ArrayKernelT<> m;
      OpenMesh::IO::read_mesh(m, f.string(), opt);
      benchmark::DoNotOptimize(m.n_vertices());
    }
  }
  state.SetBytesProcessed(static_cast<int64_t>(bytes * state.iterations()));
}

void BM_RawReadCraneEsd(benchmark::State& state) {
  const fs::path esd = CraneEsd();
  if (!fs::exists(esd)) return state.SkipWithError("crane .esd could not be written");
  for (auto _ : state) benchmark::DoNotOptimize(essgraph::ReadFileBytes(esd)->data());
  state.SetBytesProcessed(static_cast<int64_t>(fs::file_size(esd) * state.iterations()));
}

void BM_ReadDatasetFileCraneEsd(benchmark::State& state) {
  const fs::path esd = CraneEsd();
  if (!fs::exists(esd)) return state.SkipWithError("crane .esd could not be written");
  for (auto _ : state) {
    auto ds = essgraph::ReadDatasetFile(esd);
    if (!ds.ok()) return state.SkipWithError(ds.status().ToString().c_str());
    benchmark::DoNotOptimize(ds->clips[0].positions.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(fs::file_size(esd) * state.iterations()));
}

}  // namespace

BENCHMARK(BM_RawReadCraneObj)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_EssgraphLoadCraneObj)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_OpenMeshLoadCraneObj)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_RawReadCraneEsd)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_ReadDatasetFileCraneEsd)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_MAIN();
