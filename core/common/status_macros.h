// File: core/common/status_macros.h
//
// Status plumbing for the Abseil of Debian 12 (20220623), which has no status macros of its own. The DISCERN_
// prefix avoids clashes with later ABSL_ macros. Prefer plain `if (!s.ok()) return s;` where it is as short.
//
//   DISCERN_RETURN_IF_ERROR(Validate(options));
//   DISCERN_ASSIGN_OR_RETURN(PointCloud cloud, RangeInColorFrame(frame));

#ifndef DISCERN_CORE_COMMON_STATUS_MACROS_H_
#define DISCERN_CORE_COMMON_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define DISCERN_STATUS_CONCAT_INNER_(x, y) x##y
#define DISCERN_STATUS_CONCAT_(x, y) DISCERN_STATUS_CONCAT_INNER_(x, y)

// Returns from the enclosing function with the status of `expr` when it is not OK.
#define DISCERN_RETURN_IF_ERROR(expr)                  \
  do {                                                 \
    const ::absl::Status discern_status_ = (expr);     \
    if (!discern_status_.ok()) return discern_status_; \
  } while (false)

// Evaluates `rexpr` (an absl::StatusOr<T>); on error returns its status, otherwise moves the value into `lhs`,
// which may be a declaration (`Foo foo`) or an existing variable.
#define DISCERN_ASSIGN_OR_RETURN(lhs, rexpr) \
  DISCERN_ASSIGN_OR_RETURN_IMPL_(DISCERN_STATUS_CONCAT_(discern_statusor_, __LINE__), lhs, rexpr)

#define DISCERN_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, rexpr) \
  auto statusor = (rexpr);                                   \
  if (!statusor.ok()) return std::move(statusor).status();   \
  lhs = std::move(statusor).value()

#endif  // DISCERN_CORE_COMMON_STATUS_MACROS_H_
