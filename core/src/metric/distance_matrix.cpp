#include "essgraph/metric/distance_matrix.h"

#include <algorithm>
#include <chrono>
#include <mutex>
#include <new>
#include <string>

#include "essgraph/metric/pose_distance.h"
#include "util/parallel.h"

namespace essgraph {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

/// Where the pairs go: the packed upper triangle of an n-frame matrix from pair index `offset` on (the
/// whole matrix, or the rows of one shard).
struct PackedOut {
  float* data = nullptr;
  std::uint64_t offset = 0;
  std::uint32_t n = 0;
  void set(std::uint32_t i, std::uint32_t j, float d) const { data[DistanceMatrix::PackedIndex(n, i, j) - offset] = d; }
};

/// The per-pair path (PoseKernel::kScalar): PoseDistance over BasicPoseFeatures, pair by pair.
template <class Scalar>
struct ScalarPairs {
  using Features = BasicPoseFeatures<Scalar>;
  static constexpr std::uint32_t kResidentBlock = 1;

  void Features_(const Dataset& ds, const FrameView& frame, std::span<const double> weights, Features& out) const {
    ComputePoseFeaturesInto(ds.topology, frame, weights, out);
  }
  /// d for rows [i0, i1) x cols [j0, j1), pairs i < j only; returns the number of pairs.
  std::uint64_t Pairs(const Features* fa, std::uint32_t i0, std::uint32_t i1, const Features* fb, std::uint32_t j0,
                      std::uint32_t j1, const PackedOut& out) const {
    std::uint64_t count = 0;
    for (std::uint32_t i = i0; i < i1; ++i)
      for (std::uint32_t j = std::max(j0, i + 1); j < j1; ++j) {
        out.set(i, j, static_cast<float>(PoseDistance(fa[i - i0], fb[j - j0])));
        ++count;
      }
    return count;
  }
};

/// The batched kernel (PoseKernel::kPortable, kAvx2, kAvx512): tiles of 16 x 16 frames.
struct KernelPairs {
  using Features = KernelPoseFeatures;
  /// Resident features go in block rows of 16 frames, one tile of the kernel.
  static constexpr std::uint32_t kResidentBlock = 16;

  PoseKernel kernel = PoseKernel::kPortable;
  std::vector<double> scales;

  void Features_(const Dataset& ds, const FrameView& frame, std::span<const double> weights, Features& out) const {
    ComputeKernelPoseFeaturesInto(ds.topology, frame, weights, scales, out);
  }
  std::uint64_t Pairs(const Features* fa, std::uint32_t i0, std::uint32_t i1, const Features* fb, std::uint32_t j0,
                      std::uint32_t j1, const PackedOut& out) const {
    if (i1 <= i0 || j1 <= j0) return 0;
    thread_local std::vector<const Features*> rows, cols;
    thread_local std::vector<double> d;
    rows.clear();
    cols.clear();
    for (std::uint32_t i = i0; i < i1; ++i) rows.push_back(fa + (i - i0));
    for (std::uint32_t j = j0; j < j1; ++j) cols.push_back(fb + (j - j0));
    d.assign(rows.size() * cols.size(), 0.0);
    KernelPoseDistances(kernel, rows, cols, d, /*upper=*/true, i0, j0);
    std::uint64_t count = 0;
    for (std::uint32_t i = i0; i < i1; ++i)
      for (std::uint32_t j = std::max(j0, i + 1); j < j1; ++j) {
        out.set(i, j, static_cast<float>(d[std::size_t(i - i0) * cols.size() + (j - j0)]));
        ++count;
      }
    return count;
  }
};

template <class Policy>
class MatrixJob {
 public:
  using Features = typename Policy::Features;

  /// Rows [row_begin, row_end) of the matrix (every pair (i, j), row_begin <= i < row_end, i < j), into
  /// `out` (whose offset is the first of those pairs).
  MatrixJob(const Dataset& ds, std::span<const double> weights, const DistanceMatrixOptions& opt, Policy policy,
            std::uint32_t row_begin, std::uint32_t row_end, PackedOut out)
      : ds_(ds), weights_(weights), opt_(opt), policy_(std::move(policy)), out_(out) {
    for (const Clip& c : ds.clips)
      for (std::uint32_t f = 0; f < c.num_frames; ++f) frames_.push_back(c.frame(f));
    n_ = static_cast<std::uint32_t>(frames_.size());
    base_ = row_begin;
    row_end_ = row_end;
    m_ = n_ - base_;
    total_ = DistanceMatrix::PairsBeforeRow(n_, row_end_) - DistanceMatrix::PairsBeforeRow(n_, row_begin);
  }

  std::uint64_t total() const { return total_; }
  std::uint64_t done() const { return done_.load(std::memory_order_relaxed); }
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }
  bool out_of_memory() const { return out_of_memory_.load(std::memory_order_relaxed); }

  /// Chooses resident or blocked mode for `threads` workers.
  void Plan(unsigned threads) {
    const std::size_t per_frame = Features::BytesFor(ds_.topology.num_vertices, ds_.topology.num_triangles());
    per_frame_ = per_frame;
    if (std::size_t(m_) * per_frame <= opt_.max_feature_bytes) {
      block_ = std::max<std::uint32_t>(1, std::min(Policy::kResidentBlock, std::max(m_, 1u)));
      resident_ = true;
    } else {
      const std::size_t by_budget = opt_.max_feature_bytes / (std::size_t(2) * std::max(1u, threads) * per_frame);
      // At least 4 block rows per thread keeps the dynamic schedule (longest rows first) balanced.
      const std::size_t by_balance = std::max<std::size_t>(1, (row_end_ - base_) / (4 * std::max(1u, threads)));
      block_ = static_cast<std::uint32_t>(std::max<std::size_t>(1, std::min(by_budget, by_balance)));
      resident_ = false;
    }
    num_blocks_ = (m_ + block_ - 1) / block_;
    num_row_blocks_ = (row_end_ - base_ + block_ - 1) / block_;
  }
  bool resident() const { return resident_; }
  std::uint32_t block() const { return block_; }
  std::uint32_t num_blocks() const { return num_row_blocks_; }
  std::size_t feature_bytes(unsigned threads) const {
    return resident_ ? std::size_t(m_) * per_frame_ : std::size_t(threads) * 2 * block_ * per_frame_;
  }

  /// Resident mode, phase 1: allocates the feature slots (may throw std::bad_alloc).
  void AllocateResident() { all_.resize(m_); }
  /// Resident mode, phase 1 worker: features of every frame, frames handed out dynamically.
  void FeatureWorker() {
    Guarded([this] { ComputeAllFeatures(); });
  }
  /// Phase 2 worker: block rows I = 0, 1, ... (longest first), each against blocks J >= I.
  void PairWorker() {
    Guarded([this] { ComputePairs(); });
  }

 private:
  // No exception may leave a thread: an allocation failure stops every worker and is reported.
  template <class F>
  void Guarded(F&& f) {
    try {
      f();
    } catch (const std::bad_alloc&) {
      out_of_memory_.store(true, std::memory_order_relaxed);
    }
  }

  void ComputeAllFeatures() {
    for (;;) {
      if (CheckCancel()) return;
      const std::uint32_t f = next_frame_.fetch_add(1, std::memory_order_relaxed);
      if (f >= m_) return;
      policy_.Features_(ds_, frames_[base_ + f], weights_, all_[f]);
    }
  }

  void ComputePairs() {
    std::vector<Features> scratch_a, scratch_b;
    for (;;) {
      const std::uint32_t bi = next_block_row_.fetch_add(1, std::memory_order_relaxed);
      if (bi >= num_row_blocks_ || CheckCancel()) return;
      const Features* fa = Block(bi, scratch_a);
      for (std::uint32_t bj = bi; bj < num_blocks_; ++bj) {
        if (CheckCancel()) return;
        const Features* fb = bj == bi ? fa : Block(bj, scratch_b);
        const std::uint32_t i0 = base_ + bi * block_, i1 = std::min(row_end_, i0 + block_);
        const std::uint32_t j0 = base_ + bj * block_, j1 = std::min(n_, j0 + block_);
        const std::uint64_t count = policy_.Pairs(fa, i0, i1, fb, j0, j1, out_);
        if (count) done_.fetch_add(count, std::memory_order_relaxed);
      }
    }
  }

  bool CheckCancel() {
    if (opt_.cancel && opt_.cancel->load(std::memory_order_relaxed)) cancelled_.store(true, std::memory_order_relaxed);
    return cancelled() || out_of_memory();
  }

  /// Features of the frames of block b: the resident ones, or computed into `scratch`.
  const Features* Block(std::uint32_t b, std::vector<Features>& scratch) {
    if (resident_) return all_.data() + std::size_t(b) * block_;
    const std::uint32_t f0 = base_ + b * block_, f1 = std::min(n_, f0 + block_);
    scratch.resize(block_);
    for (std::uint32_t f = f0; f < f1; ++f) policy_.Features_(ds_, frames_[f], weights_, scratch[f - f0]);
    return scratch.data();
  }

  const Dataset& ds_;
  std::span<const double> weights_;
  const DistanceMatrixOptions& opt_;
  Policy policy_;
  PackedOut out_;
  std::vector<FrameView> frames_;
  std::uint32_t n_ = 0, base_ = 0, row_end_ = 0, m_ = 0;  ///< frames; rows [base_, row_end_); frames from base_
  std::uint64_t total_ = 0;
  std::size_t per_frame_ = 0;
  bool resident_ = true;
  std::uint32_t block_ = 1, num_blocks_ = 0, num_row_blocks_ = 0;
  std::vector<Features> all_;
  std::atomic<std::uint32_t> next_frame_{0}, next_block_row_{0};
  std::atomic<std::uint64_t> done_{0};
  std::atomic<bool> cancelled_{false}, out_of_memory_{false};
};

template <class Policy>
StatusOr<std::vector<float>> Compute(const Dataset& ds, std::uint32_t row_begin, std::uint32_t row_end,
                                     const DistanceMatrixOptions& opt, Policy policy, DistanceMatrixStats* stats) {
  const Clock::time_point start = Clock::now();
  std::vector<double> weights;
  if (opt.weights == AlignmentWeights::kRestVertexArea) weights = VertexAreaWeights(ds.topology, ds.clips[0].frame(0));
  const std::uint32_t n = ds.num_frames();
  const std::uint64_t first = DistanceMatrix::PairsBeforeRow(n, row_begin);
  const std::uint64_t count = DistanceMatrix::PairsBeforeRow(n, row_end) - first;
  std::vector<float> out;
  try {
    out.assign(count, 0.0f);
  } catch (const std::bad_alloc&) {
    return ResourceExhaustedError("cannot allocate the distance matrix of " + std::to_string(n) + " frames, rows " +
                                  std::to_string(row_begin) + "-" + std::to_string(row_end) + " (" +
                                  std::to_string(count * 4) + " bytes)");
  }
  MatrixJob<Policy> job(ds, weights, opt, std::move(policy), row_begin, row_end, PackedOut{out.data(), first, n});
  unsigned threads = WorkerCount(opt.threads, ds.num_frames());
  job.Plan(threads);
  threads =
      std::max(1u, std::min<unsigned>(threads, std::max(1u, job.resident() ? ds.num_frames() : job.num_blocks())));
  job.Plan(threads);

  const auto tick = [&] {
    if (opt.progress) opt.progress(job.done(), job.total(), Seconds(start));
  };
  double feature_seconds = 0;
  if (job.resident()) {
    try {
      job.AllocateResident();
    } catch (const std::bad_alloc&) {
      return ResourceExhaustedError("cannot allocate the pose features (" + std::to_string(job.feature_bytes(threads)) +
                                    " bytes); lower DistanceMatrixOptions::max_feature_bytes");
    }
    RunOnThreads(
        threads, [&](unsigned) { job.FeatureWorker(); }, tick, opt.progress_interval_s);
    feature_seconds = Seconds(start);
  }
  if (!job.cancelled() && !job.out_of_memory())
    RunOnThreads(
        threads, [&](unsigned) { job.PairWorker(); }, tick, opt.progress_interval_s);
  if (job.out_of_memory())
    return ResourceExhaustedError("out of memory computing pose features (" +
                                  std::to_string(job.feature_bytes(threads)) +
                                  " bytes planned); lower DistanceMatrixOptions::max_feature_bytes");
  if (job.cancelled())
    return CancelledError("distance matrix cancelled after " + std::to_string(job.done()) + " of " +
                          std::to_string(job.total()) + " pairs");
  if (opt.progress) opt.progress(job.total(), job.total(), Seconds(start));
  if (stats) {
    stats->threads = threads;
    stats->pairs = job.total();
    stats->blocked = !job.resident();
    stats->block_frames = job.block();
    stats->feature_bytes = job.feature_bytes(threads);
    stats->matrix_bytes = out.size() * sizeof(float);
    stats->feature_seconds = feature_seconds;
    stats->total_seconds = Seconds(start);
  }
  return out;
}

}  // namespace

StatusOr<std::vector<float>> ComputeDistanceRows(const Dataset& dataset, std::uint32_t row_begin, std::uint32_t row_end,
                                                 const DistanceMatrixOptions& options, DistanceMatrixStats* stats) {
  ESSGRAPH_RETURN_IF_ERROR(ValidateDataset(dataset).WithContext("distance matrix"));
  if (row_begin > row_end || row_end > dataset.num_frames())
    return InvalidArgumentError("distance rows " + std::to_string(row_begin) + "-" + std::to_string(row_end) +
                                " outside the " + std::to_string(dataset.num_frames()) + " frames");
  const PoseKernel kernel = ResolvePoseKernel(options.kernel);
  if (stats) stats->kernel = kernel;
  if (kernel == PoseKernel::kScalar)
    return options.compact_features ? Compute(dataset, row_begin, row_end, options, ScalarPairs<float>{}, stats)
                                    : Compute(dataset, row_begin, row_end, options, ScalarPairs<double>{}, stats);
  KernelPairs policy;
  policy.kernel = kernel;
  policy.scales = KernelTriangleScales(dataset.topology, dataset.clips[0].frame(0));
  return Compute(dataset, row_begin, row_end, options, std::move(policy), stats);
}

StatusOr<DistanceMatrix> ComputeDistanceMatrix(const Dataset& dataset, const DistanceMatrixOptions& options,
                                               DistanceMatrixStats* stats) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::vector<float> packed,
                            ComputeDistanceRows(dataset, 0, dataset.num_frames(), options, stats));
  return DistanceMatrix(dataset.num_frames(), std::move(packed));
}

}  // namespace essgraph
