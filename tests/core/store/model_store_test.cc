#include "core/store/model_store.h"

#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/status_matchers.h"

namespace discern::store {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::SizeIs;

TEST(ModelStore, AddThenGetReturnsTheSameContent) {
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(":memory:"));
  const recognition::ObjectModel model =
      SyntheticModel("mug", 11, 120, /*with_points=*/true, /*views=*/2);
  ASSERT_OK_AND_ASSIGN(int64_t id, store->Add(model));
  EXPECT_GT(id, 0);
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel back, store->Get(id));
  EXPECT_EQ(back.id, id);
  std::string why;
  EXPECT_TRUE(SameContent(model, back, &why)) << why;
}

TEST(ModelStore, ListReportsCountsAndCreationTime) {
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(":memory:"));
  const int64_t before_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count();
  ASSERT_OK_AND_ASSIGN(int64_t a,
                       store->Add(SyntheticModel("a", 1, 30, false, 2)));
  ASSERT_OK_AND_ASSIGN(int64_t b,
                       store->Add(SyntheticModel("b", 2, 17, false, 1)));
  ASSERT_OK_AND_ASSIGN(std::vector<ModelSummary> all, store->List());
  ASSERT_THAT(all, SizeIs(2));
  EXPECT_EQ(all[0].id, a);
  EXPECT_EQ(all[0].label, "a");
  EXPECT_EQ(all[0].view_count, 2);
  EXPECT_EQ(all[0].keypoint_count, 60);
  EXPECT_EQ(all[1].id, b);
  EXPECT_EQ(all[1].keypoint_count, 17);
  EXPECT_GE(all[0].created_unix_ms, before_ms);
  EXPECT_LE(all[1].created_unix_ms, before_ms + 60000);
}

TEST(ModelStore, DuplicateLabelIsAlreadyExists) {
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(":memory:"));
  ASSERT_OK(store->Add(SyntheticModel("box", 1, 10, false)).status());
  EXPECT_THAT(store->Add(SyntheticModel("box", 2, 10, false)),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("\"box\"")));
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(1));  // the failed Add left nothing behind
}

TEST(ModelStore, RenameAndDelete) {
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(":memory:"));
  ASSERT_OK_AND_ASSIGN(int64_t a,
                       store->Add(SyntheticModel("a", 1, 10, false)));
  ASSERT_OK_AND_ASSIGN(int64_t b,
                       store->Add(SyntheticModel("b", 2, 10, false)));
  ASSERT_OK(store->Rename(a, "cup"));
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel got, store->Get(a));
  EXPECT_EQ(got.label, "cup");
  EXPECT_THAT(store->Rename(b, "cup"),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("cup")));
  EXPECT_THAT(store->Rename(999, "x"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("999")));
  EXPECT_THAT(store->Rename(a, ""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("label")));
  ASSERT_OK(store->Delete(a));
  EXPECT_THAT(store->Get(a),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no model")));
  EXPECT_THAT(store->Delete(a),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no model")));
  // Ids are never reused, so a deleted model's id cannot come back as another
  // object.
  ASSERT_OK_AND_ASSIGN(int64_t c,
                       store->Add(SyntheticModel("a", 3, 10, false)));
  EXPECT_GT(c, b);
}

TEST(ModelStore, RejectsInvalidModelsNamingTheField) {
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(":memory:"));
  recognition::ObjectModel m = SyntheticModel("m", 1, 10, false);
  m.views[0].descriptors = cv::Mat(10, 64, CV_32F, cv::Scalar(0));
  EXPECT_THAT(store->Add(m), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("descriptors")));
  m = SyntheticModel("bad\nlabel", 1, 10, false);
  EXPECT_THAT(store->Add(m), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("control")));
  m = SyntheticModel("m", 1, 10, false);
  m.views.clear();
  EXPECT_THAT(store->Add(m),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("views")));
}

TEST(ModelStore, OpenRejectsBadArguments) {
  EXPECT_THAT(ModelStore::Open(""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("path")));
  EXPECT_THAT(ModelStore::Open(":memory:", {.busy_timeout_ms = -1}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("busy_timeout_ms")));
  EXPECT_THAT(
      ModelStore::Open("/nonexistent-discern-dir/models.db"),
      StatusIs(absl::StatusCode::kNotFound, HasSubstr("does not exist")));
  const auto dir = ScratchDir();
  EXPECT_THAT(
      ModelStore::Open((dir / "missing.db").string(), {.read_only = true}),
      StatusIs(absl::StatusCode::kNotFound, HasSubstr("read_only")));
}

TEST(ModelStore, ModelsSurviveReopening) {
  const auto path = (ScratchDir() / "models.db").string();
  int64_t id = 0;
  const recognition::ObjectModel model = SyntheticModel("kept", 5, 200, true);
  {
    ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
    ASSERT_OK_AND_ASSIGN(id, store->Add(model));
  }
  ASSERT_OK_AND_ASSIGN(auto store,
                       ModelStore::Open(path, {.verify_on_open = true}));
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel back, store->Get(id));
  std::string why;
  EXPECT_TRUE(SameContent(model, back, &why)) << why;
  ASSERT_OK_AND_ASSIGN(int version, store->SchemaVersion());
  EXPECT_EQ(version, kSchemaVersion);
  ASSERT_OK_AND_ASSIGN(std::string check, store->IntegrityCheck());
  EXPECT_EQ(check, "ok");
}

TEST(ModelStore, ReadOnlyStoreRefusesWrites) {
  const auto path = (ScratchDir() / "models.db").string();
  {
    ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
    ASSERT_OK(store->Add(SyntheticModel("a", 1, 10, false)).status());
  }
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path, {.read_only = true}));
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(1));
  EXPECT_THAT(
      store->Add(SyntheticModel("b", 2, 10, false)),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("read-only")));
}

TEST(ModelStore, GarbageFileIsDataLoss) {
  const auto path = ScratchDir() / "garbage.db";
  {
    std::ofstream out(path, std::ios::binary);
    for (int i = 0; i < 8192; ++i)
      out.put(static_cast<char>((i * 131 + 7) & 0xff));
  }
  EXPECT_THAT(ModelStore::Open(path.string()),
              StatusIs(absl::StatusCode::kDataLoss,
                       HasSubstr("file is not a database")));
}

TEST(ModelStore, ForeignDatabaseIsFailedPrecondition) {
  const auto path = (ScratchDir() / "other.db").string();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE invoices(id INTEGER)", nullptr,
                         nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  EXPECT_THAT(
      ModelStore::Open(path),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("invoices")));
}

TEST(ModelStore, NewerSchemaIsFailedPrecondition) {
  const auto path = (ScratchDir() / "models.db").string();
  { ASSERT_OK(ModelStore::Open(path).status()); }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE schema_version SET version = 99", nullptr,
                         nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  EXPECT_THAT(ModelStore::Open(path),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("99")));
}

TEST(ModelStore, DamagedDescriptorBlobIsDataLoss) {
  const auto path = (ScratchDir() / "models.db").string();
  int64_t id = 0;
  {
    ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
    ASSERT_OK_AND_ASSIGN(id, store->Add(SyntheticModel("a", 1, 10, false)));
  }
  // Flip one descriptor byte behind the store's back (the SQLite file itself
  // stays sound).
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "UPDATE views SET descriptors = substr(descriptors, "
                         "1, 100) || x'AB' || "
                         "substr(descriptors, 102)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
  EXPECT_THAT(store->Get(id),
              StatusIs(absl::StatusCode::kDataLoss, HasSubstr("checksum")));
}

TEST(ModelStore, FullDatabaseIsResourceExhausted) {
  const auto path = (ScratchDir() / "models.db").string();
  ASSERT_OK_AND_ASSIGN(auto store,
                       ModelStore::Open(path, {.max_size_bytes = 64 * 1024}));
  // Each model is about 130 KB of descriptors: the first already exceeds the 64
  // KB limit.
  EXPECT_THAT(
      store->Add(SyntheticModel("big", 1, 250, false)),
      StatusIs(absl::StatusCode::kResourceExhausted, HasSubstr("full")));
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(0));
  ASSERT_OK_AND_ASSIGN(std::string check, store->IntegrityCheck());
  EXPECT_EQ(check, "ok");
}

TEST(ModelStore, WriterBlockedPastTheBusyTimeoutIsUnavailableWhileReadsGoOn) {
  const auto path = (ScratchDir() / "models.db").string();
  ASSERT_OK_AND_ASSIGN(auto store,
                       ModelStore::Open(path, {.busy_timeout_ms = 200}));
  ASSERT_OK_AND_ASSIGN(int64_t id,
                       store->Add(SyntheticModel("a", 1, 10, false)));
  // Another connection holds the write lock.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr),
            SQLITE_OK);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THAT(store->Add(SyntheticModel("b", 2, 10, false)),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("locked")));
  const double waited_ms = std::chrono::duration<double, std::milli>(
                               std::chrono::steady_clock::now() - start)
                               .count();
  EXPECT_GE(waited_ms, 150.0);  // it waited for the timeout, not failed at once
  EXPECT_OK(store->Get(id).status());  // reads are not blocked by the writer
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  EXPECT_OK(store->Add(SyntheticModel("b", 2, 10, false)).status());
}

TEST(ModelStore, ReadersKeepWorkingWhileAWriterAdds) {
  const auto path = (ScratchDir() / "models.db").string();
  ASSERT_OK_AND_ASSIGN(auto writer, ModelStore::Open(path));
  ASSERT_OK_AND_ASSIGN(int64_t first,
                       writer->Add(SyntheticModel("seed", 1, 400, false)));
  ASSERT_OK_AND_ASSIGN(auto reader, ModelStore::Open(path));
  std::atomic<bool> done{false};
  std::atomic<int> failures{0}, reads{0};
  std::thread read_thread([&] {
    size_t last = 0;
    while (!done.load()) {
      absl::StatusOr<std::vector<ModelSummary>> all = reader->List();
      absl::StatusOr<recognition::ObjectModel> m = reader->Get(first);
      if (!all.ok() || !m.ok() || all->size() < last) ++failures;
      if (all.ok()) last = all->size();
      // The same object's own reader connection works during its own writes,
      // too.
      if (!writer->Get(first).ok()) ++failures;
      ++reads;
    }
  });
  for (int i = 0; i < 40; ++i) {
    ASSERT_OK(
        writer->Add(SyntheticModel("m" + std::to_string(i), 100 + i, 400, true))
            .status());
  }
  done = true;
  read_thread.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_GT(reads.load(), 0);
  ASSERT_OK_AND_ASSIGN(auto all, reader->List());
  EXPECT_THAT(all, SizeIs(41));
}

}  // namespace
}  // namespace discern::store
