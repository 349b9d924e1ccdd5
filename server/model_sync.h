// File: server/model_sync.h
//
// Live model reload: a thread that watches the model store and applies what
// other processes (other replicas on the same SQLite file or PostgreSQL
// database) registered, renamed or deleted to this server's recognizer,
// through Pipeline::SyncModels (incremental: analyses go on meanwhile).
//
// The loop: WaitForChange (PostgreSQL: LISTEN/NOTIFY; SQLite: a plain wait),
// then read the store's revision at least every RevisionPollInterval (SQLite
// 200 ms, PostgreSQL 2 s); sync when it differs from the revision applied, when
// the store signalled a change, or when the last sync is older than
// full_sync_interval (a safety net that also converges after a restored
// backup that happens to carry the same revision). When the store is
// unreachable the recognizer keeps the models it has, discern_model_store_up
// turns 0, and the first check that works again syncs (catches up).
//
//   ModelSync sync(pipeline.get(), store.get(), &metrics);
//   sync.Start();
//   ...
//   sync.Stop();  // before the store and the pipeline go

#ifndef DISCERN_SERVER_MODEL_SYNC_H_
#define DISCERN_SERVER_MODEL_SYNC_H_

#include <atomic>
#include <thread>

#include "absl/time/time.h"
#include "core/pipeline/pipeline.h"
#include "core/store/model_store.h"
#include "server/metrics.h"

namespace discern::server {

struct ModelSyncOptions {
  absl::Duration full_sync_interval = absl::Seconds(10);
};

class ModelSync {
 public:
  ModelSync(const pipeline::Pipeline* pipeline, store::ModelStore* store,
            Metrics* metrics, const ModelSyncOptions& options = {});
  ~ModelSync();  // Stop

  ModelSync(const ModelSync&) = delete;
  ModelSync& operator=(const ModelSync&) = delete;

  void Start();
  // Idempotent; returns once the thread has ended.
  void Stop();

 private:
  void Run();
  void Check(bool signalled);

  const pipeline::Pipeline* const pipeline_;
  store::ModelStore* const store_;
  Metrics* const metrics_;
  const ModelSyncOptions options_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  bool up_ = true;
  absl::Time last_sync_ = absl::Now();
  absl::Time last_check_ = absl::InfinitePast();
};

}  // namespace discern::server

#endif  // DISCERN_SERVER_MODEL_SYNC_H_
