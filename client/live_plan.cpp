#include "live_plan.h"

#include <string>

#include "client_common.h"

namespace essgraph::client {

namespace v1 = essgraph::v1;

grpc::Status ApplyPlanUpdate(const v1::PlanUpdate& u, v1::Header* plan) {
  const int n = u.root_trajectory_xz_size();
  if (n % 2 != 0) return DataLoss("plan update: root_trajectory_xz has an odd length");
  const std::uint64_t known = std::uint64_t(plan->root_trajectory_xz_size()) / 2;
  if (n > 0 && u.trajectory_first() > known)
    return DataLoss("plan update: trajectory_first " + std::to_string(u.trajectory_first()) +
                    " leaves a gap after the " + std::to_string(known) + " trajectory points known");
  if (n > 0 && std::uint64_t(u.trajectory_first()) + std::uint64_t(n / 2) != u.planned_frames())
    return DataLoss("plan update: trajectory of frames " + std::to_string(u.trajectory_first()) + " .. " +
                    std::to_string(u.trajectory_first() + n / 2 - 1) + " does not end at planned_frames " +
                    std::to_string(u.planned_frames()));
  plan->set_planned_frames(u.planned_frames());
  *plan->mutable_segments() = u.segments();
  if (n > 0) {
    plan->mutable_root_trajectory_xz()->Truncate(static_cast<int>(2 * u.trajectory_first()));
    plan->mutable_root_trajectory_xz()->Add(u.root_trajectory_xz().begin(), u.root_trajectory_xz().end());
  } else if (u.planned_frames() < known) {  // a shorter plan without new points (a stop): drop the rest
    plan->mutable_root_trajectory_xz()->Truncate(static_cast<int>(2 * u.planned_frames()));
  }
  plan->set_cost(u.cost());
  plan->set_cost_absolute(u.cost_absolute());
  plan->set_path_error_mean_m(u.path_error_mean_m());
  plan->set_path_error_max_m(u.path_error_max_m());
  plan->set_path_remaining_m(u.path_remaining_m());
  plan->set_label_mismatch_frames(u.label_mismatch_frames());
  plan->set_optimal(u.optimal());
  plan->set_search_ms(u.search_ms());
  plan->set_expansions(u.expansions());
  plan->set_cut(u.cut());
  return grpc::Status::OK;
}

void FinishLivePlan(std::uint32_t frames_received, v1::Header* plan) {
  plan->set_frame_count(frames_received);
  plan->set_plan_frames(plan->planned_frames());
}

}  // namespace essgraph::client
