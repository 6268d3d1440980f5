// What `essgraph-client synth` writes besides the frames: report.json (the keys of `essgraph synth`'s
// report plus stream figures) and trajectory.svg (the root trajectory seen from above, as core's PlanSvg
// draws it).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

/// Figures measured on the client while the stream ran.
struct StreamFigures {
  double time_to_header_ms = 0;       ///< request sent -> header received
  double time_to_first_frame_ms = 0;  ///< request sent -> first frame message received
  double duration_ms = 0;             ///< request sent -> stream finished
  double frames_ms = 0;               ///< header -> last frame (receive, decode, write)
  std::uint64_t bytes_received = 0;   ///< serialized size of every response message
  std::uint64_t draco_bytes = 0;      ///< Draco payload bytes over all frames
  std::uint32_t frames_received = 0;
  double max_quantisation_error_m = 0;  ///< worst documented bound over the frames (codec MaxQuantisationError)
};

/// Everything the report and the picture are made of.
struct SynthOutcome {
  std::string dataset;  ///< the requested dataset (header.dataset when the server sets it)
  const essgraph::v1::PathConstraint* path = nullptr;  ///< the requested path, or null for poses
  /// As received; for a live stream (header.live) with every PlanUpdate applied and, once the stream
  /// ended, frame_count = frames received and plan_frames = planned_frames (live_plan.h).
  essgraph::v1::Header header;
  /// Root trajectory on the floor, x0, z0, x1, z1 ...: header.root_trajectory_xz (plan index 0 on),
  /// else the centroids of the decoded world frames (plan index trajectory_first_index on).
  std::vector<double> trajectory_xz;
  std::uint32_t trajectory_first_index = 0;
  StreamFigures stream;
  std::uint32_t plan_updates = 0;  ///< live streams: PlanUpdate messages applied to `header`
  bool plan_complete = false;      ///< live streams: a PlanUpdate said the plan is complete
  nlohmann::json glb;              ///< --format glb: the report's "glb" object (glb::FiguresJson); else null
};

/// The report object (written as report.json, indented by 2).
nlohmann::json ReportJson(const SynthOutcome& o);

/// The top-down picture: requested path in grey with its behaviour labels, trajectory coloured by clip,
/// black dots where transitions start, a legend of the clips in plan order.
std::string TrajectorySvg(const SynthOutcome& o);

/// "original" / "transition" (the report's segment kinds).
const char* SegmentKindName(essgraph::v1::SegmentKind kind);

}  // namespace essgraph::client
