// Transition costs between every ordered pair of frames (METHOD section 3): dynamic time warping over
// variable-length blended segments.
//
// Conventions (documented choices):
// - A transition i -> j leaves clip A at frame i and arrives in clip B at frame j. It blends the source
//   segment A[i .. i+l_i-1] with the target segment B[j-l_j+1 .. j], l_i, l_j in [l_min, l_max]; both
//   segments stay inside their clips (no wrap-around, even for cyclic clips).
// - The DTW path runs from cell (i, j-l_j+1) to (i+l_i-1, j) with steps (1,0), (0,1), (1,1). Every cell
//   of the path costs d(a, b) + alpha, so the DTW minimises E = D + alpha * L jointly, L being the number
//   of cells (frames the transition lasts).
// - An original edge (f -> f+1 inside a clip, last -> first of a cyclic clip) costs alpha (D = 0, L = 1).
//   Where both exist for one pair, the original edge wins (it is never more expensive: L >= l_min >= 1).
// - Ties are broken deterministically: smallest l_i, then smallest l_j, then DTW predecessor order
//   diagonal, source step, target step.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

inline constexpr float kInfCost = std::numeric_limits<float>::infinity();

/// A dense N by N matrix of floats, row-major. Used for pose distances (symmetric) and edge costs
/// (E(u, v): +inf where there is no edge; the diagonal is ignored).
struct SquareMatrix {
  std::uint32_t n = 0;
  std::vector<float> v;  ///< n * n
  SquareMatrix() = default;
  SquareMatrix(std::uint32_t size, float fill) : n(size), v(std::size_t(size) * size, fill) {}
  float operator()(std::uint32_t r, std::uint32_t c) const { return v[std::size_t(r) * n + c]; }
  float& operator()(std::uint32_t r, std::uint32_t c) { return v[std::size_t(r) * n + c]; }
  const float* row(std::uint32_t r) const { return v.data() + std::size_t(r) * n; }
};

/// Where each frame sits: clip index and the first/last global frame of its clip.
struct FrameLayout {
  std::vector<std::uint32_t> clip_of;      ///< per frame
  std::vector<std::uint32_t> clip_first;   ///< per clip: first global frame
  std::vector<std::uint32_t> clip_frames;  ///< per clip: frame count
  std::vector<bool> clip_cyclic;
  std::uint32_t size() const { return static_cast<std::uint32_t>(clip_of.size()); }
  static FrameLayout Of(const Dataset& ds);
};

using ProgressFn = std::function<void(std::uint64_t done, std::uint64_t total, double elapsed_s)>;

struct TransitionOptions {
  std::uint32_t l_min = 4;   ///< shortest blended segment, frames (>= 1)
  std::uint32_t l_max = 12;  ///< longest blended segment, frames (<= 255)
  /// Cost per frame of duration, in units of the pose distance. See docs/graph.md for how the default
  /// was chosen; it is relative, so callers normally scale it by the dataset's typical distance.
  double alpha = 0.0;
  int threads = 0;                            ///< 0: all hardware threads
  ProgressFn progress;                        ///< called from one thread, at most every ~0.5 s
  const std::atomic<bool>* cancel = nullptr;  ///< checked per source row
};

/// Kind of the cheapest edge u -> v.
enum class EdgeKind : std::uint8_t { kNone = 0, kOriginal = 1, kTransition = 2 };

/// E(u, v) for every ordered pair, plus the argmin segment lengths (0, 0 for original edges).
struct TransitionCosts {
  SquareMatrix cost;                ///< E(u, v); +inf where no edge is possible
  std::vector<std::uint8_t> l_src;  ///< n * n: l_i of the best transition (0: original or none)
  std::vector<std::uint8_t> l_dst;  ///< n * n: l_j
  std::vector<EdgeKind> kind;       ///< n * n
  double alpha = 0;
  std::uint32_t l_min = 0, l_max = 0;
  EdgeKind kind_of(std::uint32_t u, std::uint32_t v) const { return kind[std::size_t(u) * cost.n + v]; }
};

/// \pre d is N by N (N = layout.size()), symmetric, finite, >= 0. Errors: INVALID_ARGUMENT for bad
/// options, CANCELLED when *cancel became true.
StatusOr<TransitionCosts> ComputeTransitionCosts(const SquareMatrix& d, const FrameLayout& layout,
                                                 const TransitionOptions& opt);

/// One cell pair of a warp path: source frame, target frame (global ids).
struct WarpStep {
  std::uint32_t src, dst;
  bool operator==(const WarpStep&) const = default;
};

/// Re-runs the DTW of edge u -> v with the stored lengths and returns its path (L steps, from
/// (u, v-l_j+1) to (u+l_i-1, v)) and its cost D + alpha L, identical to costs.cost(u, v).
/// \pre costs.kind_of(u, v) == kTransition.
std::vector<WarpStep> TransitionWarp(const SquareMatrix& d, const TransitionCosts& costs, std::uint32_t u,
                                     std::uint32_t v, double* cost_out = nullptr);

}  // namespace essgraph
