// essgraph-load: the run's figures as JSON (--json) and as a table.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>

#include "load_runner.h"

namespace essgraph::load {

/// The --json object: ok, failed {code: n}, frames_per_s, mb_per_s, ttff_ms / gap_ms / steer_ms {p50,
/// p90, p99, max, mean, count}, steers, steers_refused, takeovers_checked, continuity_failures,
/// rss_start_bytes, rss_end_bytes, concurrency, duration_s, ... and per group ("normal", "slow") the
/// same figures under "groups".
nlohmann::json ResultJson(const LoadResult& r);

/// A human-readable table of the same figures.
void PrintTable(std::FILE* out, const LoadResult& r);

}  // namespace essgraph::load
