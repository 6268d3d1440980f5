#include "drive_script.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <nlohmann/json.hpp>

#include "client_common.h"
#include "constraint_json.h"
#include "essgraph/base/json_error.h"

namespace essgraph::client {
namespace {

using nlohmann::json;
namespace v1 = essgraph::v1;

constexpr const char* kKinds[] = {"path", "behaviour", "poses", "stop"};

grpc::Status ParseCommand(const json& c, const std::string& where, const std::string& base_dir, double previous_at,
                          ScriptCommand* out) {
  if (!c.is_object()) return InvalidArgument(where + " must be an object");
  for (const auto& [key, value] : c.items()) {
    const bool known = key == "at_s" || std::find(std::begin(kKinds), std::end(kKinds), key) != std::end(kKinds);
    if (!known) return InvalidArgument(where + ": unknown key '" + key + "'");
  }
  if (!c.contains("at_s") || !c["at_s"].is_number() || !std::isfinite(c["at_s"].get<double>()) ||
      c["at_s"].get<double>() < 0)
    return InvalidArgument(where + ".at_s must be a number of seconds >= 0");
  out->at_s = c["at_s"].get<double>();
  if (out->at_s < previous_at) return InvalidArgument(where + ".at_s is before the previous command's");
  int kinds = 0;
  for (const char* k : kKinds) kinds += c.contains(k) ? 1 : 0;
  if (kinds != 1) return InvalidArgument(where + " needs exactly one of 'path', 'behaviour', 'poses', 'stop'");
  if (c.contains("path")) {
    json path = c["path"];
    if (!path.is_object()) return InvalidArgument(where + ".path must be an object");
    if (path.contains("relative")) {
      if (!path["relative"].is_boolean()) return InvalidArgument(where + ".path.relative must be true or false");
      out->relative = path["relative"].get<bool>();
      path.erase("relative");
    }
    if (grpc::Status st = ParsePathText(path.dump(), out->request.mutable_path()); !st.ok())
      return InvalidArgument(where + ": " + st.error_message());
  } else if (c.contains("behaviour")) {
    if (!c["behaviour"].is_string() || c["behaviour"].get<std::string>().empty())
      return InvalidArgument(where + ".behaviour must be a non-empty label");
    out->request.set_behaviour(c["behaviour"].get<std::string>());
  } else if (c.contains("poses")) {
    if (!c["poses"].is_object()) return InvalidArgument(where + ".poses must be an object");
    if (grpc::Status st = ParsePosesText(c["poses"].dump(), base_dir, out->request.mutable_poses()); !st.ok())
      return InvalidArgument(where + ": " + st.error_message());
  } else {
    if (c["stop"] != json(true)) return InvalidArgument(where + ".stop must be true");
    out->request.mutable_stop();
  }
  return grpc::Status::OK;
}

}  // namespace

grpc::Status ParseDriveScript(const std::string& text, const std::string& base_dir, std::vector<ScriptCommand>* out) {
  out->clear();
  std::string syntax;
  const std::optional<json> parsed = ParseJsonText(text, &syntax);
  if (!parsed) return InvalidArgument("script: " + syntax);
  const json& j = *parsed;
  if (!j.is_object() || !j.contains("commands") || !j["commands"].is_array())
    return InvalidArgument("script: expected {\"commands\": [...]}");
  for (const auto& [key, value] : j.items())
    if (key != "commands") return InvalidArgument("script: unknown key '" + key + "'");
  const json& cmds = j["commands"];
  if (cmds.size() > kMaxScriptCommands)
    return InvalidArgument("script: " + std::to_string(cmds.size()) + " commands, more than " +
                           std::to_string(kMaxScriptCommands));
  double previous_at = 0;
  for (std::size_t i = 0; i < cmds.size(); ++i) {
    ScriptCommand c;
    if (grpc::Status st = ParseCommand(cmds[i], "commands[" + std::to_string(i) + "]", base_dir, previous_at, &c);
        !st.ok()) {
      out->clear();
      return st;
    }
    c.request.set_command_id(static_cast<std::uint32_t>(i));
    previous_at = c.at_s;
    out->push_back(std::move(c));
  }
  return grpc::Status::OK;
}

grpc::Status LoadDriveScript(const std::string& file, std::vector<ScriptCommand>* out) {
  std::string text;
  if (grpc::Status st = ReadFileBytes(file, &text); !st.ok()) return st;
  std::string base = std::filesystem::path(file).parent_path().string();
  if (base.empty()) base = ".";
  grpc::Status st = ParseDriveScript(text, base, out);
  return st.ok() ? st : grpc::Status(st.error_code(), file + ": " + st.error_message());
}

}  // namespace essgraph::client
