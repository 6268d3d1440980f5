// essgraph-client: the thin client of the essgraph synthesis service (proto/essgraph/v1/essgraph.proto).
// Links the wire contract, the Draco frame codec, gRPC, nlohmann_json and CLI11; never essgraph core.
//
// Exit codes: 0 success (health: SERVING), 1 the operation failed ("essgraph-client: error: CODE:
// message" on stderr, CODE the gRPC status name), 2 the command line is wrong.
#include <CLI/CLI.hpp>
#include <functional>
#include <memory>

#include "commands.h"

namespace {

using essgraph::client::ConnectionOptions;
using essgraph::client::DriveArgs;
using essgraph::client::SynthArgs;

constexpr const char* kFormatHelp =
    "obj or ply (frame_*.obj / .ply, one file per frame; default obj) or glb (clip.glb: the whole clip, glTF 2.0 "
    "with Draco, docs/client_guide.md)";

/// The command to run once the command line has parsed (set by the chosen subcommand).
using Action = std::function<int()>;

void AddConnectionOptions(CLI::App& app, ConnectionOptions& conn) {
  app.add_option("--server", conn.server, "HOST:PORT of essgraph-server (default localhost:50051)")
      ->envname("ESSGRAPH_SERVER");
  app.add_option("--deadline-s", conn.deadline_s, "deadline of the whole call in seconds (default 120)")
      ->check(CLI::PositiveNumber);
  essgraph::client::AddSecurityOptions(app, conn.security);
}

void AddDatasets(CLI::App& app, const ConnectionOptions& conn, Action& action) {
  auto as_json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("datasets", "list the server's datasets: clips, frames, labels, graph status");
  cmd->add_flag("--json", *as_json, "print JSON");
  cmd->callback([&conn, &action, as_json] { action = [&conn, as_json] { return RunDatasets(conn, *as_json); }; });
}

void AddStats(CLI::App& app, const ConnectionOptions& conn, Action& action) {
  auto as_json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("stats", "the server's counters (streams, frames, bytes, cache, memory)");
  cmd->add_flag("--json", *as_json, "print JSON");
  cmd->callback([&conn, &action, as_json] { action = [&conn, as_json] { return RunStats(conn, *as_json); }; });
}

void AddHealth(CLI::App& app, const ConnectionOptions& conn, Action& action) {
  auto service = std::make_shared<std::string>();
  CLI::App* cmd =
      app.add_subcommand("health", "grpc.health.v1 check: prints SERVING or NOT_SERVING; exit 0 only when SERVING");
  cmd->add_option("--service", *service, "service name (default: the whole server, \"\")");
  cmd->callback([&conn, &action, service] { action = [&conn, service] { return RunHealth(conn, *service); }; });
}

void AddSynth(CLI::App& app, const ConnectionOptions& conn, Action& action) {
  auto a = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "stream a clip along a path or through poses; write frames, report.json, trajectory.svg");
  cmd->add_option("--dataset", a->dataset, "dataset name on the server (see `datasets`)")->required();
  CLI::Option_group* constraint = cmd->add_option_group("constraint", "exactly one of --path or --poses");
  constraint->add_option("--path", a->path_file, "path constraint JSON (README \"Constraint files\")");
  constraint->add_option("--poses", a->poses_file, "pose/time constraint JSON (README \"Constraint files\")");
  constraint->require_option(1);
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->add_option("--format", a->format, kFormatHelp)->check(CLI::IsMember({"obj", "ply", "glb"}));
  cmd->add_option("--bits", a->bits, "quantisation bits per coordinate, 1..20 (default: the server's, 14)")
      ->check(CLI::Range(1, 20));
  cmd->add_option("--first", a->first, "output index of the first frame to receive");
  cmd->add_option("--count", a->count, "frames to receive from --first (default: to the end)");
  cmd->add_option("--budget-ms", a->budget_ms, "plan search budget in milliseconds (default: the server's, 50)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--live", a->live,
                "stream while planning (SynthesizeRequest.live): frames start after the first horizon, plan updates "
                "follow");
  cmd->callback([&conn, &action, a] { action = [&conn, a] { return RunSynth(conn, *a); }; });
}

void AddDrive(CLI::App& app, const ConnectionOptions& conn, Action& action) {
  auto a = std::make_shared<DriveArgs>();
  CLI::App* cmd = app.add_subcommand(
      "drive",
      "a steered live stream (Drive): start along --path, play the --script of timed commands; write frames, "
      "report.json (with steers and continuity), trajectory.svg");
  cmd->add_option("--dataset", a->synth.dataset, "dataset name on the server (see `datasets`)")->required();
  cmd->add_option("--path", a->synth.path_file, "path constraint JSON of the opening request")->required();
  cmd->add_option("--script", a->script_file,
                  "drive script JSON: {\"commands\": [{\"at_s\", path | behaviour | "
                  "poses | stop}]} (docs/client_guide.md)")
      ->required();
  cmd->add_option("--out", a->synth.out, "output folder")->required();
  cmd->add_option("--format", a->synth.format, kFormatHelp)->check(CLI::IsMember({"obj", "ply", "glb"}));
  cmd->add_option("--bits", a->synth.bits, "quantisation bits per coordinate, 1..20 (default: the server's, 14)")
      ->check(CLI::Range(1, 20));
  cmd->add_option("--budget-ms", a->synth.budget_ms, "plan search budget in milliseconds (default: the server's, 50)")
      ->check(CLI::PositiveNumber);
  cmd->callback([&conn, &action, a] { action = [&conn, a] { return RunDrive(conn, *a); }; });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"essgraph-client: thin client of the essgraph synthesis service"};
  app.require_subcommand(1);
  app.fallthrough();  // --server / --deadline-s may also follow the command name
  app.set_version_flag("--version", "essgraph-client 0.1.0");
  ConnectionOptions conn;
  Action action;
  AddConnectionOptions(app, conn);
  AddDatasets(app, conn, action);
  AddStats(app, conn, action);
  AddHealth(app, conn, action);
  AddSynth(app, conn, action);
  AddDrive(app, conn, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (grpc::Status st = essgraph::client::LoadSecurity(conn.security); !st.ok()) {
    essgraph::client::ReportError(st);
    return 2;
  }
  return action ? action() : 2;
}
