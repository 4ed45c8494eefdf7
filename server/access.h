#pragma once
// Who may call what. Two roles: a robot recognises, renders and reads models; an admin may also
// add, label, delete, retrain and roll back. A caller's role comes from a bearer token in the
// call's metadata (`authorization: Bearer TOKEN`, kept as its SHA-256 in the tokens file) or,
// as an option, from the organisational unit of a verified TLS client certificate. A server
// with neither configured is open: every caller is admin (it listens on loopback only unless
// told otherwise, see ListenRefusal).

#include <grpcpp/grpcpp.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace afford {

enum class Role { kRobot = 0, kAdmin = 1 };
const char* RoleName(Role role);

struct TokenEntry {
  Role role = Role::kRobot;
  std::array<uint8_t, 32> sha256{};
};

// Lines "admin SHA256HEX" or "robot SHA256HEX" ('#' starts a comment). INVALID_ARGUMENT naming
// the line for anything else, and for a file without a single token.
absl::StatusOr<std::vector<TokenEntry>> ParseTokens(const std::string& text);
absl::StatusOr<std::vector<TokenEntry>> LoadTokenFile(const std::string& path);

// Lower-case hex SHA-256 of `bytes`: what a tokens file holds for a token.
std::string Sha256Hex(const std::string& bytes);

// SHA-256 of bytes that come in pieces (a file streamed in chunks).
class Sha256Stream {
 public:
  Sha256Stream();
  ~Sha256Stream();
  Sha256Stream(const Sha256Stream&) = delete;
  Sha256Stream& operator=(const Sha256Stream&) = delete;
  void Update(const char* data, size_t size);
  std::string HexDigest();  // lower-case hex; ends the stream

 private:
  struct EvpContext;
  EvpContext* context_;
};

// The whole of a PEM (or any) file; INVALID_ARGUMENT naming `what` when it is unreadable or
// empty.
absl::StatusOr<std::string> ReadCredentialFile(const std::string& path, const char* what);

struct AccessOptions {
  std::vector<TokenEntry> tokens;
  // TLS client certificates are required and verified against a CA (mutual TLS).
  bool client_certificates = false;
  // The verified client certificate's OU ("admin" or "robot") gives the caller's role.
  bool roles_from_client_certificate = false;
};

class AccessPolicy {
 public:
  explicit AccessPolicy(AccessOptions options) : options_(std::move(options)) {}

  // True when no credentials are configured: every caller is admin.
  bool open() const { return options_.tokens.empty() && !options_.client_certificates; }

  // OK when the caller of `method` holds `needed` (admin holds robot too); UNAUTHENTICATED for
  // a missing or unknown token, PERMISSION_DENIED for a robot calling an admin method.
  grpc::Status Authorize(const grpc::ServerContext& context, Role needed, const char* method) const;

 private:
  AccessOptions options_;
};

// Paths of PEM files; all empty: plaintext. `client_ca` set: mutual TLS, clients must present
// a certificate that CA signed.
struct TlsFiles {
  std::string cert, key, client_ca;
};
// INVALID_ARGUMENT naming a file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const TlsFiles& files);

// Why affordd must not listen on `listen` as configured (empty: it may). A non-loopback
// address needs credentials (tokens or client certificates) unless `allow_insecure_remote`.
std::string ListenRefusal(const std::string& listen, bool has_credentials,
                          bool allow_insecure_remote);
// 127.0.0.0/8, ::1, localhost and unix sockets.
bool IsLoopbackAddress(const std::string& listen);

}  // namespace afford
