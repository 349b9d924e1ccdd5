#include "core/store/sqlite_model_store.h"

// Implementation notes.
// - Two connections per file store: a writer (Add, Rename, Delete) and a reader
// (List, Get, ...), each behind
//   its own mutex, so that reads from this object proceed while a registration
//   is being written (WAL lets readers see the last committed state without
//   waiting). ":memory:" has one connection for both.
// - journal_mode=WAL and synchronous=FULL: every COMMIT fsyncs the WAL before
// returning, so a registration
//   acknowledged by Add survives a power cut as well as a killed process.
//   (NORMAL would be durable against a killed process only; we do not take that
//   trade.)
// - Blobs and checksums: core/store/model_codec.h (points_3d NULL when empty).
// - The revision: a one-row table bumped by triggers on models (schema 2), so
//   that every writer of the file counts, this build's or not.

#include <sqlite3.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/store/model_codec.h"

namespace discern::store {

struct SqliteModelStore::Connection {
  absl::Mutex mu;
  sqlite3* db = nullptr;
  ~Connection() {
    if (db != nullptr) sqlite3_close_v2(db);
  }
};

namespace {

using recognition::ObjectModel;
using recognition::TrainingView;
using internal::Decode;
using internal::Encode;
using internal::EncodedView;

absl::Status FromSqlite(int rc, sqlite3* db, const std::string& context) {
  const std::string msg = absl::StrCat(
      context, ": ", db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc),
      " (SQLite code ", rc, ")");
  switch (rc & 0xff) {
    case SQLITE_CONSTRAINT:
      if (rc == SQLITE_CONSTRAINT_UNIQUE ||
          rc == SQLITE_CONSTRAINT_PRIMARYKEY) {
        return absl::AlreadyExistsError(msg);
      }
      return absl::InvalidArgumentError(msg);
    case SQLITE_FULL:
    case SQLITE_NOMEM:
      return absl::ResourceExhaustedError(msg);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_IOERR:
    case SQLITE_PROTOCOL:
      return absl::UnavailableError(msg);
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return absl::DataLossError(msg);
    case SQLITE_READONLY:
      return absl::FailedPreconditionError(msg);
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return absl::PermissionDeniedError(msg);
    case SQLITE_CANTOPEN:
      return absl::UnavailableError(msg);
    default:
      return absl::InternalError(msg);
  }
}

absl::Status Exec(sqlite3* db, const char* sql) {
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return FromSqlite(rc, db, sql);
  return absl::OkStatus();
}

// A prepared statement, finalized on destruction.
class Stmt {
 public:
  Stmt() = default;
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  absl::Status Prepare(sqlite3* db, const char* sql) {
    db_ = db;
    sql_ = sql;
    const int rc = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
    if (rc != SQLITE_OK)
      return FromSqlite(rc, db, absl::StrCat("prepare \"", sql, "\""));
    return absl::OkStatus();
  }
  void BindInt(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void BindText(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()),
                      SQLITE_TRANSIENT);
  }
  void BindBlob(int i, const std::string& b) {
    if (b.empty()) {
      sqlite3_bind_null(stmt_, i);
    } else {
      sqlite3_bind_blob(stmt_, i, b.data(), static_cast<int>(b.size()),
                        SQLITE_STATIC);
    }
  }
  // true = a row is available, false = done.
  absl::StatusOr<bool> Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return FromSqlite(rc, db_, sql_);
  }
  absl::Status Run() {
    DISCERN_ASSIGN_OR_RETURN(bool row, Step());
    (void)row;
    return absl::OkStatus();
  }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }
  std::string Text(int col) const {
    const unsigned char* t = sqlite3_column_text(stmt_, col);
    return t == nullptr ? std::string()
                        : std::string(reinterpret_cast<const char*>(t),
                                      sqlite3_column_bytes(stmt_, col));
  }
  std::string Blob(int col) const {
    const void* b = sqlite3_column_blob(stmt_, col);
    return b == nullptr
               ? std::string()
               : std::string(
                     static_cast<const char*>(b),
                     static_cast<size_t>(sqlite3_column_bytes(stmt_, col)));
  }

 private:
  sqlite3* db_ = nullptr;
  const char* sql_ = "";
  sqlite3_stmt* stmt_ = nullptr;
};

// Rolls back unless Commit() succeeded.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {}
  ~Transaction() {
    if (open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  absl::Status Begin(bool write) {
    DISCERN_RETURN_IF_ERROR(Exec(db_, write ? "BEGIN IMMEDIATE" : "BEGIN"));
    open_ = true;
    return absl::OkStatus();
  }
  absl::Status Commit() {
    DISCERN_RETURN_IF_ERROR(Exec(db_, "COMMIT"));
    open_ = false;
    return absl::OkStatus();
  }

 private:
  sqlite3* db_;
  bool open_ = false;
};

constexpr const char* kCreateSchema = R"sql(
CREATE TABLE schema_version(version INTEGER NOT NULL);
CREATE TABLE models(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  label TEXT NOT NULL UNIQUE,
  created_unix_ms INTEGER NOT NULL,
  view_count INTEGER NOT NULL,
  keypoint_count INTEGER NOT NULL);
CREATE TABLE views(
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  view_index INTEGER NOT NULL,
  image_width INTEGER NOT NULL,
  image_height INTEGER NOT NULL,
  keypoint_count INTEGER NOT NULL,
  keypoints BLOB NOT NULL,
  descriptors BLOB NOT NULL,
  outline BLOB NOT NULL,
  points_3d BLOB,
  checksum INTEGER NOT NULL,
  PRIMARY KEY(model_id, view_index));
)sql";

// Schema 2: the revision counter, bumped by every change to the models table
// (the views of a model change with it, in the same transaction).
constexpr const char* kRevisionSchema = R"sql(
CREATE TABLE revision(value INTEGER NOT NULL);
INSERT INTO revision VALUES (0);
CREATE TRIGGER models_inserted AFTER INSERT ON models
  BEGIN UPDATE revision SET value = value + 1; END;
CREATE TRIGGER models_updated AFTER UPDATE ON models
  BEGIN UPDATE revision SET value = value + 1; END;
CREATE TRIGGER models_deleted AFTER DELETE ON models
  BEGIN UPDATE revision SET value = value + 1; END;
)sql";

absl::StatusOr<sqlite3*> OpenConnection(const std::string& path,
                                        const ModelStoreOptions& options,
                                        bool write) {
  sqlite3* db = nullptr;
  const int flags =
      (write && !options.read_only ? SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE
                                   : SQLITE_OPEN_READONLY) |
      SQLITE_OPEN_FULLMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  if (rc != SQLITE_OK) {
    absl::Status s = FromSqlite(rc, db, absl::StrCat("open ", path));
    sqlite3_close_v2(db);
    return s;
  }
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, options.busy_timeout_ms);
  return db;
}

// Applies the per-connection settings; a file that is not a database fails here
// with kDataLoss.
absl::Status Configure(sqlite3* db, const ModelStoreOptions& options,
                       bool set_wal) {
  if (set_wal) {
    Stmt wal;
    DISCERN_RETURN_IF_ERROR(wal.Prepare(db, "PRAGMA journal_mode=WAL"));
    DISCERN_ASSIGN_OR_RETURN(bool row, wal.Step());
    if (row && wal.Text(0) != "wal" && wal.Text(0) != "memory") {
      return absl::UnavailableError(absl::StrCat(
          "could not enable WAL mode (journal_mode is ", wal.Text(0), ")"));
    }
  } else {
    // Touch the file's header so that a foreign or damaged file is reported at
    // Open.
    DISCERN_RETURN_IF_ERROR(Exec(db, "SELECT count(*) FROM sqlite_master"));
  }
  DISCERN_RETURN_IF_ERROR(Exec(db, "PRAGMA synchronous=FULL"));
  DISCERN_RETURN_IF_ERROR(Exec(db, "PRAGMA foreign_keys=ON"));
  if (options.max_size_bytes > 0) {
    Stmt page;
    DISCERN_RETURN_IF_ERROR(page.Prepare(db, "PRAGMA page_size"));
    DISCERN_ASSIGN_OR_RETURN(bool row, page.Step());
    const int64_t page_size = row && page.Int(0) > 0 ? page.Int(0) : 4096;
    const int64_t pages =
        std::max<int64_t>(1, options.max_size_bytes / page_size);
    DISCERN_RETURN_IF_ERROR(
        Exec(db, absl::StrCat("PRAGMA max_page_count=", pages).c_str()));
  }
  return absl::OkStatus();
}

// Creates the schema in a fresh file, or checks the version of an existing one.
absl::Status EnsureSchema(sqlite3* db, bool read_only) {
  Transaction tx(db);
  DISCERN_RETURN_IF_ERROR(tx.Begin(/*write=*/!read_only));
  Stmt tables;
  DISCERN_RETURN_IF_ERROR(tables.Prepare(
      db, "SELECT name FROM sqlite_master WHERE type = 'table'"));
  bool has_version = false;
  std::vector<std::string> names;
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(bool row, tables.Step());
    if (!row) break;
    names.push_back(tables.Text(0));
    if (names.back() == "schema_version") has_version = true;
  }
  if (!has_version) {
    for (const std::string& n : names) {
      if (n.rfind("sqlite_", 0) != 0) {
        return absl::FailedPreconditionError(absl::StrCat(
            "the database is not a discern model store (it has a table \"", n,
            "\")"));
      }
    }
    if (read_only)
      return absl::FailedPreconditionError(
          "the read-only database has no model store schema");
    DISCERN_RETURN_IF_ERROR(Exec(db, kCreateSchema));
    DISCERN_RETURN_IF_ERROR(Exec(db, kRevisionSchema));
    DISCERN_RETURN_IF_ERROR(Exec(
        db,
        absl::StrCat("INSERT INTO schema_version VALUES (", kSchemaVersion, ")")
            .c_str()));
    return tx.Commit();
  }
  Stmt version;
  DISCERN_RETURN_IF_ERROR(
      version.Prepare(db, "SELECT max(version) FROM schema_version"));
  DISCERN_ASSIGN_OR_RETURN(bool row, version.Step());
  const int64_t v = row ? version.Int(0) : 0;
  if (v > kSchemaVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("the model store has schema version ", v,
                     ", newer than this build's ", kSchemaVersion));
  }
  if (v < 1)
    return absl::DataLossError(
        "the model store's schema_version table is empty");
  if (v < 2 && !read_only) {
    // Migration 1 -> 2: the revision counter (a read-only version 1 file
    // stays as it is; its revision is then SQLite's data_version).
    DISCERN_RETURN_IF_ERROR(Exec(db, kRevisionSchema));
    DISCERN_RETURN_IF_ERROR(Exec(db, "UPDATE schema_version SET version = 2"));
  }
  return tx.Commit();
}

absl::StatusOr<std::vector<TrainingView>> ReadViews(sqlite3* db, int64_t id) {
  Stmt q;
  DISCERN_RETURN_IF_ERROR(q.Prepare(
      db,
      "SELECT view_index, image_width, image_height, keypoint_count, "
      "keypoints, "
      "descriptors, outline, points_3d, checksum FROM views WHERE model_id = ? "
      "ORDER BY view_index"));
  q.BindInt(1, id);
  std::vector<TrainingView> views;
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    EncodedView e;
    const int view_index = static_cast<int>(q.Int(0));
    e.width = static_cast<int>(q.Int(1));
    e.height = static_cast<int>(q.Int(2));
    e.count = static_cast<int>(q.Int(3));
    e.keypoints = q.Blob(4);
    e.descriptors = q.Blob(5);
    e.outline = q.Blob(6);
    e.points = q.Blob(7);
    e.checksum = q.Int(8);
    DISCERN_ASSIGN_OR_RETURN(TrainingView v, Decode(e, id, view_index));
    views.push_back(std::move(v));
  }
  return views;
}

// The revision counter; a read-only store of schema 1 has none and reports
// SQLite's data_version instead (which changes whenever another connection
// commits).
absl::StatusOr<int64_t> ReadRevision(sqlite3* db) {
  Stmt q;
  absl::Status prepared = q.Prepare(db, "SELECT value FROM revision");
  if (!prepared.ok()) {
    Stmt version;
    DISCERN_RETURN_IF_ERROR(version.Prepare(db, "PRAGMA data_version"));
    DISCERN_ASSIGN_OR_RETURN(bool row, version.Step());
    if (!row) return prepared;
    return version.Int(0);
  }
  DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return absl::DataLossError("the revision table is empty");
  return q.Int(0);
}

}  // namespace

SqliteModelStore::SqliteModelStore(std::shared_ptr<Connection> writer,
                                   std::shared_ptr<Connection> reader,
                                   std::string path,
                                   const ModelStoreOptions& options)
    : writer_(std::move(writer)),
      reader_(std::move(reader)),
      path_(std::move(path)),
      options_(options) {}

SqliteModelStore::~SqliteModelStore() = default;

absl::StatusOr<std::unique_ptr<ModelStore>> SqliteModelStore::Open(
    const std::string& path, const ModelStoreOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  if (path.empty())
    return absl::InvalidArgumentError(
        "path is empty (use \":memory:\" for an in-memory store)");
  const bool memory = path == ":memory:";
  if (!memory) {
    std::error_code ec;
    const std::filesystem::path p(path);
    const std::filesystem::path parent =
        p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(parent, ec)) {
      return absl::NotFoundError(absl::StrCat(
          "path: the directory ", parent.string(), " does not exist"));
    }
    if (options.read_only && !std::filesystem::exists(p, ec)) {
      return absl::NotFoundError(
          absl::StrCat("path: ", path, " does not exist (read_only store)"));
    }
    if (std::filesystem::is_directory(p, ec)) {
      return absl::InvalidArgumentError(
          absl::StrCat("path: ", path, " is a directory"));
    }
  }
  auto writer = std::make_shared<Connection>();
  DISCERN_ASSIGN_OR_RETURN(writer->db,
                           OpenConnection(path, options, /*write=*/true));
  DISCERN_RETURN_IF_ERROR(Configure(writer->db, options,
                                    /*set_wal=*/!options.read_only && !memory));
  DISCERN_RETURN_IF_ERROR(EnsureSchema(writer->db, options.read_only));
  std::shared_ptr<Connection> reader = writer;
  if (!memory) {
    reader = std::make_shared<Connection>();
    DISCERN_ASSIGN_OR_RETURN(reader->db,
                             OpenConnection(path, options, /*write=*/false));
    DISCERN_RETURN_IF_ERROR(Configure(reader->db, options, /*set_wal=*/false));
  }
  auto store = std::unique_ptr<SqliteModelStore>(new SqliteModelStore(
      std::move(writer), std::move(reader), path, options));
  if (options.verify_on_open) {
    absl::MutexLock lock(&store->reader_->mu);
    Stmt q;
    DISCERN_RETURN_IF_ERROR(
        q.Prepare(store->reader_->db, "PRAGMA quick_check"));
    DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row || q.Text(0) != "ok") {
      return absl::DataLossError(absl::StrCat(
          "quick_check of ", path, " failed: ", row ? q.Text(0) : "no result"));
    }
  }
  return std::unique_ptr<ModelStore>(std::move(store));
}

absl::StatusOr<int64_t> SqliteModelStore::Add(const ObjectModel& model) {
  DISCERN_RETURN_IF_ERROR(ValidateLabel(model.label));
  DISCERN_RETURN_IF_ERROR(recognition::Validate(model));
  if (options_.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  std::vector<EncodedView> encoded;
  for (const TrainingView& v : model.views) encoded.push_back(Encode(v));
  const int64_t now_ms = internal::NowUnixMs();
  absl::MutexLock lock(&writer_->mu);
  sqlite3* db = writer_->db;
  Transaction tx(db);
  DISCERN_RETURN_IF_ERROR(tx.Begin(/*write=*/true));
  Stmt ins;
  DISCERN_RETURN_IF_ERROR(
      ins.Prepare(db,
                  "INSERT INTO models(label, created_unix_ms, view_count, "
                  "keypoint_count) VALUES (?, ?, ?, ?)"));
  ins.BindText(1, model.label);
  ins.BindInt(2, now_ms);
  ins.BindInt(3, static_cast<int64_t>(model.views.size()));
  ins.BindInt(4, model.KeypointCount());
  if (absl::Status s = ins.Run(); !s.ok()) {
    if (s.code() == absl::StatusCode::kAlreadyExists) {
      return absl::AlreadyExistsError(absl::StrCat(
          "a model labelled \"", model.label, "\" already exists"));
    }
    return s;
  }
  const int64_t id = sqlite3_last_insert_rowid(db);
  for (size_t i = 0; i < encoded.size(); ++i) {
    const EncodedView& e = encoded[i];
    Stmt v;
    DISCERN_RETURN_IF_ERROR(v.Prepare(
        db,
        "INSERT INTO views(model_id, view_index, image_width, image_height, "
        "keypoint_count, keypoints, descriptors, outline, points_3d, checksum) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
    v.BindInt(1, id);
    v.BindInt(2, static_cast<int64_t>(i));
    v.BindInt(3, e.width);
    v.BindInt(4, e.height);
    v.BindInt(5, e.count);
    v.BindBlob(6, e.keypoints);
    v.BindBlob(7, e.descriptors);
    v.BindBlob(8, e.outline);
    v.BindBlob(9, e.points);
    v.BindInt(10, e.checksum);
    DISCERN_RETURN_IF_ERROR(v.Run());
  }
  DISCERN_RETURN_IF_ERROR(tx.Commit());
  return id;
}

absl::StatusOr<ModelListing> SqliteModelStore::ListWithRevision() const {
  absl::MutexLock lock(&reader_->mu);
  sqlite3* db = reader_->db;
  Transaction tx(db);  // one snapshot for the revision and the list
  DISCERN_RETURN_IF_ERROR(tx.Begin(/*write=*/false));
  ModelListing out;
  DISCERN_ASSIGN_OR_RETURN(out.revision, ReadRevision(db));
  Stmt q;
  DISCERN_RETURN_IF_ERROR(
      q.Prepare(db,
                "SELECT id, label, view_count, keypoint_count, created_unix_ms "
                "FROM models ORDER BY id"));
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    out.models.push_back({q.Int(0), q.Text(1), static_cast<int>(q.Int(2)),
                          static_cast<int>(q.Int(3)), q.Int(4)});
  }
  DISCERN_RETURN_IF_ERROR(tx.Commit());
  return out;
}

absl::StatusOr<int64_t> SqliteModelStore::Revision() const {
  absl::MutexLock lock(&reader_->mu);
  return ReadRevision(reader_->db);
}

bool SqliteModelStore::WaitForChange(absl::Duration timeout) {
  absl::MutexLock lock(&wait_mu_);
  wait_mu_.AwaitWithTimeout(absl::Condition(&wait_cancelled_), timeout);
  return false;
}

void SqliteModelStore::CancelWait() {
  absl::MutexLock lock(&wait_mu_);
  wait_cancelled_ = true;
}

absl::StatusOr<ObjectModel> SqliteModelStore::Get(int64_t id) const {
  absl::MutexLock lock(&reader_->mu);
  sqlite3* db = reader_->db;
  Transaction tx(db);  // one snapshot for the model row and its views
  DISCERN_RETURN_IF_ERROR(tx.Begin(/*write=*/false));
  Stmt q;
  DISCERN_RETURN_IF_ERROR(
      q.Prepare(db, "SELECT label, view_count FROM models WHERE id = ?"));
  q.BindInt(1, id);
  DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return absl::NotFoundError(absl::StrCat("no model with id ", id));
  ObjectModel model;
  model.id = id;
  model.label = q.Text(0);
  const int64_t view_count = q.Int(1);
  DISCERN_ASSIGN_OR_RETURN(model.views, ReadViews(db, id));
  if (static_cast<int64_t>(model.views.size()) != view_count) {
    return absl::DataLossError(
        absl::StrCat("model ", id, " should have ", view_count,
                     " views, the store holds ", model.views.size()));
  }
  DISCERN_RETURN_IF_ERROR(tx.Commit());
  return model;
}

absl::Status SqliteModelStore::Rename(int64_t id, const std::string& label) {
  DISCERN_RETURN_IF_ERROR(ValidateLabel(label));
  if (options_.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  absl::MutexLock lock(&writer_->mu);
  Stmt q;
  DISCERN_RETURN_IF_ERROR(
      q.Prepare(writer_->db, "UPDATE models SET label = ? WHERE id = ?"));
  q.BindText(1, label);
  q.BindInt(2, id);
  if (absl::Status s = q.Run(); !s.ok()) {
    if (s.code() == absl::StatusCode::kAlreadyExists) {
      return absl::AlreadyExistsError(
          absl::StrCat("a model labelled \"", label, "\" already exists"));
    }
    return s;
  }
  if (sqlite3_changes(writer_->db) == 0)
    return absl::NotFoundError(absl::StrCat("no model with id ", id));
  return absl::OkStatus();
}

absl::Status SqliteModelStore::Delete(int64_t id) {
  if (options_.read_only)
    return absl::FailedPreconditionError("the store is read-only");
  absl::MutexLock lock(&writer_->mu);
  sqlite3* db = writer_->db;
  Transaction tx(db);
  DISCERN_RETURN_IF_ERROR(tx.Begin(/*write=*/true));
  Stmt views;
  DISCERN_RETURN_IF_ERROR(
      views.Prepare(db, "DELETE FROM views WHERE model_id = ?"));
  views.BindInt(1, id);
  DISCERN_RETURN_IF_ERROR(views.Run());
  Stmt model;
  DISCERN_RETURN_IF_ERROR(model.Prepare(db, "DELETE FROM models WHERE id = ?"));
  model.BindInt(1, id);
  DISCERN_RETURN_IF_ERROR(model.Run());
  if (sqlite3_changes(db) == 0)
    return absl::NotFoundError(absl::StrCat("no model with id ", id));
  return tx.Commit();
}

absl::StatusOr<std::string> SqliteModelStore::IntegrityCheck() const {
  absl::MutexLock lock(&reader_->mu);
  Stmt q;
  DISCERN_RETURN_IF_ERROR(q.Prepare(reader_->db, "PRAGMA integrity_check"));
  std::string out;
  while (true) {
    DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    if (!out.empty()) out += "\n";
    out += q.Text(0);
  }
  return out;
}

absl::StatusOr<int> SqliteModelStore::SchemaVersion() const {
  absl::MutexLock lock(&reader_->mu);
  Stmt q;
  DISCERN_RETURN_IF_ERROR(
      q.Prepare(reader_->db, "SELECT max(version) FROM schema_version"));
  DISCERN_ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return absl::DataLossError("the schema_version table is empty");
  return static_cast<int>(q.Int(0));
}

}  // namespace discern::store
