#pragma once
// absl::Status <-> grpc::Status: the codes are the same numbers, by design of both.

#include <grpcpp/support/status.h>

#include <string>

#include "absl/status/status.h"

namespace afford {

inline grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

// "OK", "INVALID_ARGUMENT", ...: the names both libraries give the codes.
inline std::string StatusCodeName(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

}  // namespace afford
