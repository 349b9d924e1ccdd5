// File: server/metrics.cc

#include "server/metrics.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "server/status_conversions.h"

namespace discern::server {

Metrics::Metrics() = default;

const std::vector<double>& Metrics::BucketsMs() {
  static const std::vector<double> kBuckets = {
      1, 2, 5, 10, 20, 35, 50, 75, 100, 150, 250, 500, 1000, 2500, 5000, 10000};
  return kBuckets;
}

void Metrics::CountRequest(const std::string& method, int code) {
  absl::MutexLock lock(&mu_);
  ++requests_[{method, code}];
}

void Metrics::Observe(std::map<std::string, Histogram>& family,
                      const std::string& key, double ms) {
  Histogram& h = family[key];
  const std::vector<double>& b = BucketsMs();
  if (h.counts.empty()) h.counts.assign(b.size() + 1, 0);
  const size_t i = std::lower_bound(b.begin(), b.end(), ms) - b.begin();
  ++h.counts[i];
  h.sum_ms += ms;
  ++h.count;
}

void Metrics::ObserveStage(const std::string& stage, double ms) {
  absl::MutexLock lock(&mu_);
  Observe(stages_, stage, ms);
}

void Metrics::ObserveLatency(const std::string& method, double ms) {
  absl::MutexLock lock(&mu_);
  Observe(latency_, method, ms);
}

void Metrics::AddDroppedFrames(int64_t count) { dropped_frames_ += count; }
void Metrics::AddQueueDepth(int64_t delta) { queue_depth_ += delta; }
void Metrics::AddActiveStreams(int64_t delta) { active_streams_ += delta; }
void Metrics::AddInflight(int64_t delta) { inflight_ += delta; }
void Metrics::CountRejected() { ++rejected_; }

void Metrics::SetModelCountSource(std::function<int()> source) {
  absl::MutexLock lock(&mu_);
  model_count_ = std::move(source);
}

void Metrics::SetStoreRevisionSource(std::function<int64_t()> source) {
  absl::MutexLock lock(&mu_);
  store_revision_ = std::move(source);
}

void Metrics::CountStoreChanges(int64_t added, int64_t removed,
                                int64_t renamed) {
  store_added_ += added;
  store_removed_ += removed;
  store_renamed_ += renamed;
}

int64_t Metrics::RequestCount(const std::string& method, int code) const {
  absl::MutexLock lock(&mu_);
  auto it = requests_.find({method, code});
  return it == requests_.end() ? 0 : it->second;
}

namespace {

void RenderHistogram(std::string& out, const std::string& name,
                     const std::string& label, const std::string& key,
                     const std::vector<uint64_t>& counts, double sum_ms,
                     uint64_t count) {
  const std::vector<double>& b = Metrics::BucketsMs();
  uint64_t cumulative = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    cumulative += counts[i];
    absl::StrAppend(&out, name, "_bucket{", label, "=\"", key, "\",le=\"",
                    b[i] / 1000.0, "\"} ", cumulative, "\n");
  }
  cumulative += counts[b.size()];
  absl::StrAppend(&out, name, "_bucket{", label, "=\"", key, "\",le=\"+Inf\"} ",
                  cumulative, "\n");
  absl::StrAppend(&out, name, "_sum{", label, "=\"", key, "\"} ",
                  sum_ms / 1000.0, "\n");
  absl::StrAppend(&out, name, "_count{", label, "=\"", key, "\"} ", count,
                  "\n");
}

}  // namespace

std::string Metrics::RenderPrometheus() const {
  std::string out;
  absl::MutexLock lock(&mu_);
  out +=
      "# HELP discern_requests_total Finished calls and stream frames by "
      "method and gRPC status code.\n";
  out += "# TYPE discern_requests_total counter\n";
  for (const auto& [key, count] : requests_) {
    absl::StrAppend(&out, "discern_requests_total{method=\"", key.first,
                    "\",code=\"", GrpcCodeName(key.second), "\"} ", count,
                    "\n");
  }
  out +=
      "# HELP discern_errors_total Failed calls and stream frames by gRPC "
      "status code.\n";
  out += "# TYPE discern_errors_total counter\n";
  std::map<int, int64_t> errors;
  for (const auto& [key, count] : requests_) {
    if (key.second != 0) errors[key.second] += count;
  }
  for (const auto& [code, count] : errors) {
    absl::StrAppend(&out, "discern_errors_total{code=\"", GrpcCodeName(code),
                    "\"} ", count, "\n");
  }
  out +=
      "# HELP discern_stage_duration_seconds Wall time per pipeline stage.\n";
  out += "# TYPE discern_stage_duration_seconds histogram\n";
  for (const auto& [stage, h] : stages_) {
    RenderHistogram(out, "discern_stage_duration_seconds", "stage", stage,
                    h.counts, h.sum_ms, h.count);
  }
  out +=
      "# HELP discern_request_duration_seconds Receipt-to-result time per call "
      "or stream frame.\n";
  out += "# TYPE discern_request_duration_seconds histogram\n";
  for (const auto& [method, h] : latency_) {
    RenderHistogram(out, "discern_request_duration_seconds", "method", method,
                    h.counts, h.sum_ms, h.count);
  }
  absl::StrAppend(
      &out, "# HELP discern_queue_depth Frames waiting in stream queues.\n",
      "# TYPE discern_queue_depth gauge\ndiscern_queue_depth ",
      queue_depth_.load(), "\n");
  absl::StrAppend(
      &out, "# HELP discern_active_streams Open StreamAnalyze calls.\n",
      "# TYPE discern_active_streams gauge\ndiscern_active_streams ",
      active_streams_.load(), "\n");
  absl::StrAppend(
      &out,
      "# HELP discern_inflight_analyses Analyses admitted and not finished.\n",
      "# TYPE discern_inflight_analyses gauge\ndiscern_inflight_analyses ",
      inflight_.load(), "\n");
  absl::StrAppend(&out,
                  "# HELP discern_dropped_frames_total Frames dropped in "
                  "REAL_TIME streams.\n",
                  "# TYPE discern_dropped_frames_total "
                  "counter\ndiscern_dropped_frames_total ",
                  dropped_frames_.load(), "\n");
  absl::StrAppend(
      &out,
      "# HELP discern_rejected_total Calls refused at the admission limit.\n",
      "# TYPE discern_rejected_total counter\ndiscern_rejected_total ",
      rejected_.load(), "\n");
  absl::StrAppend(&out, "# HELP discern_models Registered object models.\n",
                  "# TYPE discern_models gauge\n", "discern_models ",
                  model_count_ ? model_count_() : 0, "\n");
  if (store_revision_) {
    absl::StrAppend(
        &out,
        "# HELP discern_model_store_revision The model store revision this "
        "replica's recognizer has applied.\n",
        "# TYPE discern_model_store_revision gauge\n",
        "discern_model_store_revision ", store_revision_(), "\n");
  }
  if (store_up_.load() >= 0) {
    absl::StrAppend(
        &out,
        "# HELP discern_model_store_up 1 when the model store answered the "
        "watcher's last check, else 0.\n",
        "# TYPE discern_model_store_up gauge\ndiscern_model_store_up ",
        store_up_.load(), "\n");
    absl::StrAppend(
        &out,
        "# HELP discern_model_store_syncs_total Syncs of the recognizer with "
        "the model store, by result.\n",
        "# TYPE discern_model_store_syncs_total counter\n",
        "discern_model_store_syncs_total{result=\"ok\"} ", store_syncs_.load(),
        "\n", "discern_model_store_syncs_total{result=\"error\"} ",
        store_sync_errors_.load(), "\n");
    absl::StrAppend(
        &out,
        "# HELP discern_model_store_changes_total Changes made by other "
        "processes (or restored backups) applied to the recognizer.\n",
        "# TYPE discern_model_store_changes_total counter\n",
        "discern_model_store_changes_total{change=\"added\"} ",
        store_added_.load(), "\n",
        "discern_model_store_changes_total{change=\"removed\"} ",
        store_removed_.load(), "\n",
        "discern_model_store_changes_total{change=\"renamed\"} ",
        store_renamed_.load(), "\n");
  }
  return out;
}

}  // namespace discern::server
