// What the end-to-end tests share about reading a stream: receiving a Synthesize stream, decoding
// its frames and placing them in the world (as the clients do, client/frame_output.cpp).
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/v1/essgraph.grpc.pb.h"

namespace essgraph::server::e2e {

struct Received {
  v1::Header header;
  std::vector<v1::Frame> frames;
  grpc::Status status;
};

inline Received Receive(v1::EssGraph::Stub& stub, const v1::SynthesizeRequest& req) {
  Received r;
  grpc::ClientContext ctx;
  auto reader = stub.Synthesize(&ctx, req);
  v1::SynthesizeResponse msg;
  if (reader->Read(&msg)) {
    EXPECT_TRUE(msg.has_header());
    r.header = msg.header();
    while (reader->Read(&msg)) {
      EXPECT_TRUE(msg.has_frame());
      r.frames.push_back(msg.frame());
    }
  }
  r.status = reader->Finish();
  return r;
}

inline essgraph::Status Start(codec::FrameStreamDecoder& dec, const v1::Header& h) {
  return dec.Start(codec::FrameEncoding(h.encoding().encoding()), h.vertex_count(), h.grid_step_m());
}

inline essgraph::Status Decode(codec::FrameStreamDecoder& dec, const v1::Frame& f, std::vector<float>* xyz) {
  return dec.Decode(std::span(reinterpret_cast<const std::uint8_t*>(f.draco().data()), f.draco().size()), f.keyframe(),
                    f.delta_order(), xyz);
}

inline void Place(const v1::Placement& p, std::vector<float>& xyz) {  // as the clients do (frame_output.cpp)
  const double c = std::cos(p.yaw_rad()), s = std::sin(p.yaw_rad());
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    const double x = xyz[i], z = xyz[i + 2];
    xyz[i] = float(c * x + s * z + p.x_m());
    xyz[i + 2] = float(-s * x + c * z + p.z_m());
  }
}

}  // namespace essgraph::server::e2e
