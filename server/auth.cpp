#include "auth.h"

#include <nlohmann/json.hpp>
#include <set>

#include "essgraph/base/json_error.h"
#include "essgraph/util/file_util.h"

namespace essgraph::server {
namespace {

/// Tokens shorter than this are refused when the file is read: a bearer token is a secret, and a short
/// one can be guessed over the network.
constexpr std::size_t kMinTokenLength = 16;

/// a == b in time that depends only on the lengths, not on where they first differ.
bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

bool TokenGrant::Allows(std::string_view dataset) const {
  if (all_datasets) return true;
  for (const std::string& d : datasets)
    if (d == dataset) return true;
  return false;
}

StatusOr<std::shared_ptr<const TokenTable>> TokenTable::Load(const std::string& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string text, ReadFileText(path));
  return Parse(text, path);
}

StatusOr<std::shared_ptr<const TokenTable>> TokenTable::Parse(std::string_view text, const std::string& origin) {
  using nlohmann::json;
  std::string syntax;
  const std::optional<json> parsed = ParseJsonText(text, &syntax);
  if (!parsed) return InvalidArgumentError(origin + ": " + syntax);
  const json& j = *parsed;
  const auto expected = [&](const std::string& what) {
    return InvalidArgumentError(origin + ": " + what +
                                " (expected {\"tokens\": [{\"name\": ..., \"token\": ..., \"datasets\": [...]}]})");
  };
  if (!j.is_object() || !j.contains("tokens") || !j["tokens"].is_array()) return expected("no 'tokens' list");
  for (const auto& [key, value] : j.items())
    if (key != "tokens") return expected("unknown key '" + key + "'");
  auto table = std::make_shared<TokenTable>();
  std::set<std::string> names;
  for (std::size_t i = 0; i < j["tokens"].size(); ++i) {
    const json& t = j["tokens"][i];
    const std::string where = "tokens[" + std::to_string(i) + "]";
    if (!t.is_object()) return expected(where + " is not an object");
    for (const auto& [key, value] : t.items())
      if (key != "name" && key != "token" && key != "datasets") return expected(where + ": unknown key '" + key + "'");
    if (!t.contains("name") || !t["name"].is_string() || t["name"].get<std::string>().empty())
      return expected(where + " needs a non-empty string 'name'");
    TokenGrant g;
    g.name = t["name"].get<std::string>();
    if (!names.insert(g.name).second) return expected(where + ": name '" + g.name + "' is used twice");
    if (!t.contains("token") || !t["token"].is_string())
      return expected(where + " ('" + g.name + "') needs a string 'token'");
    const std::string token = t["token"].get<std::string>();
    if (token.size() < kMinTokenLength)
      return InvalidArgumentError(origin + ": " + where + " ('" + g.name + "'): a token needs at least " +
                                  std::to_string(kMinTokenLength) + " characters");
    for (const char c : token)
      if (c <= ' ' || c > '~')
        return InvalidArgumentError(origin + ": " + where + " ('" + g.name +
                                    "'): a token is printable ASCII without spaces (it travels in a header)");
    for (const auto& [other, grant] : table->tokens_)
      if (other == token)
        return InvalidArgumentError(origin + ": " + where + " ('" + g.name + "') repeats the token of '" + grant.name +
                                    "'");
    if (!t.contains("datasets") || !t["datasets"].is_array() || t["datasets"].empty())
      return expected(where + " ('" + g.name + "') needs a non-empty 'datasets' list (\"*\": every dataset)");
    for (const json& d : t["datasets"]) {
      if (!d.is_string() || d.get<std::string>().empty())
        return expected(where + " ('" + g.name + "'): every dataset is a non-empty string");
      if (d.get<std::string>() == "*")
        g.all_datasets = true;
      else
        g.datasets.push_back(d.get<std::string>());
    }
    table->tokens_.emplace_back(token, std::move(g));
  }
  if (table->tokens_.empty()) return expected("the 'tokens' list is empty (every call would be refused)");
  return std::shared_ptr<const TokenTable>(std::move(table));
}

StatusOr<const TokenGrant*> TokenTable::Authenticate(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const {
  const auto it = metadata.find("authorization");
  if (it == metadata.end())
    return UnauthenticatedError(
        "this server needs a bearer token ('authorization: Bearer <token>' metadata; "
        "essgraph-client --token or ESSGRAPH_TOKEN)");
  std::string_view value(it->second.data(), it->second.size());
  constexpr std::string_view kBearer = "Bearer ";
  if (value.size() <= kBearer.size() || value.substr(0, kBearer.size()) != kBearer)
    return UnauthenticatedError("the authorization metadata is not 'Bearer <token>'");
  value.remove_prefix(kBearer.size());
  const TokenGrant* found = nullptr;
  for (const auto& [token, grant] : tokens_)  // every token, so the time does not tell which one matched
    if (ConstantTimeEquals(token, value)) found = &grant;
  if (!found) return UnauthenticatedError("unknown token");
  return found;
}

StatusOr<const TokenGrant*> TokenTable::Authorize(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                                                  std::string_view dataset) const {
  ESSGRAPH_ASSIGN_OR_RETURN(const TokenGrant* g, Authenticate(metadata));
  if (!g->Allows(dataset))
    return PermissionDeniedError("token '" + g->name + "' may not use dataset '" + std::string(dataset) + "'");
  return g;
}

}  // namespace essgraph::server
