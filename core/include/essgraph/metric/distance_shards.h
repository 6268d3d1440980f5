// The distance matrix in shards: one dataset's pose distances spread over several processes or machines
// (a Kubernetes Indexed Job, deploy/components/precompute), then assembled into the graph build.
//
// Shard K of N holds rows [row_begin, row_end) of the packed upper triangle (the pairs (i, j), i < j, with
// i in those rows), rows cut so that every shard has about the same number of pairs (PlanShard). A shard
// file (DIR/distances-K-of-N.egs) is an essgraph chunk file (util/chunk_file.h: checksummed header and
// payload): META (JSON: dataset name and content hash, frames, K, N, the rows, the kernel family) and
// DIST (the floats). It is written atomically, so a process killed mid-shard leaves no file that counts;
// ComputeDistanceShard keeps a valid shard already there (restartable) and recomputes one that is not.
// The assembled matrix is the same to the last bit as ComputeDistanceMatrix's on one machine: every pair
// is computed by the same kernel with the same features, whatever the tile it falls in. Shards from the
// portable kernel and from the FMA kernels (AVX2, AVX-512; identical to each other) differ in the last
// bits, so assembly refuses to mix them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/metric/distance_matrix.h"

namespace essgraph {

struct ShardRange {
  std::uint32_t index = 0, count = 1;  ///< K of N (0 <= K < N)
  std::uint32_t row_begin = 0, row_end = 0;
  std::uint64_t pairs = 0;
};

/// Shard `index` of `count` of an n-frame matrix: consecutive rows, pairs balanced (each shard within one
/// row's pairs of total / count). \pre index < count.
ShardRange PlanShard(std::uint32_t n, std::uint32_t index, std::uint32_t count);

/// "distances-K-of-N.egs" (K, N zero-padded to 4 digits).
std::string ShardFileName(std::uint32_t index, std::uint32_t count);

/// "fma" (kAvx2, kAvx512: the same bits), "portable" or "scalar": shards of one family assemble.
const char* KernelFamily(PoseKernel kernel);

struct ShardResult {
  ShardRange range;
  std::filesystem::path path;
  bool kept = false;  ///< a valid shard was already there; nothing computed
  DistanceMatrixStats stats;
};

/// Computes shard `index` of `count` of the dataset's matrix into `dir` (created if missing), unless a valid
/// shard of the same dataset, range and kernel family is already there. INVALID_ARGUMENT for index >=
/// count or count 0; the errors of ComputeDistanceRows; the file's write error.
StatusOr<ShardResult> ComputeDistanceShard(const Dataset& dataset, std::uint32_t index, std::uint32_t count,
                                           const std::filesystem::path& dir, const DistanceMatrixOptions& options = {});

/// Reads and checks one shard file (DATA_LOSS if damaged) against the dataset (FAILED_PRECONDITION for
/// another dataset or a range that is not PlanShard's).
StatusOr<ShardRange> CheckDistanceShard(const Dataset& dataset, const std::filesystem::path& file,
                                        std::string* kernel_family = nullptr);

/// The whole matrix from the shards in `dir`: every shard of one count N present and valid. NOT_FOUND
/// naming the missing shards; DATA_LOSS naming a damaged one; FAILED_PRECONDITION for shards of another
/// dataset, of several counts, or of mixed kernel families.
StatusOr<DistanceMatrix> AssembleDistanceShards(const Dataset& dataset, const std::filesystem::path& dir);

}  // namespace essgraph
