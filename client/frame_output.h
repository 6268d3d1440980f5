// Turning a received frame into a file: placement to world space, then the same OBJ / PLY bytes
// `essgraph synth` writes (core's WriteMeshFile: OBJ "v %.9g %.9g %.9g" + 1-based "f a b c"; PLY binary
// little endian, float x y z, "list uchar int vertex_indices", "comment essgraph"). glb is one file per
// clip (glb::kClipFileName, glb_writer.h), written by the frame sink once the stream has ended.
#pragma once

#include <grpcpp/support/status.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

enum class OutputFormat { kObj, kPly, kGlb };

/// "obj", "ply", "glb" (the command lines check the name; anything else is obj).
OutputFormat ParseOutputFormat(const std::string& name);

/// world = R_y(yaw) local + (x, 0, z), in place on row-major xyz (essgraph.v1.Placement).
void ApplyPlacement(const essgraph::v1::Placement& placement, std::vector<float>& xyz);

/// OBJ text: vertices with "%.9g", faces 1-based, 3 indices per triangle.
std::string ObjText(std::span<const float> xyz, std::span<const std::uint32_t> triangles);
/// Binary little-endian PLY bytes (this code assumes a little-endian host, as the server does).
std::string PlyBytes(std::span<const float> xyz, std::span<const std::uint32_t> triangles);

/// Writes `data` to `path` through a hidden temporary file and a rename (a reader never sees half a
/// file). No fsync per frame, unlike core's AtomicWriteFile: frames are rewritable output, not state.
grpc::Status WriteFileAtomically(const std::string& path, const std::string& data);

/// "frame_%05u.obj" / ".ply" in `dir` (obj and ply only).
std::string FramePath(const std::string& dir, std::uint32_t index, OutputFormat format);

/// Writes one frame's world positions with the topology in `format` (obj or ply).
grpc::Status WriteFrame(const std::string& dir, std::uint32_t index, OutputFormat format, std::span<const float> xyz,
                        std::span<const std::uint32_t> triangles);

}  // namespace essgraph::client
