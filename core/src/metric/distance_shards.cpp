#include "essgraph/metric/distance_shards.h"

#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <system_error>
#include <vector>

#include "essgraph/util/file_util.h"
#include "util/chunk_file.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr std::array<char, 8> kMagic = {'E', 'S', 'G', 'S', 'H', 'A', 'R', 'D'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kMeta = FourCC("META"), kDist = FourCC("DIST");

/// The first row r with PairsBeforeRow(n, r) * count >= k * total (rows of shard k start there); n for k = count.
std::uint32_t Boundary(std::uint32_t n, std::uint32_t k, std::uint32_t count) {
  if (k == 0) return 0;
  if (k >= count) return n;
  const std::uint64_t total = DistanceMatrix::PackedSize(n), want = std::uint64_t(k) * total;
  std::uint32_t lo = 0, hi = n;
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (DistanceMatrix::PairsBeforeRow(n, mid) * count >= want)
      hi = mid;
    else
      lo = mid + 1;
  }
  return lo;
}

struct ShardFile {
  ShardRange range;
  std::string dataset_name, kernel_family;
  std::uint64_t dataset_hash = 0;
  std::uint32_t frames = 0;
  std::vector<float> distances;
};

StatusOr<ShardFile> ReadShard(const fs::path& file) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::vector<std::uint8_t> bytes, ReadFileBytes(file));
  ESSGRAPH_ASSIGN_OR_RETURN(const ChunkReader r, ChunkReader::Open(bytes, kMagic, kVersion, file.string()));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto meta_bytes, r.get(kMeta));
  ESSGRAPH_ASSIGN_OR_RETURN(const auto dist, r.get(kDist));
  ShardFile s;
  try {
    const json m = json::parse(meta_bytes.begin(), meta_bytes.end());
    s.dataset_name = m.at("dataset").get<std::string>();
    s.dataset_hash = std::stoull(m.at("dataset_hash").get<std::string>(), nullptr, 16);
    s.frames = m.at("frames").get<std::uint32_t>();
    s.range.index = m.at("shard").get<std::uint32_t>();
    s.range.count = m.at("shards").get<std::uint32_t>();
    s.range.row_begin = m.at("row_begin").get<std::uint32_t>();
    s.range.row_end = m.at("row_end").get<std::uint32_t>();
    s.kernel_family = m.at("kernel_family").get<std::string>();
  } catch (const std::exception&) {
    return DataLossError(file.string() + ": the shard's META chunk is not the expected JSON");
  }
  if (s.range.count == 0 || s.range.index >= s.range.count || s.range.row_begin > s.range.row_end ||
      s.range.row_end > s.frames)
    return DataLossError(file.string() + ": the shard's META describes no valid range");
  s.range.pairs = DistanceMatrix::PairsBeforeRow(s.frames, s.range.row_end) -
                  DistanceMatrix::PairsBeforeRow(s.frames, s.range.row_begin);
  if (dist.size() != s.range.pairs * sizeof(float))
    return DataLossError(file.string() + ": DIST holds " + std::to_string(dist.size()) + " bytes, the rows need " +
                         std::to_string(s.range.pairs * sizeof(float)));
  s.distances.resize(s.range.pairs);
  if (!dist.empty()) std::memcpy(s.distances.data(), dist.data(), dist.size());
  return s;
}

Status CheckAgainst(const ShardFile& s, const Dataset& ds, std::uint64_t hash, const fs::path& file) {
  if (s.dataset_hash != hash || s.frames != ds.num_frames())
    return FailedPreconditionError(file.string() + ": a shard of dataset '" + s.dataset_name + "' (" +
                                   HexU64(s.dataset_hash) + ", " + std::to_string(s.frames) +
                                   " frames), not of this one ('" + ds.name + "', " + HexU64(hash) + ", " +
                                   std::to_string(ds.num_frames()) + " frames)");
  const ShardRange want = PlanShard(ds.num_frames(), s.range.index, s.range.count);
  if (want.row_begin != s.range.row_begin || want.row_end != s.range.row_end)
    return FailedPreconditionError(file.string() + ": rows " + std::to_string(s.range.row_begin) + "-" +
                                   std::to_string(s.range.row_end) + " are not shard " + std::to_string(s.range.index) +
                                   " of " + std::to_string(s.range.count));
  return Status::Ok();
}

}  // namespace

ShardRange PlanShard(std::uint32_t n, std::uint32_t index, std::uint32_t count) {
  ShardRange r;
  r.index = index;
  r.count = count;
  r.row_begin = Boundary(n, index, count);
  r.row_end = Boundary(n, index + 1, count);
  r.pairs = DistanceMatrix::PairsBeforeRow(n, r.row_end) - DistanceMatrix::PairsBeforeRow(n, r.row_begin);
  return r;
}

std::string ShardFileName(std::uint32_t index, std::uint32_t count) {
  char name[64];
  std::snprintf(name, sizeof name, "distances-%04u-of-%04u.egs", index, count);
  return name;
}

const char* KernelFamily(PoseKernel kernel) {
  switch (ResolvePoseKernel(kernel)) {
    case PoseKernel::kAvx2:
    case PoseKernel::kAvx512:
      return "fma";
    case PoseKernel::kScalar:
      return "scalar";
    default:
      return "portable";
  }
}

StatusOr<ShardRange> CheckDistanceShard(const Dataset& dataset, const fs::path& file, std::string* kernel_family) {
  ESSGRAPH_ASSIGN_OR_RETURN(const ShardFile s, ReadShard(file));
  ESSGRAPH_RETURN_IF_ERROR(CheckAgainst(s, dataset, DatasetContentHash(dataset), file));
  if (kernel_family) *kernel_family = s.kernel_family;
  return s.range;
}

StatusOr<ShardResult> ComputeDistanceShard(const Dataset& dataset, std::uint32_t index, std::uint32_t count,
                                           const fs::path& dir, const DistanceMatrixOptions& options) {
  if (count == 0 || index >= count)
    return InvalidArgumentError("shard " + std::to_string(index) + " of " + std::to_string(count) +
                                ": the shard must be 0 to count - 1");
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(dataset).WithContext("distance shard"));
  ShardResult out;
  out.range = PlanShard(dataset.num_frames(), index, count);
  out.path = dir / ShardFileName(index, count);
  const std::string family = KernelFamily(options.kernel);
  std::error_code ec;
  if (fs::exists(out.path, ec)) {
    std::string have;
    auto kept = CheckDistanceShard(dataset, out.path, &have);
    if (kept.ok() && have == family) {
      out.kept = true;
      return out;
    }
  }
  fs::create_directories(dir, ec);
  if (ec) return UnavailableError("cannot create " + dir.string() + ": " + ec.message());
  ESSGRAPH_ASSIGN_OR_RETURN(std::vector<float> rows,
                            ComputeDistanceRows(dataset, out.range.row_begin, out.range.row_end, options, &out.stats));
  const json meta = {{"dataset", dataset.name},
                     {"dataset_hash", HexU64(DatasetContentHash(dataset))},
                     {"frames", dataset.num_frames()},
                     {"shard", index},
                     {"shards", count},
                     {"row_begin", out.range.row_begin},
                     {"row_end", out.range.row_end},
                     {"pairs", out.range.pairs},
                     {"kernel", PoseKernelName(out.stats.kernel)},
                     {"kernel_family", family}};
  ChunkWriter w;
  w.add(kMeta, meta.dump());
  w.add_array(kDist, rows);
  ESSGRAPH_RETURN_IF_ERROR(AtomicWriteFile(out.path, w.finish(kMagic, kVersion)));
  return out;
}

StatusOr<DistanceMatrix> AssembleDistanceShards(const Dataset& dataset, const fs::path& dir) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".egs") files.push_back(it->path());
  if (ec) return NotFoundError("cannot read the shard folder " + dir.string() + ": " + ec.message());
  if (files.empty()) return NotFoundError("no distance shards (*.egs) in " + dir.string());
  const std::uint64_t hash = DatasetContentHash(dataset);
  const std::uint32_t n = dataset.num_frames();
  DistanceMatrix m;
  try {
    m = DistanceMatrix(n);
  } catch (const std::bad_alloc&) {
    return ResourceExhaustedError("cannot allocate the distance matrix of " + std::to_string(n) + " frames");
  }
  std::uint32_t count = 0;
  std::string family;
  std::vector<bool> seen;
  for (const fs::path& f : files) {
    ESSGRAPH_ASSIGN_OR_RETURN(const ShardFile s, ReadShard(f));
    ESSGRAPH_RETURN_IF_ERROR(CheckAgainst(s, dataset, hash, f));
    if (count == 0) {
      count = s.range.count;
      family = s.kernel_family;
      seen.assign(count, false);
    }
    if (s.range.count != count)
      return FailedPreconditionError(dir.string() + " holds shards of " + std::to_string(count) + " and of " +
                                     std::to_string(s.range.count) + ": keep one set");
    if (s.kernel_family != family)
      return FailedPreconditionError(dir.string() + " mixes shards of the '" + family + "' and '" + s.kernel_family +
                                     "' kernels, which differ in the last bits: recompute one set");
    seen[s.range.index] = true;
    const std::uint64_t first = DistanceMatrix::PairsBeforeRow(n, s.range.row_begin);
    std::copy(s.distances.begin(), s.distances.end(), m.packed().begin() + std::ptrdiff_t(first));
  }
  std::string missing;
  std::uint32_t num_missing = 0;
  for (std::uint32_t k = 0; k < count; ++k)
    if (!seen[k]) {
      if (num_missing++ < 8) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
    }
  if (num_missing)
    return NotFoundError(dir.string() + ": " + std::to_string(num_missing) + " of " + std::to_string(count) +
                         " shards missing (" + missing + (num_missing > 8 ? ", ..." : "") + ")");
  return m;
}

}  // namespace essgraph
