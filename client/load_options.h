// essgraph-load: the options of one load run and the request mix they describe (issue 6).
// Thin client: no header of essgraph core is included anywhere under client/.
#pragma once

#include <grpcpp/support/status.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "client_common.h"
#include "essgraph/v1/essgraph.pb.h"
#include "steer_geometry.h"

namespace essgraph::load {

struct LoadOptions {
  std::string server = "localhost:50051";  ///< HOST:PORT
  client::Security security;               ///< TLS and token (client_common.h)
  std::string dataset = "builtin";         ///< dataset of the --path / --poses requests
  std::string path_file, poses_file;       ///< constraint files (README "Constraint files"); both: a 50/50 mix
  std::string mix_file;                    ///< JSON list of {dataset, path | poses, weight}

  std::uint32_t concurrency =
      1;  ///< C: streams in flight at once (closed loop: a slot starts its next stream when one ends)
  std::uint32_t connections = 1;  ///< K: distinct HTTP/2 connections; slot i uses connection i % K
  double duration_s = 0;  ///< measure this long after the warm-up, then stop (0: only --requests bounds the run)
  double warmup_s =
      0;  ///< run this long before measuring (streams started then, and frames received then, are not counted)
  std::uint64_t requests = 0;  ///< stop after this many streams were started (0: only --duration bounds the run)
  double rate = 0;             ///< target stream starts per second over all slots (0: as fast as slots free up)
  double ramp_s = 0;           ///< slot i becomes active at ramp_s * i / C
  double backoff_ms = 0;       ///< a slot whose stream failed waits this long before its next one

  std::uint32_t slow_readers = 0;  ///< the first N slots read at slow_fps frames per second
  double slow_fps = 0;             ///< frames per second of a slow reader

  std::int64_t cancel_after = -1;  ///< cancel a stream after this many frames (-1: never; 0: right after the header)
  double cancel_fraction = 1;      ///< fraction of streams that are cancelled (when cancel_after >= 0)
  bool cancel_random = false;  ///< each cancelled stream draws its point uniformly in [before the header, cancel_after]

  std::uint32_t frames = 0;     ///< request only this many frames per stream (FrameRange.count; 0: the whole clip)
  std::uint32_t bits = 0;       ///< quantisation bits (0: the server's default)
  std::uint32_t budget_ms = 0;  ///< plan search budget (0: the server's default)
  bool decode = false;          ///< decode every frame (Draco) to include the client's decode cost
  bool vary = false;            ///< make every request distinct (defeats the server's plan cache; see VaryRequest)

  std::uint32_t window_kb =
      0;  ///< per-stream HTTP/2 receive window, KiB, BDP probing off (0: gRPC's default, BDP-grown)
  std::int64_t server_pid = 0;   ///< read the server's RSS from /proc/PID/status (else GetServerStats)
  double deadline_s = 600;       ///< per-stream deadline
  double settle_s = 5;           ///< after the run, wait up to this long for open_streams to return to its start level
  double sample_interval_s = 1;  ///< timeline sampling period
  std::uint64_t seed = 1;        ///< random choices (mix entries, cancel points)
  bool json = false;             ///< JSON on stdout (the table then goes to stderr)

  bool live = false;  ///< set SynthesizeRequest.live on every request (frames counted to the end of the stream)
  bool reuse_topology = false;  ///< learn each dataset's content hash first and send it as topology_hash
  bool burst = false;           ///< all C streams start at once (no ramp, no warm-up, no --rate); see ResolveDefaults
  /// Steer every stream (the Drive RPC instead of Synthesize) this many seconds of stream time apart
  /// with a new path from where the character is (SteerPath); absent: no steering. Must be > 0.
  std::optional<double> steer_every_s;
};

/// What the options leave open: without --duration and --requests, a burst runs exactly one stream per
/// slot (requests = C) and anything else 10 s (duration_s = 10).
void ResolveDefaults(LoadOptions* opt);

/// One kind of request of the mix.
struct RequestTemplate {
  std::string label;  ///< "path:FILE" / "poses:FILE" (reports)
  double weight = 1;
  essgraph::v1::SynthesizeRequest request;
};

/// The templates the options describe (--path, --poses, --mix), with --frames / --bits / --budget-ms
/// applied. INVALID_ARGUMENT naming the file for anything malformed; an empty mix is an error.
grpc::Status BuildTemplates(const LoadOptions& opt, std::vector<RequestTemplate>* out);

/// A distinct variant of `t` drawn from u1, u2, u3 (uniform in [0, 1)): a path is rotated about its
/// first point by 2 pi u1 and scaled on the floor by 0.8 + 0.45 u2 (behaviour intervals with it); pose
/// targets' times are scaled by 0.85 + 0.3 u3. Same constraint kind, same dataset, a different plan.
essgraph::v1::SynthesizeRequest VaryRequest(const essgraph::v1::SynthesizeRequest& t, double u1, double u2, double u3);

/// --reuse-topology: sets every template's topology_hash to its dataset's content hash (GetDataset).
grpc::Status LearnTopologyHashes(const LoadOptions& opt, std::vector<RequestTemplate>* templates);

/// Checks the combination of options (counts, fractions, --burst without --warmup / --ramp / --rate,
/// --steer-every > 0); INVALID_ARGUMENT otherwise.
grpc::Status ValidateOptions(const LoadOptions& opt);

/// Checks the templates against the options: with --steer-every every template must be a path (it is
/// the opening request of a Drive stream); INVALID_ARGUMENT naming the first that is not.
grpc::Status ValidateTemplates(const LoadOptions& opt, const std::vector<RequestTemplate>& templates);

/// Horizontal length of a path (metres; either point form).
double PathLength(const essgraph::v1::PathConstraint& p);

/// The path of a --steer-every command: an arc from the character (`frame`, client/steer_geometry.h)
/// as long as what remains of the template path after `travelled_m` (at least `min_length_m`), turning
/// by `turn_rad` over its length (positive: left), points every 0.5 m in world coordinates; the
/// template's behaviours shifted back by `travelled_m` and clipped to the arc (those that end before are
/// dropped), its speed kept.
essgraph::v1::PathConstraint SteerPath(const essgraph::v1::PathConstraint& tmpl, double travelled_m,
                                       const client::CharacterFrame& frame, double turn_rad, double min_length_m = 2);

}  // namespace essgraph::load
