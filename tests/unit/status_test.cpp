#include "essgraph/base/status.h"

#include <gtest/gtest.h>

#include "status_matchers.h"

namespace essgraph {
namespace {

StatusOr<int> Half(int x) {
  if (x % 2) return InvalidArgumentError("odd: " + std::to_string(x));
  return x / 2;
}

Status Chain(int x, int* out) {
  ESSGRAPH_ASSIGN_OR_RETURN(*out, Half(x));
  ESSGRAPH_RETURN_IF_ERROR(Half(*out).status());
  return Status::Ok();
}

TEST(Status, CodesMatchGrpcNumbers) {
  EXPECT_EQ(static_cast<int>(StatusCode::kInvalidArgument), 3);
  EXPECT_EQ(static_cast<int>(StatusCode::kNotFound), 5);
  EXPECT_EQ(static_cast<int>(StatusCode::kResourceExhausted), 8);
  EXPECT_EQ(static_cast<int>(StatusCode::kUnavailable), 14);
  EXPECT_EQ(static_cast<int>(StatusCode::kDataLoss), 15);
}

TEST(Status, PropagatesFirstError) {
  int out = 0;
  EXPECT_TRUE(Chain(8, &out).ok());
  EXPECT_EQ(out, 4);
  const Status s = Chain(6, &out);
  EXPECT_THAT(s, StatusIs(StatusCode::kInvalidArgument));
  EXPECT_EQ(s.message(), "odd: 3");
  EXPECT_EQ(s.WithContext("file x").ToString(), "INVALID_ARGUMENT: file x: odd: 3");
}

}  // namespace
}  // namespace essgraph
