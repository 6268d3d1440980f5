#include "essgraph/graph/transitions.h"

#include <algorithm>
#include <chrono>
#include <mutex>

#include "util/parallel.h"

namespace essgraph {

FrameLayout FrameLayout::Of(const Dataset& ds) {
  FrameLayout l;
  std::uint32_t first = 0;
  for (std::uint32_t c = 0; c < ds.clips.size(); ++c) {
    l.clip_first.push_back(first);
    l.clip_frames.push_back(ds.clips[c].num_frames);
    l.clip_cyclic.push_back(ds.clips[c].cyclic);
    for (std::uint32_t f = 0; f < ds.clips[c].num_frames; ++f) l.clip_of.push_back(c);
    first += ds.clips[c].num_frames;
  }
  return l;
}

namespace {

/// Fills the DTW table from start cell (i, j0) over at most rows x cols cells. acc is l_max * l_max,
/// row-major with stride l_max; entry (p, q) = min over monotone paths from (0, 0) to (p, q) of the sum
/// of (d + alpha).
void FillDtw(const SquareMatrix& d, std::uint32_t i, std::uint32_t j0, std::uint32_t rows, std::uint32_t cols,
             std::uint32_t stride, float alpha, float* acc) {
  for (std::uint32_t p = 0; p < rows; ++p) {
    const float* drow = d.row(i + p) + j0;
    float* a = acc + std::size_t(p) * stride;
    const float* above = a - stride;
    for (std::uint32_t q = 0; q < cols; ++q) {
      float best;
      if (p == 0 && q == 0)
        best = 0;
      else if (p == 0)
        best = a[q - 1];
      else if (q == 0)
        best = above[0];
      else
        best = std::min({above[q - 1], above[q], a[q - 1]});
      a[q] = best + drow[q] + alpha;
    }
  }
}

}  // namespace

StatusOr<TransitionCosts> ComputeTransitionCosts(const SquareMatrix& d, const FrameLayout& layout,
                                                 const TransitionOptions& opt) {
  const std::uint32_t n = layout.size();
  if (d.n != n)
    return InvalidArgumentError("distance matrix is " + std::to_string(d.n) + " square, dataset has " +
                                std::to_string(n) + " frames");
  if (opt.l_min < 1 || opt.l_max < opt.l_min || opt.l_max > 255)
    return InvalidArgumentError("need 1 <= l_min <= l_max <= 255, got l_min " + std::to_string(opt.l_min) + ", l_max " +
                                std::to_string(opt.l_max));
  if (!(opt.alpha > 0) || !std::isfinite(opt.alpha))
    return InvalidArgumentError("alpha must be positive and finite, got " + std::to_string(opt.alpha));
  TransitionCosts out;
  out.cost = SquareMatrix(n, kInfCost);
  out.l_src.assign(std::size_t(n) * n, 0);
  out.l_dst.assign(std::size_t(n) * n, 0);
  out.kind.assign(std::size_t(n) * n, EdgeKind::kNone);
  out.alpha = opt.alpha;
  out.l_min = opt.l_min;
  out.l_max = opt.l_max;
  const float alpha = static_cast<float>(opt.alpha);
  const std::uint32_t lmin = opt.l_min, lmax = opt.l_max;

  std::atomic<std::uint32_t> next_row{0};
  std::atomic<std::uint64_t> rows_done{0};
  std::atomic<bool> cancelled{false};
  const auto t0 = std::chrono::steady_clock::now();
  std::mutex progress_mutex;
  auto last_report = t0;

  auto worker = [&](unsigned) {
    std::vector<float> acc(std::size_t(lmax) * lmax);
    for (;;) {
      const std::uint32_t i = next_row.fetch_add(1);
      if (i >= n) return;
      if (opt.cancel && opt.cancel->load(std::memory_order_relaxed)) {
        cancelled = true;
        return;
      }
      const std::uint32_t ca = layout.clip_of[i];
      const std::uint32_t a_end = layout.clip_first[ca] + layout.clip_frames[ca];  // one past the last
      const std::uint32_t rows = std::min(lmax, a_end - i);
      float* erow = out.cost.v.data() + std::size_t(i) * n;
      std::uint8_t* lsrc = out.l_src.data() + std::size_t(i) * n;
      std::uint8_t* ldst = out.l_dst.data() + std::size_t(i) * n;
      EdgeKind* krow = out.kind.data() + std::size_t(i) * n;
      if (rows >= lmin) {
        for (std::uint32_t cb = 0; cb < layout.clip_first.size(); ++cb) {
          const std::uint32_t b_first = layout.clip_first[cb], b_end = b_first + layout.clip_frames[cb];
          for (std::uint32_t j0 = b_first; j0 < b_end; ++j0) {
            const std::uint32_t cols = std::min(lmax, b_end - j0);
            if (cols < lmin) break;  // later starts have even fewer target frames
            FillDtw(d, i, j0, rows, cols, lmax, alpha, acc.data());
            for (std::uint32_t li = lmin; li <= rows; ++li) {
              const float* a = acc.data() + std::size_t(li - 1) * lmax;
              for (std::uint32_t lj = lmin; lj <= cols; ++lj) {
                const std::uint32_t j = j0 + lj - 1;
                if (j == i) continue;
                const float c = a[lj - 1];
                if (c < erow[j]) {
                  erow[j] = c;
                  lsrc[j] = static_cast<std::uint8_t>(li);
                  ldst[j] = static_cast<std::uint8_t>(lj);
                  krow[j] = EdgeKind::kTransition;
                }
              }
            }
          }
        }
      }
      // Original edges: f -> f+1, and last -> first of a cyclic clip.
      std::uint32_t succ = i + 1;
      if (succ == a_end) succ = layout.clip_cyclic[ca] ? layout.clip_first[ca] : n;
      if (succ < n && succ != i) {
        erow[succ] = alpha;
        lsrc[succ] = ldst[succ] = 0;
        krow[succ] = EdgeKind::kOriginal;
      }
      const std::uint64_t done = rows_done.fetch_add(1) + 1;
      if (opt.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        const auto now = std::chrono::steady_clock::now();
        if (now - last_report > std::chrono::milliseconds(500) || done == n) {
          last_report = now;
          opt.progress(done, n, std::chrono::duration<double>(now - t0).count());
        }
      }
    }
  };
  RunOnThreads(WorkerCount(opt.threads, n), worker);
  if (cancelled) return CancelledError("transition costs cancelled");
  return out;
}

std::vector<WarpStep> TransitionWarp(const SquareMatrix& d, const TransitionCosts& costs, std::uint32_t u,
                                     std::uint32_t v, double* cost_out) {
  const std::size_t k = std::size_t(u) * costs.cost.n + v;
  const std::uint32_t li = costs.l_src[k], lj = costs.l_dst[k];
  const std::uint32_t j0 = v + 1 - lj;
  std::vector<float> acc(std::size_t(li) * lj);
  FillDtw(d, u, j0, li, lj, lj, static_cast<float>(costs.alpha), acc.data());
  if (cost_out) *cost_out = acc.back();
  // Backtrack with the same preference order as the fill's min (diagonal first on ties).
  std::vector<WarpStep> path;
  std::uint32_t p = li - 1, q = lj - 1;
  for (;;) {
    path.push_back({u + p, j0 + q});
    if (p == 0 && q == 0) break;
    if (p == 0) {
      --q;
    } else if (q == 0) {
      --p;
    } else {
      const float diag = acc[(p - 1) * lj + q - 1], up = acc[(p - 1) * lj + q], left = acc[p * lj + q - 1];
      if (diag <= up && diag <= left) {
        --p;
        --q;
      } else if (up <= left) {
        --p;
      } else {
        --q;
      }
    }
  }
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace essgraph
