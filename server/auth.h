// Access control: bearer tokens (--auth-tokens FILE), each with the datasets it may use.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "essgraph/base/status.h"

namespace essgraph::server {

/// What one token allows: a name for logs (never the token itself) and its datasets ("*": all).
struct TokenGrant {
  std::string name;
  std::vector<std::string> datasets;
  bool all_datasets = false;
  bool Allows(std::string_view dataset) const;
};

/// The tokens of an --auth-tokens file:
///   {"tokens": [{"name": "game-backend", "token": "<at least 16 characters>", "datasets": ["builtin"]},
///               {"name": "operator", "token": "...", "datasets": ["*"]}]}
/// Calls carry `authorization: Bearer <token>` metadata (gRPC's convention, what AccessTokenCredentials
/// and Envoy send). Tokens are compared in constant time, every token every time.
class TokenTable {
 public:
  static StatusOr<std::shared_ptr<const TokenTable>> Load(const std::string& path);
  /// `origin` names the text in error messages (the file).
  static StatusOr<std::shared_ptr<const TokenTable>> Parse(std::string_view json, const std::string& origin);

  /// The grant of the call's token: UNAUTHENTICATED when the call has none or an unknown one.
  StatusOr<const TokenGrant*> Authenticate(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;
  /// Authenticate, then PERMISSION_DENIED unless the grant allows `dataset`.
  StatusOr<const TokenGrant*> Authorize(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                                        std::string_view dataset) const;
  std::size_t size() const { return tokens_.size(); }

 private:
  std::vector<std::pair<std::string, TokenGrant>> tokens_;
};

}  // namespace essgraph::server
