// Helpers for tests that drive the real binaries (essgraph-server, essgraph-client, essgraph) as
// subprocesses on loopback: a shell runner that captures stdout, a server process on a free port (port 0,
// read back from its log) waited for until `essgraph-client health` says SERVING, and a cache seeded from
// the ctest fixture's graph of the built-in character. Header-only; used by tests/load and tests/e2e.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

extern char** environ;

namespace essgraph::proc {

namespace fs = std::filesystem;

struct Run {
  int exit_code = -1;
  std::string out;
};

/// Runs a shell command; stdout is captured, stderr appended to `stderr_log`.
inline Run Shell(const std::string& cmd, const fs::path& stderr_log) {
  Run r;
  const std::string full = cmd + " 2>>" + stderr_log.string();
  FILE* p = popen(full.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

/// The whole text of a file ("" if it cannot be read).
inline std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The paths of the binaries and where a test keeps its files.
struct Binaries {
  std::string server, client, cli;
};

/// The built-in character's content hash, from `essgraph dataset info builtin --json` ("" on failure).
inline std::string BuiltinContentHash(const Binaries& bin, const fs::path& stderr_log) {
  const Run info = Shell(bin.cli + " dataset info builtin --json", stderr_log);
  if (info.exit_code != 0) return "";
  const nlohmann::json j = nlohmann::json::parse(info.out, nullptr, false);
  if (j.is_discarded() || !j.contains("content_hash")) return "";
  return j["content_hash"].get<std::string>();
}

/// Copies `seed` (the fixture's graph) into `cache` under the name the server looks for, so the server
/// starts without the ~15 s build (when the seed is missing the server simply builds it the first time).
inline void SeedCache(const Binaries& bin, const fs::path& cache, const fs::path& seed, const fs::path& stderr_log) {
  std::error_code ec;
  fs::create_directories(cache, ec);
  if (!fs::exists(seed)) return;
  const std::string hash = BuiltinContentHash(bin, stderr_log);
  if (hash.empty()) return;
  const fs::path target = cache / ("builtin-" + hash + ".esg");
  if (fs::exists(target)) return;
  // Copy then rename: tests run in parallel (ctest -j) never see a half-written cache file.
  const fs::path tmp = cache / (target.filename().string() + ".tmp" + std::to_string(getpid()));
  fs::copy_file(seed, tmp, fs::copy_options::overwrite_existing, ec);
  if (!ec) fs::rename(tmp, target, ec);
}

/// An essgraph-server subprocess on a free loopback port (port 0; the port is read from its log).
/// The caller prepares `cache` (seeded or not); stdout and stderr go to `log`.
class ServerProcess {
 public:
  ServerProcess(const Binaries& bin, const fs::path& cache, const fs::path& log, std::vector<std::string> extra)
      : bin_(bin), log_(log) {
    std::vector<std::string> args{bin.server, "--listen", "127.0.0.1:0", "--cache-dir", cache.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    if (posix_spawn(&pid_, bin.server.c_str(), &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() { Stop(); }

  /// Waits (bounded) for the port in the log, then for health SERVING. False on failure.
  bool WaitReady() {
    if (pid_ <= 0) return false;
    const std::regex port_re(R"(\(port (\d+)\))");
    for (int i = 0; i < 600 && port_ == 0; ++i) {
      std::smatch m;
      const std::string text = ReadText(log_);
      if (std::regex_search(text, m, port_re)) port_ = std::stoi(m[1]);
      if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (!Alive()) return false;
    }
    if (port_ == 0) return false;
    // A start without a cached graph builds it (~15 s on 2 cores for the built-in character); bounded at 5 minutes.
    for (int i = 0; i < 600; ++i) {
      if (Client("health --deadline-s 2 >/dev/null").exit_code == 0) return true;
      if (!Alive()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return false;
  }

  bool Alive() const { return pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  const fs::path& log() const { return log_; }
  std::string LogText() const { return ReadText(log_); }

  /// `essgraph-client --server ADDRESS FLAGS ARGS` (stderr appended to the server's log's sibling), where
  /// FLAGS are what every client of this server needs (set_client_flags: TLS, say).
  Run Client(const std::string& args) const {
    return Shell(bin_.client + " --server " + address() + " " + client_flags_ + " " + args,
                 log_.string() + ".client-stderr");
  }
  void set_client_flags(std::string flags) { client_flags_ = std::move(flags); }

  /// SIGTERM and reap; the exit code (-1: killed or not running).
  int Stop() {
    if (pid_ <= 0) return -1;
    kill(pid_, SIGTERM);
    int st = 0;
    for (int i = 0; i < 200; ++i) {
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &st, 0);
    pid_ = -1;
    return -1;
  }

  /// `essgraph-client stats --json`.
  std::optional<nlohmann::json> Stats() const {
    const Run r = Client("stats --json --deadline-s 5");
    if (r.exit_code != 0) return std::nullopt;
    nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
    if (j.is_discarded()) return std::nullopt;
    return j;
  }

  /// Polls open_streams until it is 0 (bounded: the server notices cancellations asynchronously).
  std::int64_t OpenStreamsSettled() const {
    std::int64_t open = -1;
    for (int i = 0; i < 100; ++i) {
      if (auto s = Stats()) open = (*s)["open_streams"].get<std::int64_t>();
      if (open == 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return open;
  }

 private:
  Binaries bin_;
  pid_t pid_ = -1;
  int port_ = 0;
  fs::path log_;
  std::string client_flags_;
};

}  // namespace essgraph::proc
