// The script of `essgraph-client drive`: timed steering commands, one JSON file (docs/client_guide.md
// "Drive scripts"):
//   {"commands": [{"at_s": 2.0, "path": {<a path constraint, as in path files>, "relative": true}},
//                 {"at_s": 4.0, "behaviour": "run"},
//                 {"at_s": 6.0, "poses": {<a pose constraint, as in poses files>}},
//                 {"at_s": 8.0, "stop": true}]}
// Each command has `at_s` (seconds of stream time, >= 0, non-decreasing down the list) and exactly one
// of path / behaviour / poses / stop; the path and poses parts go through the constraint-file parser
// (constraint_json.h), so they are refused with the words a path or poses file would be.
#pragma once

#include <grpcpp/support/status.h>

#include <string>
#include <vector>

#include "essgraph/v1/essgraph.pb.h"

namespace essgraph::client {

/// At most this many commands in one script.
inline constexpr std::size_t kMaxScriptCommands = 10000;

struct ScriptCommand {
  double at_s = 0;                     ///< seconds of stream time: sent once (last index received + 1) / fps >= at_s
  bool relative = false;               ///< path commands: the points are in the character's frame at send time
  essgraph::v1::DriveRequest request;  ///< the command, command_id = its position in the script
};

/// Parses a script's text; mesh files of pose commands are relative to `base_dir`. INVALID_ARGUMENT
/// naming the command and field ("commands[2].at_s must be ...") for anything malformed, an unknown key
/// included.
grpc::Status ParseDriveScript(const std::string& text, const std::string& base_dir, std::vector<ScriptCommand>* out);

/// Reads `file` and parses it (errors prefixed with the file name; meshes relative to its folder).
grpc::Status LoadDriveScript(const std::string& file, std::vector<ScriptCommand>* out);

}  // namespace essgraph::client
