#pragma once
// The two status macros that Debian's abseil (20220623) does not ship.

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define AFFORD_STATUS_CONCAT_INNER(a, b) a##b
#define AFFORD_STATUS_CONCAT(a, b) AFFORD_STATUS_CONCAT_INNER(a, b)

// Returns the status from the enclosing function when `expr` is not OK.
#define RETURN_IF_ERROR(expr)                        \
  do {                                               \
    ::absl::Status afford_status_ = (expr);          \
    if (!afford_status_.ok()) return afford_status_; \
  } while (0)

// `ASSIGN_OR_RETURN(auto x, MakeX());` unwraps a StatusOr or returns its status.
#define ASSIGN_OR_RETURN(lhs, expr) \
  ASSIGN_OR_RETURN_IMPL(AFFORD_STATUS_CONCAT(afford_statusor_, __LINE__), lhs, expr)
#define ASSIGN_OR_RETURN_IMPL(statusor, lhs, expr) \
  auto statusor = (expr);                          \
  if (!statusor.ok()) return statusor.status();    \
  lhs = std::move(statusor).value()
