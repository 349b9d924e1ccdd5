// File: core/store/sqlite_model_store.h
//
// The embedded back end of ModelStore: one SQLite database file in WAL mode
// with synchronous=FULL (every COMMIT fsyncs the WAL, so an acknowledged
// registration survives a power cut as well as a killed process). Readers
// (other store objects on the same file, in this or another process) keep
// working while a writer adds a model; busy waits are bounded by
// busy_timeout_ms. The revision counter is a one-row table bumped by triggers
// on the models table, so every writer of the file counts; other processes
// notice a change by reading it (no push: RevisionPollInterval is 200 ms).
//
// Use ModelStore::Open; this header is for the tests that reach into the file.

#ifndef DISCERN_CORE_STORE_SQLITE_MODEL_STORE_H_
#define DISCERN_CORE_STORE_SQLITE_MODEL_STORE_H_

#include <memory>
#include <string>

#include "absl/synchronization/mutex.h"
#include "core/store/model_store.h"

namespace discern::store {

class SqliteModelStore final : public ModelStore {
 public:
  static absl::StatusOr<std::unique_ptr<ModelStore>> Open(
      const std::string& path, const ModelStoreOptions& options);
  ~SqliteModelStore() override;

  const char* Backend() const override { return "sqlite"; }
  std::string Describe() const override { return path_; }
  absl::StatusOr<int64_t> Add(const recognition::ObjectModel& model) override;
  absl::StatusOr<ModelListing> ListWithRevision() const override;
  absl::StatusOr<recognition::ObjectModel> Get(int64_t id) const override;
  absl::Status Rename(int64_t id, const std::string& label) override;
  absl::Status Delete(int64_t id) override;
  absl::StatusOr<std::string> IntegrityCheck() const override;
  absl::StatusOr<int> SchemaVersion() const override;
  absl::StatusOr<int64_t> Revision() const override;
  bool WaitForChange(absl::Duration timeout) override;
  void CancelWait() override;
  absl::Duration RevisionPollInterval() const override {
    return absl::Milliseconds(200);
  }

 private:
  struct Connection;  // one SQLite connection and the mutex that serializes its
                      // statements

  SqliteModelStore(std::shared_ptr<Connection> writer,
                   std::shared_ptr<Connection> reader, std::string path,
                   const ModelStoreOptions& options);

  // Add, Rename and Delete use the writer; List, Get and the checks use the
  // reader, so that reads through this object proceed while a registration is
  // being written. For ":memory:" both are the same connection.
  const std::shared_ptr<Connection> writer_;
  const std::shared_ptr<Connection> reader_;
  const std::string path_;
  const ModelStoreOptions options_;
  absl::Mutex wait_mu_;
  bool wait_cancelled_ ABSL_GUARDED_BY(wait_mu_) = false;
};

}  // namespace discern::store

#endif  // DISCERN_CORE_STORE_SQLITE_MODEL_STORE_H_
