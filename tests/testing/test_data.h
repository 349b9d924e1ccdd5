// File: tests/testing/test_data.h
//
// Access to the real sensor data in ../shared/data, found through the DISCERN_DATA_DIR environment variable.
// A test that needs it skips with a message when it is absent, so that a clone without the data still passes:
//   DISCERN_REQUIRE_DATA(path, "mosd/learn/learn0.pcd");

#ifndef DISCERN_TESTS_TESTING_TEST_DATA_H_
#define DISCERN_TESTS_TESTING_TEST_DATA_H_

#include <cstdlib>
#include <filesystem>
#include <string>

#include "gtest/gtest.h"

namespace discern::testing {

// The data root, or an empty path when DISCERN_DATA_DIR is unset or not a directory.
inline std::filesystem::path DataDir() {
  const char* dir = std::getenv("DISCERN_DATA_DIR");
  if (dir == nullptr || *dir == '\0') return {};
  std::filesystem::path p(dir);
  std::error_code ec;
  if (!std::filesystem::is_directory(p, ec)) return {};
  return p;
}

}  // namespace discern::testing

// Declares `var` as the path of `relative` inside the data root, or skips the test with a message.
#define DISCERN_REQUIRE_DATA(var, relative)                                                          \
  const std::filesystem::path var = ::discern::testing::DataDir() / (relative);                     \
  if (::discern::testing::DataDir().empty() || !std::filesystem::exists(var)) {                      \
    GTEST_SKIP() << "real data not found: set DISCERN_DATA_DIR to the shared data folder (needs "    \
                 << (relative) << ")";                                                               \
  }

#endif  // DISCERN_TESTS_TESTING_TEST_DATA_H_
