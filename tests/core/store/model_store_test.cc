#include "core/store/model_store.h"

#include <libpq-fe.h>
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <set>
#include <fstream>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/store/store_backends.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/sanitizers.h"
#include "tests/testing/status_matchers.h"
#include "absl/time/clock.h"
#include "core/store/postgres_model_store.h"

namespace discern::store {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::SizeIs;

TEST_P(StoreTest, AddThenGetReturnsTheSameContent) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
  const recognition::ObjectModel model =
      SyntheticModel("mug", 11, 120, /*with_points=*/true, /*views=*/2);
  ASSERT_OK_AND_ASSIGN(int64_t id, store->Add(model));
  EXPECT_GT(id, 0);
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel back, store->Get(id));
  EXPECT_EQ(back.id, id);
  std::string why;
  EXPECT_TRUE(SameContent(model, back, &why)) << why;
}

TEST_P(StoreTest, ListReportsCountsAndCreationTime) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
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

TEST_P(StoreTest, DuplicateLabelIsAlreadyExists) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
  ASSERT_OK(store->Add(SyntheticModel("box", 1, 10, false)).status());
  EXPECT_THAT(store->Add(SyntheticModel("box", 2, 10, false)),
              StatusIs(absl::StatusCode::kAlreadyExists, HasSubstr("\"box\"")));
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(1));  // the failed Add left nothing behind
}

TEST_P(StoreTest, RenameAndDelete) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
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

TEST_P(StoreTest, RejectsInvalidModelsNamingTheField) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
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

TEST(SqliteModelStore, OpenRejectsBadArguments) {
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

TEST_P(StoreTest, ModelsSurviveReopening) {
  int64_t id = 0;
  const recognition::ObjectModel model = SyntheticModel("kept", 5, 200, true);
  {
    ASSERT_OK_AND_ASSIGN(auto store, Open());
    ASSERT_OK_AND_ASSIGN(id, store->Add(model));
  }
  ASSERT_OK_AND_ASSIGN(auto store, Open({.verify_on_open = true}));
  ASSERT_OK_AND_ASSIGN(recognition::ObjectModel back, store->Get(id));
  std::string why;
  EXPECT_TRUE(SameContent(model, back, &why)) << why;
  ASSERT_OK_AND_ASSIGN(int version, store->SchemaVersion());
  EXPECT_EQ(version, kSchemaVersion);
  ASSERT_OK_AND_ASSIGN(std::string check, store->IntegrityCheck());
  EXPECT_EQ(check, "ok");
}

TEST_P(StoreTest, ReadOnlyStoreRefusesWrites) {
  {
    ASSERT_OK_AND_ASSIGN(auto store, Open());
    ASSERT_OK(store->Add(SyntheticModel("a", 1, 10, false)).status());
  }
  ASSERT_OK_AND_ASSIGN(auto store, Open({.read_only = true}));
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(1));
  EXPECT_THAT(
      store->Add(SyntheticModel("b", 2, 10, false)),
      StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("read-only")));
  EXPECT_THAT(store->Delete(1), StatusIs(absl::StatusCode::kFailedPrecondition,
                                         HasSubstr("read-only")));
}

TEST(SqliteModelStore, GarbageFileIsDataLoss) {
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

TEST_P(StoreTest, NewerSchemaIsFailedPrecondition) {
  { ASSERT_OK(Open().status()); }
  ASSERT_EQ(RawExec("UPDATE " + Table("schema_version") + " SET version = 99"),
            "");
  EXPECT_THAT(Open(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("99")));
}

TEST_P(StoreTest, DamagedDescriptorBlobIsDataLoss) {
  int64_t id = 0;
  {
    ASSERT_OK_AND_ASSIGN(auto store, Open());
    ASSERT_OK_AND_ASSIGN(id, store->Add(SyntheticModel("a", 1, 10, false)));
  }
  // Flip one descriptor byte behind the store's back (the database itself
  // stays sound).
  ASSERT_EQ(RawExec(postgres()
                        ? "UPDATE discern_views SET descriptors = "
                          "overlay(descriptors placing '\\xab'::bytea from 101 "
                          "for 1)"
                        : "UPDATE views SET descriptors = substr(descriptors, "
                          "1, 100) || x'AB' || substr(descriptors, 102)"),
            "");
  ASSERT_OK_AND_ASSIGN(auto store, Open());
  EXPECT_THAT(store->Get(id),
              StatusIs(absl::StatusCode::kDataLoss, HasSubstr("checksum")));
}

TEST_P(StoreTest, FullDatabaseIsResourceExhausted) {
  ASSERT_OK_AND_ASSIGN(auto store, Open({.max_size_bytes = 64 * 1024}));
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

TEST(SqliteModelStore, WriterBlockedPastTheBusyTimeoutIsUnavailableWhileReadsGoOn) {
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

TEST_P(StoreTest, ReadersKeepWorkingWhileAWriterAdds) {
  ASSERT_OK_AND_ASSIGN(auto writer, Open());
  ASSERT_OK_AND_ASSIGN(int64_t first,
                       writer->Add(SyntheticModel("seed", 1, 400, false)));
  ASSERT_OK_AND_ASSIGN(auto reader, Open());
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


// --- both back ends: what live reload builds on ---------------------------

TEST_P(StoreTest, RevisionCountsEveryCommittedChange) {
  ASSERT_OK_AND_ASSIGN(auto store, Open());
  ASSERT_OK_AND_ASSIGN(int64_t r0, store->Revision());
  ASSERT_OK_AND_ASSIGN(int64_t a, store->Add(SyntheticModel("a", 1, 10, false)));
  ASSERT_OK_AND_ASSIGN(int64_t r1, store->Revision());
  EXPECT_EQ(r1, r0 + 1);
  // A failed change leaves it.
  EXPECT_THAT(store->Add(SyntheticModel("a", 2, 10, false)),
              StatusIs(absl::StatusCode::kAlreadyExists, ::testing::_));
  EXPECT_THAT(store->Delete(a + 1000), StatusIs(absl::StatusCode::kNotFound, ::testing::_));
  ASSERT_OK_AND_ASSIGN(int64_t r1b, store->Revision());
  EXPECT_EQ(r1b, r1);
  ASSERT_OK(store->Rename(a, "b"));
  ASSERT_OK_AND_ASSIGN(int64_t r2, store->Revision());
  EXPECT_GT(r2, r1);
  ASSERT_OK(store->Delete(a));
  ASSERT_OK_AND_ASSIGN(int64_t r3, store->Revision());
  EXPECT_GT(r3, r2);
  // Another store object (another process alike) sees the same counter, and a
  // listing carries the revision it was read at.
  ASSERT_OK_AND_ASSIGN(auto other, Open());
  ASSERT_OK_AND_ASSIGN(int64_t b,
                       other->Add(SyntheticModel("c", 3, 10, false)));
  ASSERT_OK_AND_ASSIGN(ModelListing listing, store->ListWithRevision());
  EXPECT_EQ(listing.revision, r3 + 1);
  ASSERT_THAT(listing.models, SizeIs(1));
  EXPECT_EQ(listing.models[0].id, b);
  EXPECT_EQ(listing.models[0].label, "c");
}

TEST_P(StoreTest, WaitForChangeWakesOnAnotherWriterOrEndsOnCancel) {
  ASSERT_OK_AND_ASSIGN(auto watcher, Open());
  ASSERT_OK_AND_ASSIGN(auto writer, Open());
  ASSERT_OK_AND_ASSIGN(int64_t before, watcher->Revision());
  // The first wait sets up what it needs (PostgreSQL: LISTEN).
  (void)watcher->WaitForChange(absl::Milliseconds(10));
  std::thread add([&] {
    absl::SleepFor(absl::Milliseconds(100));
    ASSERT_OK(writer->Add(SyntheticModel("x", 1, 10, false)).status());
  });
  const absl::Time start = absl::Now();
  bool signalled = false;
  while (!signalled && absl::Now() - start < absl::Seconds(2)) {
    signalled = watcher->WaitForChange(watcher->RevisionPollInterval());
    ASSERT_OK_AND_ASSIGN(int64_t now, watcher->Revision());
    if (now != before) break;
  }
  add.join();
  const absl::Duration took = absl::Now() - start;
  ASSERT_OK_AND_ASSIGN(int64_t after, watcher->Revision());
  EXPECT_EQ(after, before + 1);
  EXPECT_LT(took, absl::Seconds(1));
  if (postgres()) EXPECT_TRUE(signalled) << "no NOTIFY within 2 s";
  // CancelWait ends a wait at once (the store watcher's shutdown).
  std::thread cancel([&] {
    absl::SleepFor(absl::Milliseconds(50));
    watcher->CancelWait();
  });
  const absl::Time wait_start = absl::Now();
  EXPECT_FALSE(watcher->WaitForChange(absl::Seconds(20)));
  cancel.join();
  EXPECT_LT(absl::Now() - wait_start, absl::Seconds(5));
}

TEST_P(StoreTest, ConcurrentRegistrationsOfOneLabelLetExactlyOneWin) {
  ASSERT_OK_AND_ASSIGN(auto a, Open());
  ASSERT_OK_AND_ASSIGN(auto b, Open());
  for (int round = 0; round < 10; ++round) {
    const std::string label = absl::StrCat("same-", round);
    std::atomic<int> go{0};
    absl::Status sa, sb;
    std::thread ta([&] {
      ++go;
      while (go.load() < 2) {
      }
      sa = a->Add(SyntheticModel(label, 1, 200, false)).status();
    });
    std::thread tb([&] {
      ++go;
      while (go.load() < 2) {
      }
      sb = b->Add(SyntheticModel(label, 2, 200, false)).status();
    });
    ta.join();
    tb.join();
    EXPECT_TRUE(sa.ok() != sb.ok()) << sa << " / " << sb;
    const absl::Status& lost = sa.ok() ? sb : sa;
    EXPECT_THAT(lost, StatusIs(absl::StatusCode::kAlreadyExists,
                               HasSubstr(label)));
  }
  ASSERT_OK_AND_ASSIGN(auto all, a->List());
  EXPECT_THAT(all, SizeIs(10));
  ASSERT_OK_AND_ASSIGN(std::string check, a->IntegrityCheck());
  EXPECT_EQ(check, "ok");
}

TEST_P(StoreTest, ForeignDatabaseIsFailedPrecondition) {
  ASSERT_EQ(RawExec(postgres() ? "CREATE TABLE discern_models(id INTEGER)"
                               : "CREATE TABLE invoices(id INTEGER)"),
            "");
  EXPECT_THAT(Open(), StatusIs(absl::StatusCode::kFailedPrecondition,
                               HasSubstr(postgres() ? "discern_models"
                                                    : "invoices")));
}

TEST(SqliteModelStore, Version1FileIsMigratedAndReadOnlyOneStillReads) {
  const auto path = (ScratchDir() / "models.db").string();
  int64_t id = 0;
  {
    ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
    ASSERT_OK_AND_ASSIGN(id, store->Add(SyntheticModel("old", 1, 10, false)));
  }
  // Make it what a version 1 build wrote: no revision table or triggers.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "DROP TRIGGER models_inserted; DROP TRIGGER "
                         "models_updated; DROP TRIGGER models_deleted; DROP "
                         "TABLE revision; UPDATE schema_version SET version = 1",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  {
    // Read-only: left as it is, still readable, with a revision to watch.
    ASSERT_OK_AND_ASSIGN(auto store,
                         ModelStore::Open(path, {.read_only = true}));
    ASSERT_OK_AND_ASSIGN(int version, store->SchemaVersion());
    EXPECT_EQ(version, 1);
    EXPECT_OK(store->Get(id).status());
    EXPECT_OK(store->Revision().status());
  }
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
  ASSERT_OK_AND_ASSIGN(int version, store->SchemaVersion());
  EXPECT_EQ(version, 2);
  ASSERT_OK_AND_ASSIGN(int64_t r0, store->Revision());
  ASSERT_OK(store->Delete(id));
  ASSERT_OK_AND_ASSIGN(int64_t r1, store->Revision());
  EXPECT_EQ(r1, r0 + 1);
}

TEST(PostgresModelStore, PasswordsAreMaskedInDescriptions) {
  EXPECT_EQ(PostgresModelStore::MaskPassword(
                "postgresql://discern:s3cret@db.example:5432/models"),
            "postgresql://discern:***@db.example:5432/models");
  EXPECT_EQ(PostgresModelStore::MaskPassword(
                "postgresql:///models?host=/run/pg&password=s3cret&port=1"),
            "postgresql:///models?host=/run/pg&password=***&port=1");
  EXPECT_EQ(PostgresModelStore::MaskPassword("postgresql://u@h/db"),
            "postgresql://u@h/db");
}

TEST(PostgresModelStore, UnreachableServerIsUnavailableAtOnce) {
  const auto dir = ScratchDir();
  const absl::Time start = absl::Now();
  EXPECT_THAT(ModelStore::Open("postgresql:///nothing?host=" + dir.string() +
                               "&port=1"),
              StatusIs(absl::StatusCode::kUnavailable,
                       HasSubstr("cannot connect to PostgreSQL")));
  EXPECT_LT(absl::Now() - start, absl::Seconds(5));
}

TEST(PostgresModelStore, WriterBlockedPastTheLockTimeoutIsUnavailableWhileReadsGoOn) {
  std::string why;
  discern::testing::PostgresServer* pg = SharedPostgres(&why);
  if (pg == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
  ASSERT_OK(pg->CreateDatabase("lock_test"));
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(pg->Uri("lock_test"),
                                                    {.busy_timeout_ms = 200}));
  ASSERT_OK_AND_ASSIGN(int64_t id,
                       store->Add(SyntheticModel("a", 1, 10, false)));
  // Another connection holds a lock that writers need and readers do not.
  PGconn* other = PQconnectdb(pg->Uri("lock_test").c_str());
  ASSERT_EQ(PQstatus(other), CONNECTION_OK);
  PQclear(PQexec(other, "BEGIN; LOCK TABLE discern_models IN EXCLUSIVE MODE"));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THAT(store->Add(SyntheticModel("b", 2, 10, false)),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("lock")));
  const double waited_ms = std::chrono::duration<double, std::milli>(
                               std::chrono::steady_clock::now() - start)
                               .count();
  EXPECT_GE(waited_ms, 150.0);
  EXPECT_OK(store->Get(id).status());
  PQclear(PQexec(other, "ROLLBACK"));
  PQfinish(other);
  EXPECT_OK(store->Add(SyntheticModel("b", 2, 10, false)).status());
}

TEST(PostgresModelStore, ServerRestartIsUnavailableThenReconnects) {
  std::string why;
  std::unique_ptr<discern::testing::PostgresServer> pg =
      discern::testing::PostgresServer::Start(&why);
  if (pg == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
  ASSERT_OK(pg->CreateDatabase("restart"));
  ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(pg->Uri("restart")));
  ASSERT_OK_AND_ASSIGN(int64_t id,
                       store->Add(SyntheticModel("a", 1, 10, false)));
  ASSERT_OK(pg->Stop());
  // Down: every call fails fast with UNAVAILABLE (back-off between attempts).
  const absl::Time start = absl::Now();
  EXPECT_THAT(store->Add(SyntheticModel("b", 2, 10, false)),
              StatusIs(absl::StatusCode::kUnavailable, ::testing::_));
  EXPECT_THAT(store->Get(id), StatusIs(absl::StatusCode::kUnavailable, ::testing::_));
  EXPECT_THAT(store->Revision(), StatusIs(absl::StatusCode::kUnavailable, ::testing::_));
  EXPECT_LT(absl::Now() - start, absl::Seconds(5));
  ASSERT_OK(pg->Restart());
  // Back: within the back-off's 5 s ceiling the calls work again, on fresh
  // connections.
  absl::Status added;
  for (int i = 0; i < 100; ++i) {
    added = store->Add(SyntheticModel("b", 2, 10, false)).status();
    if (added.ok()) break;
    absl::SleepFor(absl::Milliseconds(100));
  }
  EXPECT_OK(added);
  ASSERT_OK_AND_ASSIGN(auto all, store->List());
  EXPECT_THAT(all, SizeIs(2));
}

// TLS is libpq's: sslmode (and sslrootcert, ...) in the URI. verify-full with
// the server's certificate connects over TLS; with an unrelated CA it is
// refused, UNAVAILABLE naming the certificate.
TEST(PostgresModelStore, TlsIsWhatTheUriAsks) {
  std::string why;
  std::unique_ptr<discern::testing::PostgresServer> pg =
      discern::testing::PostgresServer::Start(&why, {.tls = true});
  if (pg == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
  ASSERT_OK(pg->CreateDatabase("tls"));
  ASSERT_OK_AND_ASSIGN(
      auto store, ModelStore::Open(pg->TcpUri("tls") +
                                   "?sslmode=verify-full&sslrootcert=" +
                                   pg->server_cert()));
  ASSERT_OK(store->Add(SyntheticModel("a", 1, 10, false)).status());
  ASSERT_OK_AND_ASSIGN(
      std::string encrypted,
      pg->Sql("postgres",
              "SELECT count(*) FROM pg_stat_ssl s JOIN pg_stat_activity a "
              "USING (pid) WHERE s.ssl AND a.datname = 'tls'"));
  EXPECT_GE(std::stoi(encrypted), 1) << "no TLS connection to the database";
  EXPECT_THAT(ModelStore::Open(pg->TcpUri("tls") +
                               "?sslmode=verify-full&sslrootcert=" +
                               pg->other_cert()),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("certificate")));
}

DISCERN_STORE_BACKENDS(StoreTest);

}  // namespace
}  // namespace discern::store
