// The README's constraint files (the ones `essgraph synth --path / --poses` reads), parsed into the
// request messages of essgraph.v1 by the parser core uses too (essgraph::constraint_json), so a malformed
// file is refused before any connection, with the same words; what needs the dataset (labels exist,
// frame ids in range, mesh topology) is checked by the server.
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

/// The whole file, or INVALID_ARGUMENT naming it.
grpc::Status ReadFileBytes(const std::string& path, std::string* out);

/// {"points": [[x, y, z], ...], "behaviours": [{"label", "from_m", "to_m"}], "speed_mps"} -> PathConstraint
/// (points sent packed in points_xyz). INVALID_ARGUMENT "FILE: path: ..." for anything malformed.
grpc::Status ParsePathText(const std::string& text, essgraph::v1::PathConstraint* out);

/// {"poses": [{"frame": f | "mesh": "file", "time_s": t}], "tolerance_s": tol} -> PoseConstraint. Mesh
/// files are read (relative to `base_dir`, the poses file's folder) and sent by content, with the
/// format taken from the extension (.obj, .ply, .off; otherwise the server guesses).
grpc::Status ParsePosesText(const std::string& text, const std::string& base_dir, essgraph::v1::PoseConstraint* out);

/// Reads `file` and parses it as above; errors are prefixed with the file name.
grpc::Status LoadPathFile(const std::string& file, essgraph::v1::PathConstraint* out);
grpc::Status LoadPosesFile(const std::string& file, essgraph::v1::PoseConstraint* out);

/// The mesh format an extension names (case-insensitive), UNSPECIFIED when unknown.
essgraph::v1::MeshFormat MeshFormatFromName(const std::string& name);

}  // namespace essgraph::client
