// File: core/common/cancel.h
//
// Cooperative cancellation for long analyses. A CancelToken is a flag another
// thread may set (a client's cancel, the server's shutdown) and a deadline. The
// analysis installs it on its thread with a ScopedCancel; the inner loops of
// the stages then poll CancelRequested(), and the parallel-fors of the core
// carry the token over to their worker threads, so that a cancelled or expired
// call stops within milliseconds without a token parameter on every function.
// A loop that sees CancelRequested() stops early; the stage then returns
// CheckCancel()'s status, so partial results never leave it.
//
//   CancelToken token(absl::Now() + absl::Milliseconds(500));
//   ScopedCancel scope(&token);
//   for (int i = 0; i < n; ++i) {
//     if (i % 1024 == 0 && CancelRequested()) break;
//     ...
//   }
//   DISCERN_RETURN_IF_ERROR(CheckCancel("hough"));  // kCancelled,
//   kDeadlineExceeded
//
// Without an installed token CancelRequested() is false and costs one
// thread-local load; with one, an atomic load and a clock read.

#ifndef DISCERN_CORE_COMMON_CANCEL_H_
#define DISCERN_CORE_COMMON_CANCEL_H_

#include <atomic>
#include <string>

#include "absl/status/status.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace discern {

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

  // True once Cancel() was called or the deadline has passed.
  bool Expired() const {
    if (cancelled() || expired_.load(std::memory_order_relaxed)) return true;
    if (deadline_ == absl::InfiniteFuture() || absl::Now() < deadline_)
      return false;
    expired_.store(true, std::memory_order_relaxed);
    return true;
  }

  // OK while neither cancelled nor past the deadline; kCancelled when Cancel()
  // was called (checked first), kDeadlineExceeded when the deadline has passed.
  // `where` names the point reached, for the message.
  absl::Status Check(const char* where = "") const {
    if (cancelled())
      return absl::CancelledError(std::string("cancelled in ") + where);
    if (Expired()) {
      return absl::DeadlineExceededError(std::string("deadline exceeded in ") +
                                         where);
    }
    return absl::OkStatus();
  }

 private:
  std::atomic<bool> cancelled_{false};
  mutable std::atomic<bool> expired_{false};  // the deadline was seen passed
  const absl::Time deadline_ = absl::InfiniteFuture();
};

namespace cancel_internal {
inline thread_local const CancelToken* current = nullptr;
}  // namespace cancel_internal

// The token installed on this thread, or nullptr.
inline const CancelToken* CurrentCancelToken() {
  return cancel_internal::current;
}

// Installs `token` (nullptr: none) on this thread for the scope's lifetime,
// and restores the previous one after.
class ScopedCancel {
 public:
  explicit ScopedCancel(const CancelToken* token)
      : previous_(cancel_internal::current) {
    cancel_internal::current = token;
  }
  ~ScopedCancel() { cancel_internal::current = previous_; }
  ScopedCancel(const ScopedCancel&) = delete;
  ScopedCancel& operator=(const ScopedCancel&) = delete;

 private:
  const CancelToken* previous_;
};

// True when this thread's analysis was cancelled or is past its deadline.
inline bool CancelRequested() {
  const CancelToken* token = cancel_internal::current;
  return token != nullptr && token->Expired();
}

// OK, or the installed token's kCancelled / kDeadlineExceeded naming `where`.
inline absl::Status CheckCancel(const char* where) {
  const CancelToken* token = cancel_internal::current;
  return token == nullptr ? absl::OkStatus() : token->Check(where);
}

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_CANCEL_H_
