// File: tests/core/store/store_backends.h
//
// The model store tests run against both back ends (one parameterised suite):
// SQLite on a file in the test's scratch directory, and PostgreSQL on a fresh
// database of a real server started once per test binary
// (tests/testing/postgres_server.h). StoreTest::Location() is where the
// test's store lives, so that a test can open several store objects on it.

#ifndef DISCERN_TESTS_CORE_STORE_STORE_BACKENDS_H_
#define DISCERN_TESTS_CORE_STORE_STORE_BACKENDS_H_

#include <sqlite3.h>
#include <unistd.h>

#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/store/model_store.h"
#include "gtest/gtest.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/postgres_server.h"

namespace discern::store {

enum class Backend { kSqlite, kPostgres };

inline std::string BackendName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "Sqlite" : "Postgres";
}

// The test binary's PostgreSQL server, started on first use (nullptr, with
// `why`, where it cannot start); stopped when the binary exits.
inline discern::testing::PostgresServer* SharedPostgres(std::string* why) {
  static std::string start_error;
  static std::unique_ptr<discern::testing::PostgresServer> server =
      discern::testing::PostgresServer::Start(&start_error);
  *why = start_error;
  return server.get();
}

class StoreTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (GetParam() == Backend::kSqlite) {
      location_ = (ScratchDir() / "models.db").string();
      return;
    }
    std::string why;
    pg_ = SharedPostgres(&why);
    if (pg_ == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
    static int counter = 0;
    db_ = absl::StrCat("store_test_", getpid(), "_", ++counter);
    absl::Status created = pg_->CreateDatabase(db_);
    ASSERT_TRUE(created.ok()) << created;
    location_ = pg_->Uri(db_);
  }

  bool postgres() const { return GetParam() == Backend::kPostgres; }
  const std::string& Location() const { return location_; }
  absl::StatusOr<std::unique_ptr<ModelStore>> Open(
      const ModelStoreOptions& options = {}) const {
    return ModelStore::Open(location_, options);
  }
  // Runs SQL on the store's database behind the store's back ("" or the
  // error).
  std::string RawExec(const std::string& sql) const {
    if (postgres()) {
      absl::StatusOr<std::string> r = pg_->Sql(db_, sql);
      return r.ok() ? "" : r.status().ToString();
    }
    sqlite3* db = nullptr;
    if (sqlite3_open(location_.c_str(), &db) != SQLITE_OK) return "open failed";
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    std::string out = rc == SQLITE_OK ? "" : (err != nullptr ? err : "error");
    sqlite3_free(err);
    sqlite3_close(db);
    return out;
  }
  // The back end's table name for the SQLite name `table`.
  std::string Table(const std::string& table) const {
    return postgres() ? "discern_" + table : table;
  }

  discern::testing::PostgresServer* pg_ = nullptr;
  std::string db_;
  std::string location_;
};

#define DISCERN_STORE_BACKENDS(suite)                                      \
  INSTANTIATE_TEST_SUITE_P(Backends, suite,                                \
                           ::testing::Values(::discern::store::Backend::kSqlite, \
                                             ::discern::store::Backend::kPostgres), \
                           ::discern::store::BackendName)

}  // namespace discern::store

#endif  // DISCERN_TESTS_CORE_STORE_STORE_BACKENDS_H_
