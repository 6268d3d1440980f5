// What the two searches share inside core: the clock their budgets and reports are measured with.
#pragma once

#include <chrono>

namespace essgraph::synth_internal {

using Clock = std::chrono::steady_clock;
inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace essgraph::synth_internal
