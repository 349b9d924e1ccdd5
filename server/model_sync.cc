// File: server/model_sync.cc

#include "server/model_sync.h"

#include <string>

#include "server/logging.h"

namespace discern::server {

ModelSync::ModelSync(const pipeline::Pipeline* pipeline,
                     store::ModelStore* store, Metrics* metrics,
                     const ModelSyncOptions& options)
    : pipeline_(pipeline), store_(store), metrics_(metrics), options_(options) {}

ModelSync::~ModelSync() { Stop(); }

void ModelSync::Start() {
  metrics_->SetStoreUp(true);
  thread_ = std::thread([this] { Run(); });
}

void ModelSync::Stop() {
  stop_.store(true);
  store_->CancelWait();
  if (thread_.joinable()) thread_.join();
}

void ModelSync::Run() {
  const absl::Duration poll = store_->RevisionPollInterval();
  while (!stop_.load()) {
    const absl::Time deadline = last_check_ + poll;
    const absl::Duration wait = deadline - absl::Now();
    const bool signalled = store_->WaitForChange(
        wait > absl::ZeroDuration() ? wait : absl::ZeroDuration());
    if (stop_.load()) break;
    if (!signalled && absl::Now() < last_check_ + poll) continue;
    Check(signalled);
  }
}

void ModelSync::Check(bool signalled) {
  last_check_ = absl::Now();
  absl::StatusOr<int64_t> revision = store_->Revision();
  absl::Status status = revision.status();
  if (revision.ok() &&
      (signalled || *revision != pipeline_->AppliedRevision() || !up_ ||
       absl::Now() - last_sync_ >= options_.full_sync_interval)) {
    absl::StatusOr<pipeline::SyncReport> report = pipeline_->SyncModels();
    status = report.status();
    if (report.ok()) {
      last_sync_ = absl::Now();
      metrics_->CountStoreSync(true);
      metrics_->CountStoreChanges(report->added + report->replaced,
                                  report->removed + report->replaced,
                                  report->renamed);
      if (report->changed()) {
        Log(LogLevel::kInfo, "model_store_synced",
            {{"revision", report->revision},
             {"added", report->added},
             {"removed", report->removed},
             {"renamed", report->renamed},
             {"replaced", report->replaced},
             {"models", pipeline_->ModelCount()}});
      }
      for (const std::string& why : report->skipped) {
        LogRateLimited(LogLevel::kError, "model_store_sync_skipped",
                       {{"reason", why}});
      }
    } else {
      metrics_->CountStoreSync(false);
    }
  }
  if (status.ok()) {
    if (!up_) {
      Log(LogLevel::kInfo, "model_store_reachable",
          {{"revision", pipeline_->AppliedRevision()},
           {"models", pipeline_->ModelCount()}});
    }
    up_ = true;
  } else {
    if (up_) {
      Log(LogLevel::kWarning, "model_store_unreachable",
          {{"error", std::string(status.message())},
           {"models", pipeline_->ModelCount()},
           {"note",
            "analyses go on with the models loaded; registrations fail "
            "until the store is back"}});
    }
    up_ = false;
  }
  metrics_->SetStoreUp(up_);
}

}  // namespace discern::server
