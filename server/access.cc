#include "server/access.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <fstream>
#include <optional>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/logging/log.h"

namespace afford {
namespace {

std::array<uint8_t, 32> Sha256(const std::string& bytes) {
  std::array<uint8_t, 32> digest{};
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, EVP_sha256(), nullptr);
  return digest;
}

bool ParseHexDigest(const std::string& hex, std::array<uint8_t, 32>& out) {
  if (hex.size() != 64) return false;
  for (size_t i = 0; i < 32; ++i) {
    int byte = 0;
    for (int half = 0; half < 2; ++half) {
      const char c = absl::ascii_tolower(hex[2 * i + half]);
      int v = -1;
      if (c >= '0' && c <= '9') v = c - '0';
      if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
      if (v < 0) return false;
      byte = byte * 16 + v;
    }
    out[i] = static_cast<uint8_t>(byte);
  }
  return true;
}

// The role named by a verified client certificate's subject ("...,OU=robot,..."), if any.
std::optional<Role> RoleOfCertificate(const grpc::AuthContext& auth) {
  for (const grpc::string_ref& subject : auth.FindPropertyValues(GRPC_X509_SUBJECT_PROPERTY_NAME)) {
    for (absl::string_view field :
         absl::StrSplit(absl::string_view(subject.data(), subject.size()), ',')) {
      field = absl::StripAsciiWhitespace(field);
      if (field == "OU=admin") return Role::kAdmin;
      if (field == "OU=robot") return Role::kRobot;
    }
  }
  return std::nullopt;
}

}  // namespace

const char* RoleName(Role role) { return role == Role::kAdmin ? "admin" : "robot"; }

std::string Sha256Hex(const std::string& bytes) {
  Sha256Stream sha;
  sha.Update(bytes.data(), bytes.size());
  return sha.HexDigest();
}

struct Sha256Stream::EvpContext {
  EVP_MD_CTX* md = EVP_MD_CTX_new();
};

Sha256Stream::Sha256Stream() : context_(new EvpContext) {
  EVP_DigestInit_ex(context_->md, EVP_sha256(), nullptr);
}

Sha256Stream::~Sha256Stream() {
  EVP_MD_CTX_free(context_->md);
  delete context_;
}

void Sha256Stream::Update(const char* data, size_t size) {
  EVP_DigestUpdate(context_->md, data, size);
}

std::string Sha256Stream::HexDigest() {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(context_->md, digest, &length);
  static const char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kDigits[digest[i] >> 4];
    hex += kDigits[digest[i] & 15];
  }
  return hex;
}

absl::StatusOr<std::string> ReadCredentialFile(const std::string& path, const char* what) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty()) {
    return absl::InvalidArgumentError(absl::StrCat("cannot read the ", what, " '", path, "'"));
  }
  return text.str();
}

absl::StatusOr<std::vector<TokenEntry>> ParseTokens(const std::string& text) {
  std::vector<TokenEntry> tokens;
  int line_number = 0;
  for (absl::string_view raw : absl::StrSplit(text, '\n')) {
    ++line_number;
    const std::string line(absl::StripAsciiWhitespace(raw.substr(0, raw.find('#'))));
    if (line.empty()) continue;
    std::vector<std::string> words = absl::StrSplit(line, ' ', absl::SkipWhitespace());
    TokenEntry entry;
    const bool role_ok = !words.empty() && (words[0] == "admin" || words[0] == "robot");
    if (words.size() != 2 || !role_ok || !ParseHexDigest(words[1], entry.sha256)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "tokens line ", line_number,
          " is not 'admin SHA256HEX' or 'robot SHA256HEX' (the 64 hex digits of a token's "
          "SHA-256, e.g. from: printf %s TOKEN | sha256sum)"));
    }
    entry.role = words[0] == "admin" ? Role::kAdmin : Role::kRobot;
    tokens.push_back(entry);
  }
  if (tokens.empty()) {
    return absl::InvalidArgumentError(
        "the tokens file holds no token: an empty file would lock every caller out");
  }
  return tokens;
}

absl::StatusOr<std::vector<TokenEntry>> LoadTokenFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::InvalidArgumentError(absl::StrCat("cannot read tokens file '", path, "'"));
  std::stringstream text;
  text << in.rdbuf();
  absl::StatusOr<std::vector<TokenEntry>> tokens = ParseTokens(text.str());
  if (!tokens.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", tokens.status().message()));
  }
  return tokens;
}

grpc::Status AccessPolicy::Authorize(const grpc::ServerContext& context, Role needed,
                                     const char* method) const {
  if (open()) return grpc::Status::OK;
  std::optional<Role> role;
  const auto& metadata = context.client_metadata();
  if (auto it = metadata.find("authorization"); it != metadata.end()) {
    const std::string value(it->second.data(), it->second.size());
    constexpr absl::string_view kBearer = "Bearer ";
    const std::array<uint8_t, 32> digest =
        Sha256(absl::StartsWith(value, kBearer) ? value.substr(kBearer.size()) : value);
    for (const TokenEntry& entry : options_.tokens) {
      if (CRYPTO_memcmp(entry.sha256.data(), digest.data(), digest.size()) == 0) {
        role = entry.role;
        break;
      }
    }
    if (!role) {
      Log(LogLevel::kWarning).With("method", method).With("peer", context.peer())
          << method << " from " << context.peer() << " refused: unknown token";
      return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                          absl::StrCat(method,
                                       ": the bearer token is not one of this server's "
                                       "tokens"));
    }
  }
  if (options_.client_certificates && context.auth_context() &&
      context.auth_context()->IsPeerAuthenticated()) {
    std::optional<Role> from_certificate;
    if (options_.roles_from_client_certificate) {
      from_certificate = RoleOfCertificate(*context.auth_context());
    } else if (options_.tokens.empty()) {
      from_certificate = Role::kAdmin;  // a certificate the CA signed is the only credential
    }
    if (from_certificate && (!role || *from_certificate > *role)) role = from_certificate;
  }
  if (!role) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        absl::StrCat(method,
                                     " needs credentials: a bearer token (the CLIs read it from "
                                     "$AFFORD_TOKEN or --token-file FILE)",
                                     options_.roles_from_client_certificate
                                         ? " or a client certificate whose OU is admin or robot"
                                         : ""));
  }
  if (*role < needed) {
    Log(LogLevel::kWarning).With("method", method).With("peer", context.peer())
        << method << " from " << context.peer() << " refused: role " << RoleName(*role);
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        absl::StrCat(method, " needs the ", RoleName(needed),
                                     " role; the caller's role is ", RoleName(*role)));
  }
  return grpc::Status::OK;
}

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const TlsFiles& files) {
  if (files.cert.empty()) return grpc::InsecureServerCredentials();
  const auto read = ReadCredentialFile;
  grpc::SslServerCredentialsOptions options;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  absl::StatusOr<std::string> cert = read(files.cert, "TLS certificate");
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = read(files.key, "TLS key");
  if (!key.ok()) return key.status();
  pair.cert_chain = *std::move(cert);
  pair.private_key = *std::move(key);
  options.pem_key_cert_pairs.push_back(std::move(pair));
  if (!files.client_ca.empty()) {
    absl::StatusOr<std::string> ca = read(files.client_ca, "TLS client CA");
    if (!ca.ok()) return ca.status();
    options.pem_root_certs = *std::move(ca);
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

bool IsLoopbackAddress(const std::string& listen) {
  if (absl::StartsWith(listen, "unix:")) return true;
  std::string host = listen.substr(0, listen.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || absl::StartsWith(host, "127.");
}

std::string ListenRefusal(const std::string& listen, bool has_credentials,
                          bool allow_insecure_remote) {
  if (IsLoopbackAddress(listen) || has_credentials || allow_insecure_remote) return "";
  return absl::StrCat(
      "refusing to listen on ", listen,
      " without credentials: anyone who can reach the port could delete, replace and relabel "
      "models. Give --tokens FILE or --tls-client-ca FILE, listen on 127.0.0.1, or accept the "
      "risk with --allow-insecure-remote");
}

}  // namespace afford
