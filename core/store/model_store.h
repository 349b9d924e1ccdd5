// File: core/store/model_store.h
//
// The durable store of recognition models, behind one interface with two back
// ends (docs/recognition.md, "Model store"):
//   - SQLite (the embedded default, core/store/sqlite_model_store.h): one
//     database file in WAL mode with synchronous=FULL;
//   - PostgreSQL (core/store/postgres_model_store.h), chosen by a libpq URI
//     "postgresql://..." (or "postgres://..."), so that replicas on many nodes
//     share one store.
// Either way every change is one transaction, the schema carries a version
// table (created and migrated by Open), and Add returns the new id only after
// COMMIT has returned, so an acknowledged registration survives the process
// being killed at any instant.
//
// Every change (Add, Rename, Delete, by this process or any other) increments
// the store's revision, a counter kept in the database itself. Servers watch it
// (WaitForChange, then Revision or ListWithRevision) to apply other processes'
// registrations and deletions to their recognizer while they serve
// (core/pipeline/model_sync.h).
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<ModelStore> store,
//   ModelStore::Open("/var/lib/discern/models.db"));  // or "postgresql://..."
//   DISCERN_ASSIGN_OR_RETURN(int64_t id, store->Add(model));
//   DISCERN_ASSIGN_OR_RETURN(recognition::ObjectModel back, store->Get(id));
//
// Errors: kInvalidArgument (bad argument, named), kNotFound (unknown id),
// kAlreadyExists (labels are unique), kResourceExhausted (disk or
// max_size_bytes full), kUnavailable (busy beyond the timeout, I/O error, the
// database server unreachable), kDataLoss (a corrupt or foreign file, or a view
// whose checksum fails; the back end's message is included),
// kFailedPrecondition (a newer schema, or a write to a read-only store).
//
// Thread safety: every method may be called from many threads at once.

#ifndef DISCERN_CORE_STORE_MODEL_STORE_H_
#define DISCERN_CORE_STORE_MODEL_STORE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "core/recognition/object_model.h"

namespace discern::store {

// Version 2 added the revision counter (a SQLite file of version 1 is migrated
// when opened for writing).
inline constexpr int kSchemaVersion = 2;

struct ModelStoreOptions {
  int busy_timeout_ms = 5000;  // how long a call waits for another connection's
                               // lock. Range: [0, 600000].
  bool read_only = false;  // open without write access (the file must exist)
  int64_t max_size_bytes = 0;  // size limit of the stored models (SQLite: the
                               // file, max_page_count; PostgreSQL: the bytes
                               // of the stored views); 0 = unlimited. >= 0.
  bool verify_on_open =
      false;  // run PRAGMA quick_check on open; kDataLoss if it fails
  // PostgreSQL only: the password when the URI has none (read by the server
  // from --model_store_password_file); libpq's own PGPASSWORD, PGPASSFILE and
  // ~/.pgpass work as well.
  std::string password = "";
  // PostgreSQL only: connections for the calls (the change watcher has one of
  // its own). Range: [1, 64].
  int pool_size = 4;
  // PostgreSQL only: seconds to wait for a connection (libpq connect_timeout;
  // a connect_timeout in the URI wins). Range: [1, 600].
  int connect_timeout_s = 5;
};

absl::Status Validate(const ModelStoreOptions& options);

struct ModelSummary {
  int64_t id = 0;
  std::string label;
  int view_count = 0;
  int keypoint_count = 0;
  int64_t created_unix_ms =
      0;  // wall-clock time of the registration, milliseconds since 1970
};

// Every model's summary and the revision they are at, read in one snapshot.
struct ModelListing {
  int64_t revision = 0;
  std::vector<ModelSummary> models;  // by increasing id
};

class ModelStore {
 public:
  // Opens the store at `location`: a libpq URI ("postgresql://..." or
  // "postgres://...") for PostgreSQL, else a SQLite file path (created when
  // missing, unless read_only); ":memory:" gives a private in-memory SQLite
  // store. kInvalidArgument for an empty location or bad options, kNotFound for
  // a missing file with read_only or a missing parent directory, kDataLoss for
  // a file that is not a (sound) model store, kFailedPrecondition for a schema
  // newer than kSchemaVersion, kUnavailable for a database server that cannot
  // be reached.
  static absl::StatusOr<std::unique_ptr<ModelStore>> Open(
      const std::string& location, const ModelStoreOptions& options = {});
  // True for the locations Open hands to the PostgreSQL back end.
  static bool IsPostgresLocation(const std::string& location);

  virtual ~ModelStore() = default;
  ModelStore(const ModelStore&) = delete;
  ModelStore& operator=(const ModelStore&) = delete;

  // "sqlite" or "postgresql".
  virtual const char* Backend() const = 0;
  // The location without secrets (a URI's password is masked), for logs.
  virtual std::string Describe() const = 0;

  // Stores `model` (its id is ignored) and returns the new id (> 0) once the
  // transaction has committed. kInvalidArgument for an invalid model (see
  // recognition::Validate), kAlreadyExists for a label in use.
  virtual absl::StatusOr<int64_t> Add(
      const recognition::ObjectModel& model) = 0;

  // All models by increasing id (no descriptors are read).
  virtual absl::StatusOr<std::vector<ModelSummary>> List() const;

  // List and the revision, from one snapshot of the store.
  virtual absl::StatusOr<ModelListing> ListWithRevision() const = 0;

  // The model with its views. kNotFound for an unknown id; kDataLoss when a
  // view's checksum fails.
  virtual absl::StatusOr<recognition::ObjectModel> Get(int64_t id) const = 0;

  // Every model with its views, by increasing id (to fill a Recognizer at
  // start-up).
  absl::StatusOr<std::vector<recognition::ObjectModel>> GetAll() const;

  // kNotFound for an unknown id, kAlreadyExists for a label in use,
  // kInvalidArgument for a bad label.
  virtual absl::Status Rename(int64_t id, const std::string& label) = 0;

  // Deletes the model and its views. kNotFound for an unknown id.
  virtual absl::Status Delete(int64_t id) = 0;

  // A consistency check of the stored data: "ok" for a sound store, else the
  // list of problems (SQLite: PRAGMA integrity_check; PostgreSQL: every view
  // row belongs to a model and every model has its view_count views).
  virtual absl::StatusOr<std::string> IntegrityCheck() const = 0;

  // The schema version stored in the database.
  virtual absl::StatusOr<int> SchemaVersion() const = 0;

  // The store's revision: incremented by every committed change, by any
  // process. It only ever grows, except when the database is replaced (a
  // restored backup), so watchers compare it for inequality.
  virtual absl::StatusOr<int64_t> Revision() const = 0;

  // Blocks until the store may have changed or `timeout` has passed; returns
  // true for a sign of change (PostgreSQL: a notification, or the change
  // watcher's connection re-established, after which the caller should catch
  // up), false on timeout or CancelWait. SQLite has no push and just waits.
  virtual bool WaitForChange(absl::Duration timeout) = 0;
  // Ends a WaitForChange in progress (and makes the next return at once).
  virtual void CancelWait() = 0;
  // How often a watcher should read Revision when WaitForChange gives no sign:
  // SQLite 200 ms (its only way to notice), PostgreSQL 2 s (a safety net
  // under LISTEN/NOTIFY).
  virtual absl::Duration RevisionPollInterval() const = 0;

 protected:
  ModelStore() = default;
};

// The label rules: 1 to 256 bytes, no control characters. kInvalidArgument
// naming "label" otherwise.
absl::Status ValidateLabel(const std::string& label);

}  // namespace discern::store

#endif  // DISCERN_CORE_STORE_MODEL_STORE_H_
