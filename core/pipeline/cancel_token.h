// File: core/pipeline/cancel_token.h
//
// Cooperative cancellation for long analyses: a flag another thread may set and
// an optional deadline. The pipeline checks it between stages and returns its
// status, so that a cancelled or expired call stops working.
//
//   CancelToken token(absl::Now() + absl::Milliseconds(500));
//   std::thread t([&] { ... token.Cancel(); });
//   DISCERN_RETURN_IF_ERROR(token.Check());   // kCancelled / kDeadlineExceeded

#ifndef DISCERN_CORE_PIPELINE_CANCEL_TOKEN_H_
#define DISCERN_CORE_PIPELINE_CANCEL_TOKEN_H_

#include <atomic>
#include <string>

#include "absl/status/status.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace discern::pipeline {

class CancelToken {
 public:
  CancelToken() = default;
  explicit CancelToken(absl::Time deadline) : deadline_(deadline) {}

  CancelToken(const CancelToken&) = delete;
  CancelToken& operator=(const CancelToken&) = delete;

  // Thread-safe; may be called any number of times.
  void Cancel() { cancelled_.store(true, std::memory_order_release); }
  bool cancelled() const { return cancelled_.load(std::memory_order_acquire); }
  absl::Time deadline() const { return deadline_; }

  // OK while neither cancelled nor past the deadline; kCancelled when Cancel()
  // was called (checked first), kDeadlineExceeded when the deadline has passed.
  // `where` names the point reached, for the message.
  absl::Status Check(const char* where = "") const {
    if (cancelled())
      return absl::CancelledError(std::string("cancelled before ") + where);
    if (deadline_ != absl::InfiniteFuture() && absl::Now() >= deadline_) {
      return absl::DeadlineExceededError(
          std::string("deadline exceeded before ") + where);
    }
    return absl::OkStatus();
  }

 private:
  std::atomic<bool> cancelled_{false};
  const absl::Time deadline_ = absl::InfiniteFuture();
};

}  // namespace discern::pipeline

#endif  // DISCERN_CORE_PIPELINE_CANCEL_TOKEN_H_
