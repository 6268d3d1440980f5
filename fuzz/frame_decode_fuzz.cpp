// libFuzzer harness: the codec's frame decoder (codec::FrameStreamDecoder over DecodePositions,
// DecodeKeyframe and DecodeDelta), as a client decodes a Synthesize stream: Start with the header's
// encoding and vertex count, then every frame in order with its keyframe flag and delta order.
//
// Input: byte 0 picks the encoding (odd: TEMPORAL_GRID on a grid of 1/1024 m, even: SEQUENTIAL_POINT_CLOUD),
// byte 1 is the vertex count - 1; then frames, each a flags byte (bit 0: keyframe, bits 1-2: delta order
// 0..3), a 16-bit little-endian length and that many bytes of Draco (the last frame takes what is left).
// Every frame must decode to exactly the topology's vertices, finite, or be refused with a Status; after a
// refusal the decoder must refuse deltas until the next keyframe.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "codec/frame_codec.h"

namespace {

void Check(bool ok) {
  if (!ok) std::abort();  // a broken promise of the decoder: a finding
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  namespace codec = essgraph::codec;
  const auto encoding =
      (data[0] & 1) ? codec::FrameEncoding::kTemporalGrid : codec::FrameEncoding::kSequentialPointCloud;
  const std::uint32_t vertices = std::uint32_t(data[1]) + 1;
  codec::FrameStreamDecoder decoder;
  Check(decoder.Start(encoding, vertices, 1.0 / 1024).ok());
  std::vector<float> xyz;
  bool chain_broken = true;  // no keyframe yet
  std::size_t at = 2;
  while (at + 3 <= size) {
    const std::uint8_t flags = data[at];
    const std::size_t length = std::min<std::size_t>(data[at + 1] | (std::size_t(data[at + 2]) << 8), size - at - 3);
    const std::span<const std::uint8_t> frame(data + at + 3, length);
    at += 3 + length;
    const bool keyframe = flags & 1;
    const essgraph::Status st = decoder.Decode(frame, keyframe, (flags >> 1) & 3, &xyz);
    if (!st.ok()) {
      chain_broken = encoding == codec::FrameEncoding::kTemporalGrid;
      continue;
    }
    Check(encoding != codec::FrameEncoding::kTemporalGrid || keyframe || !chain_broken);
    if (keyframe) chain_broken = false;
    Check(xyz.size() == std::size_t(vertices) * 3);
    for (const float x : xyz) Check(std::isfinite(x));
    if (encoding == codec::FrameEncoding::kTemporalGrid) {
      for (const std::int32_t q : decoder.grid()) Check(q <= codec::kMaxGridValue && q >= -codec::kMaxGridValue);
    }
  }
  return 0;
}
