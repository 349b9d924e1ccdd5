// File: server/metrics.h
//
// The service's counters, gauges and latency histograms, rendered in the
// Prometheus text exposition format (served over HTTP on its own port by
// server.cc). Thread-safe.
//
//   metrics.CountRequest("Analyze", grpc::StatusCode::OK);
//   metrics.ObserveStage("structure_discovery", 41.5);
//   std::string text = metrics.RenderPrometheus();

#ifndef DISCERN_SERVER_METRICS_H_
#define DISCERN_SERVER_METRICS_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace discern::server {

class Metrics {
 public:
  Metrics();

  // One finished call or stream frame of `method` with gRPC status `code` (0 =
  // OK).
  void CountRequest(const std::string& method, int code);
  // Wall time of a stage ("decode", "structure_discovery", "recognition",
  // "total", ...), milliseconds.
  void ObserveStage(const std::string& stage, double ms);
  // End-to-end time of one call or stream frame, from receipt to result,
  // milliseconds.
  void ObserveLatency(const std::string& method, double ms);
  void AddDroppedFrames(int64_t count);
  void AddQueueDepth(int64_t delta);  // frames waiting in all stream queues
  void AddActiveStreams(int64_t delta);
  void AddInflight(int64_t delta);  // analyses admitted and not finished
  void CountRejected();             // admissions refused (RESOURCE_EXHAUSTED)
  // Where the model count comes from (the recognizer), read at render time.
  void SetModelCountSource(std::function<int()> source);
  // The model store watcher (server/model_sync.h): the store revision the
  // recognizer holds (read at render time), whether the store answered the
  // last check, and the syncs and changes it applied.
  void SetStoreRevisionSource(std::function<int64_t()> source);
  void SetStoreUp(bool up) { store_up_ = up ? 1 : 0; }
  void CountStoreSync(bool ok) { ++(ok ? store_syncs_ : store_sync_errors_); }
  void CountStoreChanges(int64_t added, int64_t removed, int64_t renamed);

  int64_t queue_depth() const { return queue_depth_.load(); }
  int64_t inflight() const { return inflight_.load(); }
  int64_t dropped_frames() const { return dropped_frames_.load(); }
  int64_t RequestCount(const std::string& method, int code) const;

  std::string RenderPrometheus() const;

  // Histogram bucket upper bounds, milliseconds.
  static const std::vector<double>& BucketsMs();

 private:
  struct Histogram {
    std::vector<uint64_t> counts;  // per bucket (non-cumulative), plus +Inf
    double sum_ms = 0.0;
    uint64_t count = 0;
  };
  void Observe(std::map<std::string, Histogram>& family, const std::string& key,
               double ms) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable absl::Mutex mu_;
  std::map<std::pair<std::string, int>, int64_t> requests_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Histogram> stages_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Histogram> latency_ ABSL_GUARDED_BY(mu_);
  std::function<int()> model_count_ ABSL_GUARDED_BY(mu_);
  std::function<int64_t()> store_revision_ ABSL_GUARDED_BY(mu_);
  std::atomic<int> store_up_{-1};  // -1: no watcher
  std::atomic<int64_t> store_syncs_{0};
  std::atomic<int64_t> store_sync_errors_{0};
  std::atomic<int64_t> store_added_{0};
  std::atomic<int64_t> store_removed_{0};
  std::atomic<int64_t> store_renamed_{0};
  std::atomic<int64_t> dropped_frames_{0};
  std::atomic<int64_t> queue_depth_{0};
  std::atomic<int64_t> active_streams_{0};
  std::atomic<int64_t> inflight_{0};
  std::atomic<int64_t> rejected_{0};
};

}  // namespace discern::server

#endif  // DISCERN_SERVER_METRICS_H_
