#pragma once
// Binding a cpp-httplib server to "HOST:PORT" (port 0 picks a free one; [::1]:PORT for IPv6),
// for the endpoints affordd serves beside gRPC: the console and the Prometheus metrics.

#include <string>

#include "absl/status/statusor.h"

namespace httplib {
class Server;
}

namespace afford {

// Binds `http` and returns HOST:PORT as bound. INVALID_ARGUMENT when `address` is not
// HOST:PORT (`what` names the setting in the message), UNAVAILABLE when it cannot bind there.
absl::StatusOr<std::string> BindHttp(httplib::Server& http, const std::string& address,
                                     const std::string& what);

}  // namespace afford
