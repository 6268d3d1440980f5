// A plan turned into frames on demand, one at a time, so that a server can stream a clip without
// building all of it first (METHOD section 5).
//
// Original frames are the dataset's frames placed in the world by the plan's floor motion (yaw about
// +Y, horizontal translation; heights unchanged). Transition frames replay the stored DTW warp: pair
// t = 1..L is (A[a_t], B[b_t]), B placed by the junction alignment, blended with weight
// BlendWeight(t, L) by geodesic interpolation of deformation gradients and a Poisson solve; the root
// (centroid, including height) is interpolated linearly and separately from the shape.
#pragma once

#include <cstdint>
#include <memory>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"
#include "essgraph/graph/built_graph.h"
#include "essgraph/synth/interpolation.h"
#include "essgraph/synth/synthesis.h"

namespace essgraph {

/// One output frame: world positions and where it came from.
struct StreamFrame {
  std::uint32_t index = 0;   ///< 0 .. plan.frames - 1
  FramePositions positions;  ///< #V x 3, metres, world
  std::uint32_t source = 0;  ///< the dataset frame shown (target frame for transitions)
  bool blended = false;      ///< part of a transition
  double blend_weight = 0;
  FloorMotion placement;   ///< floor motion applied to the (target) frame's clip coordinates
  long long edge = -1;     ///< blended frames: the graph edge of the transition
  std::uint32_t step = 0;  ///< blended frames: t in 1..L
};

struct StreamOptions {
  /// Beyond the paper: in transition frames, the foot planted through the whole blend
  /// (PlantedThroughBlend) is pinned, every blended frame, at the mean of where the two clips put it
  /// (soft positional constraints, weight below, in the same Poisson solve). The junction is already
  /// aligned on that foot (SynthesisIndex::edge_motion), which does the work; the pins change sliding in
  /// transitions by -4 % to +4 % (docs/synthesis.md) at the price of one sparse factorisation per
  /// distinct foot vertex set (cached). Off by default.
  bool plant_feet = false;
  double plant_weight = 1000.0;
};

class MotionStream {
 public:
  /// Borrows everything: the dataset, graph, index and context must outlive the stream.
  static StatusOr<MotionStream> Create(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                       const InterpolationContext& ctx, Plan plan, const StreamOptions& opt = {});
  std::uint32_t size() const { return plan_.frames; }
  bool done() const { return next_index_ >= plan_.frames; }
  std::uint32_t next_index() const { return next_index_; }
  const Plan& plan() const { return plan_; }
  /// Produces the next frame. OUT_OF_RANGE when done. With `positions` false only what the frame is
  /// (source, placement, edge and step) is filled: a caller that caches encodings synthesises a
  /// blended frame only on a miss, with TransitionFrameLocal.
  StatusOr<StreamFrame> Next(bool positions = true);
  /// Replaces the plan by one that agrees with it on every step the stream has started (a live plan
  /// that grew, or was replanned past the frames produced). INVALID_ARGUMENT otherwise.
  Status SetPlan(Plan plan);
  /// Skips ahead to output frame `index` (cheap: placements only, no synthesis). \pre index >= next_index().
  Status SkipTo(std::uint32_t index);

 private:
  MotionStream(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx, const InterpolationContext& ctx,
               Plan plan, const StreamOptions& opt)
      : ds_(&ds), g_(&g), idx_(&idx), ctx_(&ctx), plan_(std::move(plan)), opt_(opt) {}
  /// Moves the cursor one frame; fills what the frame is. Synthesises positions only if `out`.
  Status Advance(StreamFrame* out, bool positions = true);
  Status AdvanceImpl(StreamFrame* out, bool positions);

  const Dataset* ds_;
  const BuiltGraph* g_;
  const SynthesisIndex* idx_;
  const InterpolationContext* ctx_;
  Plan plan_;
  StreamOptions opt_;
  std::uint32_t next_index_ = 0;
  std::size_t step_ = 0;                     ///< current step (for frames after the start frame)
  std::uint32_t in_step_ = 0;                ///< frames of the current step already output
  FloorMotion w_;                            ///< placement of the current clip
  std::vector<WarpStep> warp_;               ///< warp of the current transition step
  std::vector<PositionConstraint> anchors_;  ///< plant_feet: the pinned foot of the current transition
  void Anchor(const FloorMotion& target);
};

/// Blended frame t (1..L) of transition edge `edge`, in the TARGET clip's own coordinates: it does not
/// depend on where the plan placed the clip, so it can be computed once and reused by every stream
/// (world positions = PlaceFrame(result, the frame's placement)).
StatusOr<FramePositions> TransitionFrameLocal(const Dataset& ds, const BuiltGraph& g, const SynthesisIndex& idx,
                                              const InterpolationContext& ctx, std::size_t edge, std::uint32_t t);

/// Positions of dataset frame f placed by m: (x, z) moved on the floor, y unchanged.
FramePositions PlaceFrame(const FrameView& f, const FloorMotion& m);

}  // namespace essgraph
