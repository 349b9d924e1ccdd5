// ThreadSanitizer support for scripts/sanitize.sh tsan (docs/hardening.md).
//
// discern locks with absl::Mutex, but Debian's Abseil is a shared library
// built without ThreadSanitizer: its lock and unlock are atomics and futex
// calls TSan never sees, so every access guarded by an absl::Mutex in the
// instrumented code would be reported as a race. The TSan build therefore
// links this file with -Wl,--wrap=<symbol> for each Mutex / CondVar entry
// point below: the program's calls reach __wrap_<symbol>, which calls the real
// function (__real_<symbol>) and tells TSan what it did (__tsan_acquire after
// taking the mutex, __tsan_release before giving it up; a CondVar wait or an
// Await gives it up and takes it again). The symbols are those of Debian 12's
// Abseil (inline namespace debian3); a different Abseil makes the link fail
// with the missing __real_ name, not pass silently.

#include <sanitizer/tsan_interface.h>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"

using absl::Condition;
using absl::CondVar;
using absl::Duration;
using absl::Mutex;
using absl::Notification;
using absl::Time;

// A Condition is evaluated inside the Lock/Await call, with the mutex taken
// internally, and a false one is followed by an internal unlock: the wrapped
// condition tells TSan of both (acquire before, release after evaluating).
struct AcquiringCondition {
  Mutex* mu;
  const Condition* condition;
};
static bool EvalAcquired(void* arg) {
  const auto* c = static_cast<const AcquiringCondition*>(arg);
  __tsan_acquire(c->mu);
  const bool result = c->condition->Eval();
  __tsan_release(c->mu);
  return result;
}

extern "C" {

#define LOCK_VOID(sym)           \
  void __real_##sym(Mutex* mu);  \
  void __wrap_##sym(Mutex* mu) { \
    __real_##sym(mu);            \
    __tsan_acquire(mu);          \
  }
#define UNLOCK_VOID(sym)         \
  void __real_##sym(Mutex* mu);  \
  void __wrap_##sym(Mutex* mu) { \
    __tsan_release(mu);          \
    __real_##sym(mu);            \
  }
#define TRYLOCK(sym)                  \
  bool __real_##sym(Mutex* mu);       \
  bool __wrap_##sym(Mutex* mu) {      \
    const bool ok = __real_##sym(mu); \
    if (ok) __tsan_acquire(mu);       \
    return ok;                        \
  }
LOCK_VOID(_ZN4absl7debian35Mutex4LockEv)
LOCK_VOID(_ZN4absl7debian35Mutex10ReaderLockEv)
UNLOCK_VOID(_ZN4absl7debian35Mutex6UnlockEv)
UNLOCK_VOID(_ZN4absl7debian35Mutex12ReaderUnlockEv)
TRYLOCK(_ZN4absl7debian35Mutex7TryLockEv)
TRYLOCK(_ZN4absl7debian35Mutex13ReaderTryLockEv)

void __real__ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE(Mutex*,
                                                              const Condition&);
void __wrap__ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE(
    Mutex* mu, const Condition& c) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  __real__ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE(mu, wrapped);
  __tsan_acquire(mu);
}
void __real__ZN4absl7debian35Mutex14ReaderLockWhenERKNS0_9ConditionE(
    Mutex*, const Condition&);
void __wrap__ZN4absl7debian35Mutex14ReaderLockWhenERKNS0_9ConditionE(
    Mutex* mu, const Condition& c) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  __real__ZN4absl7debian35Mutex14ReaderLockWhenERKNS0_9ConditionE(mu, wrapped);
  __tsan_acquire(mu);
}
bool __real__ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    Mutex*, const Condition&, Duration);
bool __wrap__ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    Mutex* mu, const Condition& c, Duration d) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  const bool r =
      __real__ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE(
          mu, wrapped, d);
  __tsan_acquire(mu);
  return r;
}
bool __real__ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    Mutex*, const Condition&, Time);
bool __wrap__ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    Mutex* mu, const Condition& c, Time t) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  const bool r =
      __real__ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE(
          mu, wrapped, t);
  __tsan_acquire(mu);
  return r;
}

void __real__ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE(Mutex*,
                                                           const Condition&);
void __wrap__ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE(Mutex* mu,
                                                           const Condition& c) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  __tsan_release(mu);
  __real__ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE(mu, wrapped);
  __tsan_acquire(mu);
}
bool __real__ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    Mutex*, const Condition&, Duration);
bool __wrap__ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE(
    Mutex* mu, const Condition& c, Duration d) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  __tsan_release(mu);
  const bool r =
      __real__ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE(
          mu, wrapped, d);
  __tsan_acquire(mu);
  return r;
}
bool __real__ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    Mutex*, const Condition&, Time);
bool __wrap__ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE(
    Mutex* mu, const Condition& c, Time t) {
  AcquiringCondition ac{mu, &c};
  const Condition wrapped(&EvalAcquired, &ac);
  __tsan_release(mu);
  const bool r =
      __real__ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE(
          mu, wrapped, t);
  __tsan_acquire(mu);
  return r;
}

void __real__ZN4absl7debian37CondVar4WaitEPNS0_5MutexE(CondVar*, Mutex*);
void __wrap__ZN4absl7debian37CondVar4WaitEPNS0_5MutexE(CondVar* cv, Mutex* mu) {
  __tsan_release(mu);
  __real__ZN4absl7debian37CondVar4WaitEPNS0_5MutexE(cv, mu);
  __tsan_acquire(mu);
}
bool __real__ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE(
    CondVar*, Mutex*, Duration);
bool __wrap__ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE(
    CondVar* cv, Mutex* mu, Duration d) {
  __tsan_release(mu);
  const bool r =
      __real__ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE(
          cv, mu, d);
  __tsan_acquire(mu);
  return r;
}
bool __real__ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE(
    CondVar*, Mutex*, Time);
bool __wrap__ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE(
    CondVar* cv, Mutex* mu, Time t) {
  __tsan_release(mu);
  const bool r =
      __real__ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE(
          cv, mu, t);
  __tsan_acquire(mu);
  return r;
}

// absl::Notification: Notify and the waits are in the library too, and their
// own use of its Mutex happens there, out of reach of the wrappers above; a
// wait that finds the notification already given only loads an atomic. So
// Notify releases the Notification and a wait that saw it acquires it
// (BadInputCatalogueTest's unary callbacks set a status, Notify, and the test
// thread reads it after WaitForNotification: reported as a race without this).
// HasBeenNotified is inline (not wrapped): code that synchronises through it
// alone is still reported.
void __real__ZN4absl7debian312Notification6NotifyEv(Notification*);
void __wrap__ZN4absl7debian312Notification6NotifyEv(Notification* n) {
  __tsan_release(n);
  __real__ZN4absl7debian312Notification6NotifyEv(n);
}
void __real__ZNK4absl7debian312Notification19WaitForNotificationEv(
    const Notification*);
void __wrap__ZNK4absl7debian312Notification19WaitForNotificationEv(
    const Notification* n) {
  __real__ZNK4absl7debian312Notification19WaitForNotificationEv(n);
  __tsan_acquire(const_cast<Notification*>(n));
}
bool __real__ZNK4absl7debian312Notification30WaitForNotificationWithTimeoutENS0_8DurationE(
    const Notification*, Duration);
bool __wrap__ZNK4absl7debian312Notification30WaitForNotificationWithTimeoutENS0_8DurationE(
    const Notification* n, Duration d) {
  const bool notified =
      __real__ZNK4absl7debian312Notification30WaitForNotificationWithTimeoutENS0_8DurationE(
          n, d);
  if (notified) __tsan_acquire(const_cast<Notification*>(n));
  return notified;
}
bool __real__ZNK4absl7debian312Notification31WaitForNotificationWithDeadlineENS0_4TimeE(
    const Notification*, Time);
bool __wrap__ZNK4absl7debian312Notification31WaitForNotificationWithDeadlineENS0_4TimeE(
    const Notification* n, Time t) {
  const bool notified =
      __real__ZNK4absl7debian312Notification31WaitForNotificationWithDeadlineENS0_4TimeE(
          n, t);
  if (notified) __tsan_acquire(const_cast<Notification*>(n));
  return notified;
}

}  // extern "C"
