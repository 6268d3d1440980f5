// GoogleTest matchers for essgraph::Status and StatusOr<T>, so that a test names the error it expects
// (as abseil's status_matchers.h does):
//   EXPECT_THAT(ReadGraphFile(p), StatusIs(StatusCode::kDataLoss));
//   EXPECT_THAT(ParsePathJson(text), StatusIs(StatusCode::kInvalidArgument, HasSubstr("points")));
//   ASSERT_THAT(WriteGraphFile(g, p), IsOk());
// A failure prints the whole status ("DATA_LOSS: graph.esg: ...").
#pragma once

#include <gmock/gmock.h>

#include <ostream>
#include <string>

#include "essgraph/base/status.h"

namespace essgraph {

inline void PrintTo(const Status& s, std::ostream* os) { *os << s.ToString(); }
template <class T>
void PrintTo(const StatusOr<T>& s, std::ostream* os) {
  *os << (s.ok() ? std::string("OK (a value)") : s.status().ToString());
}
inline void PrintTo(StatusCode c, std::ostream* os) { *os << StatusCodeName(c); }

namespace testing_internal {
inline const Status& GetStatus(const Status& s) { return s; }
template <class T>
Status GetStatus(const StatusOr<T>& s) {
  return s.status();
}
}  // namespace testing_internal

MATCHER_P2(StatusIs, code, message_matcher,
           std::string(negation ? "isn't " : "is ") + StatusCodeName(code) + " with a matching message") {
  const Status st = testing_internal::GetStatus(arg);
  *result_listener << "which is " << st.ToString();
  return st.code() == code && ::testing::ExplainMatchResult(::testing::MatcherCast<const std::string&>(message_matcher),
                                                            st.message(), result_listener);
}

MATCHER_P(StatusIs, code, std::string(negation ? "isn't " : "is ") + StatusCodeName(code)) {
  const Status st = testing_internal::GetStatus(arg);
  *result_listener << "which is " << st.ToString();
  return st.code() == code;
}

MATCHER(IsOk, negation ? "isn't OK" : "is OK") {
  const Status st = testing_internal::GetStatus(arg);
  *result_listener << "which is " << st.ToString();
  return st.ok();
}

}  // namespace essgraph
