// File: core/store/model_store.h
//
// A durable, embedded store of recognition models: one SQLite database file in
// WAL mode with synchronous=FULL, every change in one transaction, and a schema
// version table. Add returns the new id only after COMMIT has returned, so an
// acknowledged registration survives the process being killed at any instant
// (and, with synchronous=FULL, a power cut). Readers (other ModelStore objects
// on the same file, in this or another process) keep working while a writer
// adds a model; busy waits are bounded by busy_timeout_ms.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<ModelStore> store,
//   ModelStore::Open("/var/lib/discern/models.db"));
//   DISCERN_ASSIGN_OR_RETURN(int64_t id, store->Add(model));
//   DISCERN_ASSIGN_OR_RETURN(recognition::ObjectModel back, store->Get(id));
//
// Errors: kInvalidArgument (bad argument, named), kNotFound (unknown id),
// kAlreadyExists (labels are unique), kResourceExhausted (disk or
// max_size_bytes full), kUnavailable (busy beyond the timeout, I/O error),
// kDataLoss (a corrupt or foreign file, or a view whose checksum fails; the
// SQLite message is included), kFailedPrecondition (a newer schema, or a write
// to a read-only store).

#ifndef DISCERN_CORE_STORE_MODEL_STORE_H_
#define DISCERN_CORE_STORE_MODEL_STORE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/recognition/object_model.h"

namespace discern::store {

inline constexpr int kSchemaVersion = 1;

struct ModelStoreOptions {
  int busy_timeout_ms = 5000;  // how long a call waits for another connection's
                               // lock. Range: [0, 600000].
  bool read_only = false;  // open without write access (the file must exist)
  int64_t max_size_bytes = 0;  // database size limit (SQLite max_page_count); 0
                               // = unlimited. Range: >= 0.
  bool verify_on_open =
      false;  // run PRAGMA quick_check on open; kDataLoss if it fails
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

class ModelStore {
 public:
  // Opens (creating when missing, unless read_only) the database at `path`;
  // ":memory:" gives a private in-memory store. kInvalidArgument for an empty
  // path or bad options, kNotFound for a missing file with read_only or a
  // missing parent directory, kDataLoss for a file that is not a (sound) model
  // store, kFailedPrecondition for a schema newer than kSchemaVersion.
  static absl::StatusOr<std::unique_ptr<ModelStore>> Open(
      const std::string& path, const ModelStoreOptions& options = {});
  ~ModelStore();

  ModelStore(const ModelStore&) = delete;
  ModelStore& operator=(const ModelStore&) = delete;

  // Stores `model` (its id is ignored) and returns the new id (> 0) once the
  // transaction has committed. kInvalidArgument for an invalid model (see
  // recognition::Validate), kAlreadyExists for a label in use.
  absl::StatusOr<int64_t> Add(const recognition::ObjectModel& model);

  // All models by increasing id (no descriptors are read).
  absl::StatusOr<std::vector<ModelSummary>> List() const;

  // The model with its views. kNotFound for an unknown id; kDataLoss when a
  // view's checksum fails.
  absl::StatusOr<recognition::ObjectModel> Get(int64_t id) const;

  // Every model with its views, by increasing id (to fill a Recognizer at
  // start-up).
  absl::StatusOr<std::vector<recognition::ObjectModel>> GetAll() const;

  // kNotFound for an unknown id, kAlreadyExists for a label in use,
  // kInvalidArgument for a bad label.
  absl::Status Rename(int64_t id, const std::string& label);

  // Deletes the model and its views. kNotFound for an unknown id.
  absl::Status Delete(int64_t id);

  // The result of PRAGMA integrity_check: "ok" for a sound file, else SQLite's
  // list of problems.
  absl::StatusOr<std::string> IntegrityCheck() const;

  // The schema version stored in the file.
  absl::StatusOr<int> SchemaVersion() const;

 private:
  struct Connection;  // one SQLite connection and the mutex that serializes its
                      // statements

  ModelStore(std::shared_ptr<Connection> writer,
             std::shared_ptr<Connection> reader, std::string path,
             const ModelStoreOptions& options);

  // Add, Rename and Delete use the writer; List, Get and the checks use the
  // reader, so that reads through this object proceed while a registration is
  // being written. For ":memory:" both are the same connection.
  const std::shared_ptr<Connection> writer_;
  const std::shared_ptr<Connection> reader_;
  const std::string path_;
  const ModelStoreOptions options_;
};

// The label rules: 1 to 256 bytes, no control characters. kInvalidArgument
// naming "label" otherwise.
absl::Status ValidateLabel(const std::string& label);

}  // namespace discern::store

#endif  // DISCERN_CORE_STORE_MODEL_STORE_H_
