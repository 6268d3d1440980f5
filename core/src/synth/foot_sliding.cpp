#include <algorithm>
#include <limits>

#include "essgraph/synth/plan_report.h"

namespace essgraph {

double FootSlidingCm(const std::vector<FramePositions>& frames, std::uint32_t* contact_frames,
                     const std::vector<bool>* only) {
  float floor = std::numeric_limits<float>::infinity();
  for (const FramePositions& f : frames) floor = std::min(floor, f.col(1).minCoeff());
  double sum = 0;
  std::uint32_t counted = 0;
  for (std::size_t k = 1; k < frames.size(); ++k) {
    if (only && !(*only)[k]) continue;
    double frame_sum = 0;
    std::uint32_t n = 0;
    for (Eigen::Index v = 0; v < frames[k].rows(); ++v) {
      if (frames[k](v, 1) > floor + kContactHeight || frames[k - 1](v, 1) > floor + kContactHeight) continue;
      frame_sum += Eigen::Vector2d(frames[k](v, 0) - frames[k - 1](v, 0), frames[k](v, 2) - frames[k - 1](v, 2)).norm();
      ++n;
    }
    if (n) {
      sum += frame_sum / n;
      ++counted;
    }
  }
  if (contact_frames) *contact_frames = counted;
  return counted ? 100.0 * sum / counted : 0.0;
}

}  // namespace essgraph
