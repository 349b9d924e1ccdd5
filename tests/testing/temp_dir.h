// A temporary folder per test, removed with its contents when the object goes:
// named after the running test and the process, so that tests running in
// parallel (ctest -j) do not share one.
//
//   TempDir tmp;
//   WritePcd(tmp.File("cloud.pcd"), cloud);

#ifndef DISCERN_TESTS_TESTING_TEMP_DIR_H_
#define DISCERN_TESTS_TESTING_TEMP_DIR_H_

#include <unistd.h>

#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace discern::testing {

class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            absl::StrCat(
                "discern_",
                ::testing::UnitTest::GetInstance()->current_test_info()->name(),
                "_", getpid());
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_TEMP_DIR_H_
