// glTF export end to end: the built-in character's demo clip (docs/examples/walk_then_run.json) written
// as clip.glb by `essgraph-client synth --format glb` against an essgraph-server subprocess and by
// `essgraph synth --format glb` (Draco, and --glb-compression none), each run through the Khronos
// glTF-Validator (tests/gltf/validate.mjs; npm gltf-validator, a devDependency of web/package.json that
// scripts/setup.sh installs into web/node_modules with npm ci): no
// errors (warnings and infos are listed in the output). The client's file is loaded and played with
// three.js's GLTFLoader and AnimationMixer (tests/gltf/three_load.mjs: Draco decoded by draco3d, every
// frame shown alone at its time). The Draco file is also held to the goal of issue 15: at least 10x
// smaller than the same clip's OBJ frames.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "subprocess.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const proc::Binaries kBin{ESSGRAPH_SERVER_BIN, ESSGRAPH_CLIENT_BIN, ESSGRAPH_CLI_BIN};
const fs::path kExamples = ESSGRAPH_EXAMPLES_DIR;
const fs::path kSeed = ESSGRAPH_GLB_SEED_GRAPH;
const fs::path kValidator = ESSGRAPH_GLTF_VALIDATOR;
const fs::path kNodeModules = ESSGRAPH_NODE_MODULES;
// The same plan on both sides (a work budget, as the cross-process test uses).
const std::string kRequest = " --path '" + (kExamples / "walk_then_run.json").string() + "' --budget-ms 10000";

fs::path FreshDir(const std::string& name) {
  const fs::path d = fs::path(ESSGRAPH_GLB_WORK_DIR) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string Quote(const fs::path& p) {
  std::string q(1, '\'');
  q += p.string();
  q += '\'';
  return q;
}

json ReadJson(const fs::path& file) { return json::parse(proc::ReadText(file), nullptr, false); }

std::uintmax_t FilesBytes(const fs::path& dir, const std::string& ext, std::size_t* count) {
  std::uintmax_t bytes = 0;
  *count = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) bytes += e.file_size(), ++*count;
  return bytes;
}

/// The validator's reports, one per file (validate.mjs prints a JSON line each); empty on failure to run.
std::vector<json> Validate(const std::vector<fs::path>& files, const fs::path& log) {
  std::string cmd = ESSGRAPH_NODE_BIN;
  cmd += ' ';
  cmd += Quote(kValidator);
  cmd += ' ';
  cmd += Quote(kNodeModules);
  for (const fs::path& f : files) {
    cmd += ' ';
    cmd += Quote(f);
  }
  const proc::Run r = proc::Shell(cmd, log);
  std::vector<json> out;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    json j = json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(std::move(j));
  }
  return out;
}

/// Zero errors. Every error and warning is printed; infos and hints once per code, with their count.
void ExpectValid(const json& report, std::uint32_t frames) {
  const std::string file = report.value("file", "?");
  const std::string name = fs::path(file).parent_path().filename().string();
  std::map<std::string, std::pair<int, json>> notes;  // "severity code" -> (count, first message)
  for (const json& m : report["messages"]) {
    const std::string severity = m.value("severity", "?");
    if (severity == "error" || severity == "warning") {
      std::printf("[ validator ] %s: %s %s %s: %s\n", name.c_str(), severity.c_str(), m.value("code", "?").c_str(),
                  m["pointer"].is_string() ? m["pointer"].get<std::string>().c_str() : "",
                  m.value("message", "").c_str());
    } else {
      auto& [count, first] = notes[severity + " " + m.value("code", "?")];
      if (count++ == 0) first = m;
    }
  }
  for (const auto& [what, note] : notes)
    std::printf("[ validator ] %s: %s x%d, first at %s: %s\n", name.c_str(), what.c_str(), note.first,
                note.second["pointer"].is_string() ? note.second["pointer"].get<std::string>().c_str() : "-",
                note.second.value("message", "").c_str());
  std::printf("[ validator ] %s (%s): %d errors, %d warnings, %d infos, %d hints\n", file.c_str(),
              report.value("validator", "?").c_str(), report.value("errors", -1), report.value("warnings", -1),
              report.value("infos", -1), report.value("hints", -1));
  EXPECT_EQ(report.value("errors", -1), 0) << file;
  ASSERT_TRUE(report["info"].is_object()) << file;
  EXPECT_EQ(report["info"].value("drawCallCount", 0u), frames) << file << ": one primitive per frame";
  EXPECT_EQ(report["info"].value("animationCount", 0u), 1u) << file;
}

TEST(GlbExport, DemoClipFromBothToolsPassesTheKhronosValidatorAndIsTenTimesSmallerThanObj) {
  ASSERT_TRUE(fs::exists(kSeed)) << "the build_builtin_graph fixture did not run: " << kSeed;
  for (const char* package : {"gltf-validator", "three", "draco3d"})
    ASSERT_TRUE(fs::exists(kNodeModules / package / "package.json"))
        << "the npm package " << package << " is not in " << kNodeModules
        << ": run scripts/setup.sh (npm ci of web/package-lock.json; scripts/test.sh runs it)";
  const fs::path dir = FreshDir("demo");
  const fs::path log = dir / "commands.log";
  proc::SeedCache(kBin, dir / "cache", kSeed, log);
  proc::ServerProcess server(kBin, dir / "cache", dir / "server.log", {});
  ASSERT_TRUE(server.WaitReady()) << "see " << server.log();
  const fs::path streamed = dir / "streamed";
  const proc::Run c =
      server.Client("synth --dataset builtin --format glb --out " + Quote(streamed) + kRequest + " --deadline-s 300");
  ASSERT_EQ(c.exit_code, 0) << c.out << " (see " << server.log() << ".client-stderr)";
  EXPECT_EQ(server.Stop(), 0);

  auto offline = [&](const std::string& name, const std::string& flags) {
    const fs::path out = dir / name;
    const proc::Run o = proc::Shell(
        kBin.cli + " synth " + Quote(kSeed) + " --dataset builtin --out " + Quote(out) + " " + flags + kRequest, log);
    EXPECT_EQ(o.exit_code, 0) << o.out << " (see " << log << ")";
    return out;
  };
  const fs::path draco = offline("offline_draco", "--format glb");
  const fs::path none = offline("offline_none", "--format glb --glb-compression none");
  const fs::path obj = offline("offline_obj", "--format obj");
  if (::testing::Test::HasFailure()) return;

  const json rs = ReadJson(streamed / "report.json"), rd = ReadJson(draco / "report.json"),
             rn = ReadJson(none / "report.json"), ro = ReadJson(obj / "report.json");
  ASSERT_TRUE(rs.is_object() && rd.is_object() && rn.is_object() && ro.is_object());
  ASSERT_EQ(rs["segments"], ro["segments"]) << "both tools must make the same clip";
  const std::uint32_t frames = ro["frames"];
  ASSERT_GT(frames, 100u);
  for (const json* r : {&rs, &rd, &rn}) {
    ASSERT_TRUE((*r)["glb"].is_object()) << r->dump();
    EXPECT_EQ((*r)["glb"]["frames"], frames);
    EXPECT_EQ((*r)["glb"]["file"], "clip.glb");
  }
  EXPECT_EQ(rs["glb"]["compression"], "KHR_draco_mesh_compression");
  EXPECT_EQ(rd["glb"]["compression"], "KHR_draco_mesh_compression");
  EXPECT_EQ(rn["glb"]["compression"], "none");
  std::size_t n = 0;
  EXPECT_EQ(FilesBytes(streamed, ".obj", &n), 0u) << "glb writes no frame files";
  EXPECT_EQ(FilesBytes(draco, ".obj", &n), 0u);

  const std::vector<json> reports =
      Validate({streamed / "clip.glb", draco / "clip.glb", none / "clip.glb"}, dir / "validator.stderr");
  ASSERT_EQ(reports.size(), 3u) << "the validator did not report on every file (see " << dir / "validator.stderr"
                                << ")";
  for (const json& r : reports) ExpectValid(r, frames);
  // The uncompressed file is validated down to its data: every accessor's bounds and every normal.
  EXPECT_EQ(reports[2].value("warnings", -1), 0) << reports[2].dump();

  // three.js, as a page loads it.
  std::string cmd = ESSGRAPH_NODE_BIN;
  for (const std::string& arg : {Quote(kValidator.parent_path() / "three_load.mjs"), Quote(kNodeModules),
                                 Quote(streamed / "clip.glb"), std::to_string(frames), rs["fps"].dump()}) {
    cmd += ' ';
    cmd += arg;
  }
  const proc::Run three = proc::Shell(cmd, dir / "three.stderr");
  std::printf("[ three.js ] %s", three.out.c_str());
  EXPECT_EQ(three.exit_code, 0) << three.out << " (see " << dir / "three.stderr"
                                << ")";
  const json loaded = json::parse(three.out, nullptr, false);
  ASSERT_TRUE(loaded.is_object()) << three.out;
  EXPECT_EQ(loaded["frames"], frames);
  EXPECT_EQ(loaded["frames_shown_alone"], frames);
  EXPECT_EQ(loaded["vertices"], 3814);
  EXPECT_EQ(loaded["triangles"], 7624);

  std::size_t obj_files = 0;
  const std::uintmax_t obj_bytes = FilesBytes(obj, ".obj", &obj_files);
  EXPECT_EQ(obj_files, frames);
  const std::uintmax_t glb_streamed = fs::file_size(streamed / "clip.glb"),
                       glb_draco = fs::file_size(draco / "clip.glb"), glb_none = fs::file_size(none / "clip.glb");
  EXPECT_EQ(rs["glb"]["bytes"], glb_streamed);
  std::printf(
      "[ measured ] %u frames: OBJ frames %.2f MB; clip.glb Draco %.2f MB (client, %.1fx smaller than OBJ; written "
      "in %.0f ms) and %.2f MB (essgraph synth, %.1fx; %.0f ms); uncompressed %.2f MB (%.1fx)\n",
      frames, obj_bytes / 1e6, glb_streamed / 1e6, double(obj_bytes) / glb_streamed,
      rs["glb"]["encode_ms"].get<double>(), glb_draco / 1e6, double(obj_bytes) / glb_draco,
      rd["glb"]["encode_ms"].get<double>(), glb_none / 1e6, double(obj_bytes) / glb_none);
  EXPECT_GE(double(obj_bytes), 10.0 * glb_streamed) << "issue 15's goal: the .glb at least 10x smaller than OBJ";
  EXPECT_GE(double(obj_bytes), 10.0 * glb_draco);
  if (!::testing::Test::HasFailure()) fs::remove_all(obj);  // 50 MB of OBJ, kept only when something failed
}

}  // namespace
}  // namespace essgraph
