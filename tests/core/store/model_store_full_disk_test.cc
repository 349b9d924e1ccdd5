// The model store on a full disk: a registration that does not fit
// fails with kResourceExhausted naming the cause, and every model registered
// before it still reads back byte-identical, from the same store object and
// from a freshly opened one; once space is freed, registrations work again.
//
// Both back ends, two ways to fill the store: the store's size limit
// (max_size_bytes: SQLite's page limit; PostgreSQL's bytes of stored views)
// and a real full file system, a 1 MiB tmpfs mounted in a private mount
// namespace (SQLite: of a forked child that holds the store file there, with a
// ballast file deleted afterwards; PostgreSQL: of the server, whose tablespace
// for the store's tables lies there, with a ballast table dropped
// afterwards). Skipped where the process may not mount, i.e. without
// CAP_SYS_ADMIN.

#include <sched.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/store/model_store.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/store/store_backends.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/status_matchers.h"

namespace discern::store {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

// ~130 KB of descriptors per model with 250 keypoints.
recognition::ObjectModel Filler(int i) {
  return SyntheticModel("model" + std::to_string(i), 100 + i, 250,
                        /*with_points=*/i % 2 == 0);
}

// Adds models until one fails; returns the ids acknowledged before it and the
// failure.
struct FillResult {
  std::vector<int64_t> ids;
  absl::Status failure;
};
FillResult FillUp(ModelStore& store, int limit) {
  FillResult out;
  for (int i = 0; i < limit; ++i) {
    absl::StatusOr<int64_t> id = store.Add(Filler(i));
    if (!id.ok()) {
      out.failure = id.status();
      return out;
    }
    out.ids.push_back(*id);
  }
  return out;
}

// Every acknowledged model reads back byte-identical; "" or the first problem.
std::string CheckIntact(const ModelStore& store,
                        const std::vector<int64_t>& ids) {
  absl::StatusOr<std::vector<ModelSummary>> list = store.List();
  if (!list.ok()) return absl::StrCat("List: ", list.status().ToString());
  if (list->size() != ids.size())
    return absl::StrCat("List has ", list->size(), " models, want ",
                        ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    absl::StatusOr<recognition::ObjectModel> m = store.Get(ids[i]);
    if (!m.ok())
      return absl::StrCat("Get(", ids[i], "): ", m.status().ToString());
    std::string why;
    if (!SameContent(Filler(static_cast<int>(i)), *m, &why))
      return absl::StrCat("model ", ids[i], " differs: ", why);
  }
  absl::StatusOr<std::string> check = store.IntegrityCheck();
  if (!check.ok()) return check.status().ToString();
  if (*check != "ok") return "integrity_check: " + *check;
  return "";
}

using ModelStoreFull = StoreTest;

TEST_P(ModelStoreFull, PageLimitReachedKeepsTheExistingModels) {
  const std::string path = Location();
  // Room for a few models, not for twenty.
  ASSERT_OK_AND_ASSIGN(auto store,
                       ModelStore::Open(path, {.max_size_bytes = 1 << 20}));
  const FillResult fill = FillUp(*store, 20);
  ASSERT_GE(fill.ids.size(), 3u);
  ASSERT_LT(fill.ids.size(), 20u);
  EXPECT_THAT(fill.failure, StatusIs(absl::StatusCode::kResourceExhausted,
                                     HasSubstr("full")));
  EXPECT_EQ(CheckIntact(*store, fill.ids), "");
  // Another store object on the file sees the same models.
  {
    ASSERT_OK_AND_ASSIGN(auto other, ModelStore::Open(path));
    EXPECT_EQ(CheckIntact(*other, fill.ids), "");
  }
  // Deleting one frees its pages for the next registration.
  ASSERT_OK(store->Delete(fill.ids.back()));
  ASSERT_OK_AND_ASSIGN(
      int64_t again, store->Add(Filler(static_cast<int>(fill.ids.size()) - 1)));
  EXPECT_GT(again, fill.ids.back());
}

// The child's findings, one "key value..." per line.
std::map<std::string, std::string> ParseReport(const std::string& text) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t sp = line.find(' ');
    out[line.substr(0, sp)] =
        sp == std::string::npos ? "" : line.substr(sp + 1);
  }
  return out;
}

constexpr int kCannotMount = 77;

// Runs in a forked child: a private mount namespace with a 1 MiB tmpfs on
// `dir`, then the store is filled until the file system is full. Writes the
// findings to `fd`.
[[noreturn]] void FullDiskChild(const std::string& dir, int fd) {
  if (unshare(CLONE_NEWNS) != 0 ||
      mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
      mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=1m") != 0) {
    _exit(kCannotMount);
  }
  std::string report;
  auto put = [&](const std::string& key, const std::string& value) {
    report += key + " " + value + "\n";
  };
  {
    // 256 KiB of someone else's data on the same file system.
    std::ofstream(dir + "/ballast") << std::string(256 * 1024, 'x');
    absl::StatusOr<std::unique_ptr<ModelStore>> store =
        ModelStore::Open(dir + "/models.db");
    if (!store.ok()) {
      put("open", store.status().ToString());
    } else {
      const FillResult fill = FillUp(**store, 40);
      put("acknowledged", std::to_string(fill.ids.size()));
      put("code", std::to_string(static_cast<int>(fill.failure.code())));
      put("message", std::string(fill.failure.message()));
      put("intact", CheckIntact(**store, fill.ids));
      absl::StatusOr<std::unique_ptr<ModelStore>> reopened =
          ModelStore::Open(dir + "/models.db");
      put("reopened", reopened.ok() ? CheckIntact(**reopened, fill.ids)
                                    : reopened.status().ToString());
      // Deleting a model does not help on a full disk (its pages are only
      // freed inside the file), but deleting something else does: the ballast
      // file written before the store filled the disk.
      std::error_code ec;
      std::filesystem::remove(dir + "/ballast", ec);
      absl::StatusOr<int64_t> again =
          (*store)->Add(Filler(static_cast<int>(fill.ids.size())));
      put("after_freeing", again.ok() ? "ok" : again.status().ToString());
      if (again.ok()) {
        std::vector<int64_t> ids = fill.ids;
        ids.push_back(*again);
        put("intact_after", CheckIntact(**store, ids));
      }
    }
  }
  const char* p = report.data();
  size_t left = report.size();
  while (left > 0) {
    const ssize_t n = write(fd, p, left);
    if (n <= 0) break;
    p += n;
    left -= static_cast<size_t>(n);
  }
  close(fd);
  umount(dir.c_str());
  _exit(0);
}

TEST(SqliteModelStoreFull, FullFileSystemKeepsTheExistingModels) {
  const std::string dir = ScratchDir().string();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0) << std::strerror(errno);
  if (pid == 0) {
    close(fds[0]);
    FullDiskChild(dir, fds[1]);
  }
  close(fds[1]);
  std::string text;
  char buf[4096];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof(buf))) > 0) text.append(buf, n);
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "child died, status " << status;
  if (WEXITSTATUS(status) == kCannotMount) {
    GTEST_SKIP() << "cannot mount a tmpfs here (needs CAP_SYS_ADMIN)";
  }
  ASSERT_EQ(WEXITSTATUS(status), 0);
  const std::map<std::string, std::string> r = ParseReport(text);
  ASSERT_EQ(r.count("open"), 0u) << r.at("open");
  // 1 MiB holds a few ~130 KB models, not forty.
  const int acknowledged = std::stoi(r.at("acknowledged"));
  printf("full tmpfs (1 MiB): %d models acknowledged, then: %s\n", acknowledged,
         r.at("message").c_str());
  EXPECT_GE(acknowledged, 2);
  EXPECT_LT(acknowledged, 40);
  EXPECT_EQ(std::stoi(r.at("code")),
            static_cast<int>(absl::StatusCode::kResourceExhausted))
      << r.at("message");
  EXPECT_THAT(r.at("message"), HasSubstr("full"));
  EXPECT_EQ(r.at("intact"), "");
  EXPECT_EQ(r.at("reopened"), "");
  EXPECT_EQ(r.at("after_freeing"), "ok");
  EXPECT_EQ(r.at("intact_after"), "");
}

TEST(PostgresModelStoreFull, FullFileSystemKeepsTheExistingModels) {
  std::string why;
  std::unique_ptr<discern::testing::PostgresServer> pg =
      discern::testing::PostgresServer::Start(&why, {.tmpfs_size = "1m"});
  if (pg == nullptr) {
    if (why.find("cannot mount") != std::string::npos)
      GTEST_SKIP() << "cannot mount a tmpfs here (needs CAP_SYS_ADMIN)";
    DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
  }
  ASSERT_OK(pg->CreateDatabase("full"));
  ASSERT_OK(pg->Sql("postgres", "CREATE TABLESPACE small LOCATION '" +
                                    pg->tmpfs_dir() + "'")
                .status());
  // 256 KiB of someone else's data in the same tablespace (random bytes, so
  // not compressed).
  ASSERT_OK(pg->Sql("full",
                    "CREATE TABLE ballast(b bytea) TABLESPACE small; "
                    "ALTER TABLE ballast ALTER b SET STORAGE EXTERNAL; "
                    "INSERT INTO ballast SELECT decode(string_agg(lpad(to_hex("
                    "(random() * 255)::int), 2, '0'), ''), 'hex') FROM "
                    "generate_series(1, 262144)")
                .status());
  // The store's tables go to the 1 MiB tablespace (the catalogs and the WAL
  // stay on the data directory's file system).
  const std::string uri =
      pg->Uri("full") + "&options=-c%20default_tablespace%3Dsmall";
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(uri));
  const FillResult fill = FillUp(*store, 40);
  printf("full tablespace (1 MiB): %zu models acknowledged, then: %s\n",
         fill.ids.size(), std::string(fill.failure.message()).c_str());
  EXPECT_GE(fill.ids.size(), 2u);
  EXPECT_LT(fill.ids.size(), 40u);
  EXPECT_THAT(fill.failure, StatusIs(absl::StatusCode::kResourceExhausted,
                                     HasSubstr("full")));
  EXPECT_EQ(CheckIntact(*store, fill.ids), "");
  {
    ASSERT_OK_AND_ASSIGN(auto reopened, ModelStore::Open(uri));
    EXPECT_EQ(CheckIntact(*reopened, fill.ids), "");
  }
  // Deleting a model does not help at once (its space is reused only after a
  // VACUUM, which itself needs a little room), but deleting something else
  // does: the ballast table written before the store filled the tablespace.
  ASSERT_OK(pg->Sql("full", "DROP TABLE ballast").status());
  std::vector<int64_t> ids = fill.ids;
  ASSERT_OK_AND_ASSIGN(int64_t again,
                       store->Add(Filler(static_cast<int>(ids.size()))));
  ids.push_back(again);
  EXPECT_EQ(CheckIntact(*store, ids), "");
}

DISCERN_STORE_BACKENDS(ModelStoreFull);

}  // namespace
}  // namespace discern::store
