// File: core/store/postgres_model_store.h
//
// The PostgreSQL back end of ModelStore (libpq), for replicas on many nodes
// sharing one store. Chosen by ModelStore::Open for a libpq URI
// ("postgresql://user@host:5432/discern?sslmode=verify-full", a Unix socket
// as "postgresql:///discern?host=/run/postgresql&port=5432"); everything libpq
// reads works: sslmode and the other TLS parameters, PGHOST, PGUSER,
// PGPASSWORD, PGPASSFILE / ~/.pgpass and the rest of the standard
// environment, and ModelStoreOptions::password when the URI has none.
//
// Schema (created, or checked and migrated, by Open under an advisory lock, so
// that replicas starting together do not race): discern_schema_version,
// discern_models (label UNIQUE), discern_views (bytea blobs, as the SQLite
// back end's, core/store/model_codec.h) and discern_revision, a one-row
// counter bumped at COMMIT by a deferred trigger on discern_models, which also
// sends NOTIFY discern_models with the new revision. A registration is one
// transaction (synchronous_commit=on is set on every connection, so COMMIT
// returns once the WAL is flushed).
//
// Connections: a pool of up to pool_size for the calls, and one that LISTENs
// for WaitForChange. A call that finds the server unreachable fails with
// kUnavailable at once; reconnection attempts back off from 100 ms to 5 s
// (calls in between fail fast, naming the last error). A connection found
// broken is dropped with the idle ones (after a server restart they are all
// stale), and a call whose connection broke before its COMMIT was sent is
// retried once on a fresh one. If the connection breaks while COMMIT is in
// flight the call reports kUnavailable and the registration may or may not
// have been stored (a retry then answers ALREADY_EXISTS if it was).
//
// Use ModelStore::Open.

#ifndef DISCERN_CORE_STORE_POSTGRES_MODEL_STORE_H_
#define DISCERN_CORE_STORE_POSTGRES_MODEL_STORE_H_

#include <memory>
#include <string>

#include "core/store/model_store.h"

namespace discern::store {

class PostgresModelStore final : public ModelStore {
 public:
  static absl::StatusOr<std::unique_ptr<ModelStore>> Open(
      const std::string& uri, const ModelStoreOptions& options);
  ~PostgresModelStore() override;

  const char* Backend() const override { return "postgresql"; }
  std::string Describe() const override;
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
    return absl::Seconds(2);
  }

  // The URI with its password (userinfo or password=...) replaced by "***".
  static std::string MaskPassword(const std::string& uri);

  struct Impl;

 private:
  explicit PostgresModelStore(std::unique_ptr<Impl> impl);
  const std::unique_ptr<Impl> impl_;
};

}  // namespace discern::store

#endif  // DISCERN_CORE_STORE_POSTGRES_MODEL_STORE_H_
