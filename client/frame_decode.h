// Decoding a Synthesize stream's frames in either order-preserving encoding (TEMPORAL_GRID, the
// server's default, or SEQUENTIAL_POINT_CLOUD), for essgraph-client and essgraph-load: the header
// starts a codec::FrameStreamDecoder, then every frame goes through it in stream order. Header-only so
// both tools use it without another library (each links the proto and the codec already).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "client_common.h"
#include "codec/frame_codec.h"
#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

/// Starts `decoder` for the stream `header` announces. DATA_LOSS for an encoding that cannot be decoded
/// to the topology's vertices (edgebreaker, unknown) or a header without a usable grid step.
inline grpc::Status StartDecoder(codec::FrameStreamDecoder& decoder, const essgraph::v1::Header& header) {
  const int e = header.encoding().encoding();
  // A server from before TEMPORAL_GRID may leave it unset: its only encoding was the sequential one.
  const auto encoding = e == essgraph::v1::FRAME_ENCODING_UNSPECIFIED ? codec::FrameEncoding::kSequentialPointCloud
                                                                      : static_cast<codec::FrameEncoding>(e);
  const essgraph::Status st = decoder.Start(encoding, header.vertex_count(), header.grid_step_m());
  if (!st.ok()) return DataLoss("header: " + st.message());
  return grpc::Status::OK;
}

/// The frame's positions in its local coordinates (its placement not applied) into `xyz`. DATA_LOSS
/// naming the frame for corrupt bytes, a wrong vertex count, or a delta the stream cannot resolve.
inline grpc::Status DecodeFrame(codec::FrameStreamDecoder& decoder, const essgraph::v1::Frame& frame,
                                std::vector<float>* xyz) {
  const std::string& d = frame.draco();
  const essgraph::Status st = decoder.Decode(std::span(reinterpret_cast<const std::uint8_t*>(d.data()), d.size()),
                                             frame.keyframe(), frame.delta_order(), xyz);
  if (!st.ok()) return DataLoss("frame " + std::to_string(frame.index()) + ": " + st.message());
  return grpc::Status::OK;
}

}  // namespace essgraph::client
