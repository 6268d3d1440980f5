// The plan of a live stream (SynthesizeRequest.live, Drive) as the client knows it: the header, then
// every PlanUpdate applied to it, so that at the end of the stream it holds the plan as finally
// streamed and report.json is written from it as from a non-live header.
#pragma once

#include <grpcpp/support/status.h>

#include <cstdint>

#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

/// Applies `u` to `plan` (a Header received with live set, and the updates before this one):
/// planned_frames, segments (replaced: an update carries the whole plan decided so far), the root
/// trajectory (cut at trajectory_first, then `u`'s points appended: a steering command's plan replaces
/// what came after its takeover; an update without points only cuts it to planned_frames), cost, cost_absolute, path
/// errors, path_remaining_m, label_mismatch_frames, optimal, search_ms, expansions and cut. DATA_LOSS (nothing applied)
/// when the trajectory has an odd length, starts after the points known so far (a gap), or does not end at
/// planned_frames. The caller keeps `u.complete()`.
grpc::Status ApplyPlanUpdate(const essgraph::v1::PlanUpdate& u, essgraph::v1::Header* plan);

/// The header's plan figures made final once the stream ended after `frames_received` frames:
/// frame_count = frames_received and plan_frames = planned_frames (what report.json reads).
void FinishLivePlan(std::uint32_t frames_received, essgraph::v1::Header* plan);

}  // namespace essgraph::client
