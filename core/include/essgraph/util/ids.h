// Typed indices for frames and clips, so that a clip index cannot be passed where a frame index is expected.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>

namespace essgraph {

template <class Tag>
struct Id {
  std::uint32_t value = 0;
  constexpr Id() = default;
  constexpr explicit Id(std::uint32_t v) : value(v) {}
  constexpr auto operator<=>(const Id&) const = default;
  constexpr Id& operator++() {
    ++value;
    return *this;
  }
};

using ClipId = Id<struct ClipTag>;
/// A node of the graph: a frame numbered 0..N-1 across all clips of a dataset, clip by clip.
using FrameId = Id<struct FrameTag>;

/// A frame addressed inside its clip.
struct ClipFrame {
  ClipId clip;
  std::uint32_t frame = 0;
  constexpr auto operator<=>(const ClipFrame&) const = default;
};

}  // namespace essgraph

template <class Tag>
struct std::hash<essgraph::Id<Tag>> {
  std::size_t operator()(essgraph::Id<Tag> id) const noexcept { return std::hash<std::uint32_t>{}(id.value); }
};
