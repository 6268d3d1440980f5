// The commands of essgraph-client. Each returns the process exit code: 0 success, 1 the operation
// failed (the error is already printed as "essgraph-client: error: CODE: message").
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "client_common.h"

namespace essgraph::client {

struct SynthArgs {
  std::string dataset;
  std::string path_file, poses_file;  ///< exactly one is set (the command line enforces it)
  std::string out;
  std::string format = "obj";                 ///< obj, ply (a file per frame) or glb (clip.glb)
  std::uint32_t bits = 0;                     ///< quantisation bits, 0: the server's default (14)
  std::optional<std::uint32_t> first, count;  ///< output frame window; absent: every frame
  std::uint32_t budget_ms = 0;                ///< plan search budget, 0: the server's default
  bool live = false;                          ///< SynthesizeRequest.live: stream while planning
};

/// `drive`: the opening request (path_file, never poses; `live` is implied and `first`/`count` unused)
/// and the script of timed commands (drive_script.h).
struct DriveArgs {
  SynthArgs synth;
  std::string script_file;
};

int RunDatasets(const ConnectionOptions& conn, bool json);
int RunStats(const ConnectionOptions& conn, bool json);
/// Prints SERVING / NOT_SERVING / ...; exit 0 only when SERVING (the container HEALTHCHECK).
int RunHealth(const ConnectionOptions& conn, const std::string& service);
int RunSynth(const ConnectionOptions& conn, const SynthArgs& args);
/// Exit 1 also when a takeover breaks continuity (report.json is written first).
int RunDrive(const ConnectionOptions& conn, const DriveArgs& args);

}  // namespace essgraph::client
