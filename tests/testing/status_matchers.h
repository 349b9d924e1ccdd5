// File: tests/testing/status_matchers.h
//
// gMock matchers for absl::Status and absl::StatusOr, for the Abseil of Debian 12 which has none:
//   EXPECT_THAT(Validate(k), IsOk());
//   EXPECT_THAT(ReadPcd(path), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("FIELDS")));
//   ASSERT_OK_AND_ASSIGN(PointCloud cloud, ReadPcd(path));

#ifndef DISCERN_TESTS_TESTING_STATUS_MATCHERS_H_
#define DISCERN_TESTS_TESTING_STATUS_MATCHERS_H_

#include <ostream>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace discern::testing {

inline const absl::Status& GetStatus(const absl::Status& s) { return s; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& s) {
  return s.status();
}

MATCHER(IsOk, "is OK") {
  const absl::Status& s = ::discern::testing::GetStatus(arg);
  if (!s.ok()) *result_listener << "status is " << s;
  return s.ok();
}

MATCHER_P2(StatusIs, code, message_matcher, "") {
  const absl::Status& s = ::discern::testing::GetStatus(arg);
  *result_listener << "status is " << s;
  return s.code() == code &&
         ::testing::Matches(::testing::Matcher<std::string>(message_matcher))(std::string(s.message()));
}

}  // namespace discern::testing

#define DISCERN_TESTING_CONCAT_INNER_(x, y) x##y
#define DISCERN_TESTING_CONCAT_(x, y) DISCERN_TESTING_CONCAT_INNER_(x, y)

// Asserts that `rexpr` (an absl::StatusOr) is OK and moves its value into `lhs`.
#define ASSERT_OK_AND_ASSIGN(lhs, rexpr) \
  ASSERT_OK_AND_ASSIGN_IMPL_(DISCERN_TESTING_CONCAT_(statusor_, __LINE__), lhs, rexpr)
#define ASSERT_OK_AND_ASSIGN_IMPL_(statusor, lhs, rexpr)        \
  auto statusor = (rexpr);                                      \
  ASSERT_TRUE(statusor.ok()) << "status: " << statusor.status(); \
  lhs = std::move(statusor).value()

#define ASSERT_OK(expr) ASSERT_THAT((expr), ::discern::testing::IsOk())
#define EXPECT_OK(expr) EXPECT_THAT((expr), ::discern::testing::IsOk())

#endif  // DISCERN_TESTS_TESTING_STATUS_MATCHERS_H_
