#include "server/config.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/status_macros.h"
#include "core/logging/log.h"
#include "toml.hpp"

namespace afford {
namespace {

absl::Status SetKey(const std::string& key, const std::string& value, ServerConfig& config) {
  auto parse_int = [&](int64_t& out) -> absl::Status {
    if (!absl::SimpleAtoi(value, &out) || out < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", key, "' needs a non-negative integer; got '", value, "'"));
    }
    return absl::OkStatus();
  };
  if (key == "listen") {
    if (value.find(':') == std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("listen address '", value, "' is not HOST:PORT (e.g. 127.0.0.1:0)"));
    }
    config.listen = value;
  } else if (key == "db") {
    config.db_path = value;
  } else if (key == "demo_models" || key == "client_cert_roles" || key == "allow_insecure_remote") {
    bool& flag = key == "demo_models"         ? config.demo_models
                 : key == "client_cert_roles" ? config.client_cert_roles
                                              : config.allow_insecure_remote;
    if (!absl::SimpleAtob(value, &flag)) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", key, "' needs true or false; got '", value, "'"));
    }
  } else if (key == "tokens") {
    config.tokens_path = value;
  } else if (key == "tls_cert") {
    config.tls_cert_path = value;
  } else if (key == "tls_key") {
    config.tls_key_path = value;
  } else if (key == "tls_client_ca") {
    config.tls_client_ca_path = value;
  } else if (key == "replica_of") {
    if (!value.empty() && value.rfind(':') == std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("replica_of '", value, "' is not the writer's HOST:PORT"));
    }
    config.replica_of = value;
  } else if (key == "snapshots") {
    config.snapshots_dir = value;
  } else if (key == "publish_snapshots") {
    config.publish_snapshots = value;
  } else if (key == "replica_token_file") {
    config.replica_token_file = value;
  } else if (key == "replica_tls_ca") {
    config.replica_tls_ca = value;
  } else if (key == "metrics") {
    if (!value.empty() && (value.rfind(':') == std::string::npos || value.rfind(':') == 0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("metrics address '", value, "' is not HOST:PORT (e.g. 127.0.0.1:0)"));
    }
    config.metrics_listen = value;
  } else if (key == "console") {
    if (!value.empty() && (value.rfind(':') == std::string::npos || value.rfind(':') == 0)) {
      return absl::InvalidArgumentError(
          absl::StrCat("console address '", value, "' is not HOST:PORT (e.g. 127.0.0.1:0)"));
    }
    config.console_listen = value;
  } else if (key == "log_format") {
    LogFormat format;
    if (!ParseLogFormat(value, &format)) {
      return absl::InvalidArgumentError(
          absl::StrCat("'log_format' is text or json; got '", value, "'"));
    }
    config.log_format = value;
  } else if (key == "max_mesh_mb") {
    RETURN_IF_ERROR(parse_int(config.max_mesh_mb));
  } else if (key == "max_message_mb") {
    RETURN_IF_ERROR(parse_int(config.max_message_mb));
  } else if (key == "max_faces" || key == "max_vertices") {
    RETURN_IF_ERROR(parse_int(key == "max_faces" ? config.max_faces : config.max_vertices));
    if ((key == "max_faces" ? config.max_faces : config.max_vertices) < 4) {
      return absl::InvalidArgumentError(absl::StrCat("'", key, "' must be at least 4"));
    }
  } else if (key == "analysis_memory_mb") {
    RETURN_IF_ERROR(parse_int(config.analysis_memory_mb));
  } else if (key == "analysis_timeout_s") {
    RETURN_IF_ERROR(parse_int(config.analysis_timeout_s));
  } else if (key == "shutdown_grace_s") {
    int64_t v = 0;
    RETURN_IF_ERROR(parse_int(v));
    config.shutdown_grace_s = static_cast<int>(v);
  } else if (key == "frames_in_work" || key == "frames_queued" || key == "keepalive_s") {
    int64_t v = 0;
    if (key == "frames_queued" && value == "-1") {
      v = -1;  // the default: twice frames_in_work
    } else {
      RETURN_IF_ERROR(parse_int(v));
    }
    const int clamped = static_cast<int>(std::min<int64_t>(v, 1 << 20));
    (key == "frames_in_work"  ? config.frames_in_work
     : key == "frames_queued" ? config.frames_queued
                              : config.keepalive_s) = clamped;
  } else if (key == "view_threads") {
    int64_t v = 0;
    RETURN_IF_ERROR(parse_int(v));
    if (v > 64) return absl::InvalidArgumentError("'view_threads' is at most 64");
    config.view_threads = static_cast<int>(v);
  } else if (key == "fill_voxels") {
    int64_t v = 0;
    RETURN_IF_ERROR(parse_int(v));
    config.evidence.voxels_along_longest = static_cast<int>(std::min<int64_t>(v, 1 << 20));
  } else if (key == "fill_small_object_mm" || key == "fill_min_liquid_depth_mm") {
    double mm = 0;
    if (!absl::SimpleAtod(value, &mm)) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", key, "' needs a length in millimetres; got '", value, "'"));
    }
    (key == "fill_small_object_mm" ? config.evidence.small_object_diameter_m
                                   : config.evidence.min_liquid_depth_m) = mm / 1000;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unknown setting '", key, "'"));
  }
  if (key.rfind("fill_", 0) == 0) {
    if (absl::Status s = ValidateEvidenceOptions(config.evidence); !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", key, "' = ", value, " refused: ", s.message()));
    }
  }
  return absl::OkStatus();
}

// The file format before TOML: "key = value" lines, strings unquoted. Still read, with a
// warning, so that configs written for earlier versions keep working.
absl::Status ApplyKeyValueLines(const std::string& text, ServerConfig& config) {
  int line_number = 0;
  for (absl::string_view raw : absl::StrSplit(text, '\n')) {
    ++line_number;
    std::string line(raw.substr(0, raw.find('#')));
    absl::StripAsciiWhitespace(&line);
    if (line.empty()) continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("config line ", line_number, " '", line, "' is not 'key = value'"));
    }
    std::string key = line.substr(0, eq), value = line.substr(eq + 1);
    absl::StripAsciiWhitespace(&key);
    absl::StripAsciiWhitespace(&value);
    if (!value.empty() && (value[0] == '"' || value[0] == '\'' || value[0] == '[')) {
      return absl::InvalidArgumentError(
          absl::StrCat("config line ", line_number, ": a TOML value, but the file is not TOML"));
    }
    absl::Status s = SetKey(key, value, config);
    if (!s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("config line ", line_number, ": ", s.message()));
    }
  }
  return absl::OkStatus();
}

// A TOML value as the text SetKey parses; tables and arrays are not settings.
std::optional<std::string> ScalarText(const toml::value& value) {
  if (value.is_string()) return value.as_string().str;
  if (value.is_integer()) return std::to_string(value.as_integer());
  if (value.is_boolean()) return value.as_boolean() ? "true" : "false";
  if (value.is_floating()) {
    std::ostringstream text;
    text.precision(17);
    text << value.as_floating();
    return text.str();
  }
  return std::nullopt;
}

// The first line of toml11's message, without its "[error] " prefix.
std::string TomlReason(const std::string& what) {
  std::string reason = what.substr(0, what.find('\n'));
  if (absl::StartsWith(reason, "[error] ")) reason = reason.substr(8);
  return reason;
}

}  // namespace

std::string DefaultDatabasePath() {
  if (const char* env = std::getenv("AFFORDD_DB"); env && *env) return env;
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg && *xdg) {
    return absl::StrCat(xdg, "/affordd/models.db");
  }
  const char* home = std::getenv("HOME");
  return absl::StrCat(home && *home ? home : ".", "/.local/share/affordd/models.db");
}

const std::vector<std::string>& ConfigKeys() {
  static const std::vector<std::string> kKeys = {
      "listen", "db", "demo_models", "view_threads", "shutdown_grace_s",
      // bounds
      "max_mesh_mb", "max_message_mb", "max_faces", "max_vertices", "analysis_memory_mb",
      "analysis_timeout_s", "frames_in_work", "frames_queued", "keepalive_s",
      // computed affordance evidence
      "fill_voxels", "fill_small_object_mm", "fill_min_liquid_depth_mm",
      // access
      "tokens", "tls_cert", "tls_key", "tls_client_ca", "client_cert_roles",
      "allow_insecure_remote",
      // observability
      "metrics", "log_format",
      // operator console
      "console",
      // read replicas
      "replica_of", "snapshots", "publish_snapshots", "replica_token_file", "replica_tls_ca"};
  return kKeys;
}

absl::Status ApplyConfigText(const std::string& text, ServerConfig& config) {
  toml::value document;
  try {
    std::istringstream in(text);
    document = toml::parse(in, "config");
  } catch (const toml::exception& e) {
    // Not TOML: perhaps a config of the older "key = value" format.
    ServerConfig legacy = config;
    if (ApplyKeyValueLines(text, legacy).ok()) {
      legacy.warnings.push_back(
          "the config file is not TOML; read as the older 'key = value' format (quote strings "
          "to make it TOML: db = \"/var/lib/affordd/models.db\")");
      config = std::move(legacy);
      return absl::OkStatus();
    }
    return absl::InvalidArgumentError(
        absl::StrCat("config line ", e.location().line(), ": not TOML: ", TomlReason(e.what())));
  }
  if (!document.is_table())
    return absl::InvalidArgumentError("the config file is not a TOML table");
  // In file order, so that the first bad line is the one named.
  std::vector<std::pair<size_t, std::string>> keys;
  for (const auto& [key, value] : document.as_table())
    keys.emplace_back(value.location().line(), key);
  std::sort(keys.begin(), keys.end());
  for (const auto& [line, key] : keys) {
    const toml::value& value = document.as_table().at(key);
    const std::optional<std::string> scalar = ScalarText(value);
    absl::Status s = scalar ? SetKey(key, *scalar, config)
                            : absl::InvalidArgumentError(absl::StrCat(
                                  "'", key, "' needs a single value, not a table or an array"));
    if (!s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("config line ", line, ": ", s.message()));
    }
  }
  return absl::OkStatus();
}

const char* ServerUsage() {
  return "usage: affordd [--config FILE] [--listen HOST:PORT] [--db PATH]\n"
         "               [--demo-models | --no-demo-models] [--max-mesh-mb N]\n"
         "               [--max-message-mb N] [--shutdown-grace-s N] [--view-threads N]\n"
         "               [--max-faces N] [--max-vertices N] [--analysis-memory-mb N]\n"
         "               [--analysis-timeout-s N] [--frames-in-work N] [--frames-queued N]\n"
         "               [--keepalive-s N]\n"
         "               [--fill-voxels N] [--fill-small-object-mm X]\n"
         "               [--fill-min-liquid-depth-mm X] [--tokens FILE]\n"
         "               [--tls-cert FILE --tls-key FILE [--tls-client-ca FILE]\n"
         "                [--client-cert-roles]] [--allow-insecure-remote]\n"
         "               [--metrics HOST:PORT] [--log-format text|json] [--console HOST:PORT]\n"
         "               [--replica-of HOST:PORT | --snapshots DIR] [--publish-snapshots DIR]\n"
         "  --listen   address to serve on (default 127.0.0.1:50051; port 0 picks a free one,\n"
         "             printed on the first line of output)\n"
         "  --db       SQLite model database (default $AFFORDD_DB, else\n"
         "             $XDG_DATA_HOME/affordd/models.db, else ~/.local/share/affordd/models.db)\n"
         "  --no-demo-models  do not seed the procedural demo models into a new database\n"
         "  --view-threads    threads that render recognition views of new models in the\n"
         "             background (default 2; 0: no views, Recognize finds nothing)\n"
         "  --fill-voxels N   resolution of the computed affordance evidence: voxels along a\n"
         "             model's longest side (default 64, 8 to 256)\n"
         "  --fill-small-object-mm X  the ball that must stay in a container (default 20)\n"
         "  --fill-min-liquid-depth-mm X  the least depth of held water (default 20)\n"
         "  --max-faces N     largest mesh accepted, in triangles (default 2000000);\n"
         "  --max-vertices N  and in vertices as the file gives them (default 6000000)\n"
         "  --analysis-memory-mb N  memory limit of the child process that parses and\n"
         "             measures an uploaded mesh (default 4096)\n"
         "  --analysis-timeout-s N  its time limit (default 300)\n"
         "  --frames-in-work N  frames recognised at once (default: the cores)\n"
         "  --frames-queued N  frames waiting for a slot (default twice frames-in-work);\n"
         "             beyond both a frame is RESOURCE_EXHAUSTED with a retry hint\n"
         "  --keepalive-s N   ping idle connections every N s, drop them after N/2 s more\n"
         "             without an answer (default 20; 0: never)\n"
         "  --tokens FILE     bearer tokens, lines 'admin SHA256HEX' or 'robot SHA256HEX' (the\n"
         "             SHA-256 of each token); callers without one are UNAUTHENTICATED\n"
         "  --tls-cert FILE --tls-key FILE  serve TLS with this PEM certificate chain and key\n"
         "  --tls-client-ca FILE  mutual TLS: clients need a certificate this CA signed\n"
         "  --client-cert-roles   the client certificate's OU (admin or robot) is its role\n"
         "  --allow-insecure-remote  listen beyond loopback without tokens or client\n"
         "             certificates (refused otherwise)\n"
         "  --metrics HOST:PORT  serve Prometheus metrics at http://HOST:PORT/metrics (port 0\n"
         "             picks one; the second line of output says which)\n"
         "  --log-format text|json  stderr lines as text (default) or one JSON object a\n"
         "             line, with one line per call (request id, method, peer, code,\n"
         "             duration)\n"
         "  --console HOST:PORT  serve the operator console, a web page, at\n"
         "             http://HOST:PORT/ (port 0 picks one; a line of output says which)\n"
         "  --replica-of HOST:PORT  serve as a read replica of that writer: recognition and\n"
         "             reads from its newest database snapshot (a local copy next to --db);\n"
         "             calls that write are FAILED_PRECONDITION naming the writer\n"
         "  --snapshots DIR   the same, from the snapshots a writer publishes to DIR\n"
         "  --publish-snapshots DIR  a writer: publish each change to DIR for replicas\n"
         "  --replica-token-file FILE  a replica's bearer token for the writer\n"
         "  --replica-tls-ca FILE  the CA of the writer's TLS certificate\n";
}

absl::Status ApplyEnvironment(const std::vector<std::string>& environment, ServerConfig& config) {
  for (const std::string& entry : environment) {
    if (!absl::StartsWith(entry, "AFFORDD_")) continue;
    const size_t eq = entry.find('=');
    if (eq == std::string::npos) continue;
    const std::string name = entry.substr(0, eq);
    const std::string key = absl::AsciiStrToLower(name.substr(8));
    absl::Status s = SetKey(key, entry.substr(eq + 1), config);
    if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat("$", name, ": ", s.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<ServerConfig> ParseServerFlags(const std::vector<std::string>& args) {
  std::vector<std::string> environment;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) environment.emplace_back(*e);
  return ParseServerFlags(args, environment);
}

absl::StatusOr<ServerConfig> ParseServerFlags(const std::vector<std::string>& args,
                                              const std::vector<std::string>& environment) {
  ServerConfig config;
  // The config file first, so that flags override it.
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--config") {
      if (i + 1 >= args.size()) return absl::InvalidArgumentError("--config needs a FILE");
      std::ifstream in(args[i + 1]);
      if (!in)
        return absl::InvalidArgumentError(absl::StrCat("cannot read config '", args[i + 1], "'"));
      std::stringstream text;
      text << in.rdbuf();
      RETURN_IF_ERROR(ApplyConfigText(text.str(), config));
    }
  }
  // Then the environment ($AFFORDD_LISTEN, $AFFORDD_DB, ...), then the flags.
  RETURN_IF_ERROR(ApplyEnvironment(environment, config));
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    if (flag == "--help" || flag == "-h") return absl::CancelledError(ServerUsage());
    if (flag == "--demo-models") {
      config.demo_models = true;
      continue;
    }
    if (flag == "--no-demo-models") {
      config.demo_models = false;
      continue;
    }
    if (flag == "--client-cert-roles" || flag == "--allow-insecure-remote") {
      (flag == "--client-cert-roles" ? config.client_cert_roles : config.allow_insecure_remote) =
          true;
      continue;
    }
    std::string value;
    const size_t eq = flag.find('=');
    if (eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    } else {
      if (i + 1 >= args.size())
        return absl::InvalidArgumentError(absl::StrCat(flag, " needs a value"));
      value = args[++i];
    }
    if (flag == "--config") continue;
    if (flag.rfind("--", 0) != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("unexpected argument '", flag, "'\n", ServerUsage()));
    }
    std::string key = flag.substr(2);
    for (char& c : key)
      if (c == '-') c = '_';
    absl::Status s = SetKey(key, value, config);
    if (!s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(s.message(), "\n", ServerUsage()));
    }
  }
  if (config.db_path.empty()) config.db_path = DefaultDatabasePath();
  if (config.tls_cert_path.empty() != config.tls_key_path.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together: give both or neither");
  }
  if (!config.tls_client_ca_path.empty() && config.tls_cert_path.empty()) {
    return absl::InvalidArgumentError(
        "--tls-client-ca needs TLS: give the server's --tls-cert and --tls-key too");
  }
  if (!config.replica_of.empty() && !config.snapshots_dir.empty()) {
    return absl::InvalidArgumentError(
        "--replica-of and --snapshots are two ways to follow a writer: give one");
  }
  if (config.replica() && !config.publish_snapshots.empty()) {
    return absl::InvalidArgumentError(
        "--publish-snapshots is for a writer; a replica (--replica-of, --snapshots) only reads");
  }
  if (!config.replica() && (!config.replica_token_file.empty() || !config.replica_tls_ca.empty())) {
    return absl::InvalidArgumentError(
        "--replica-token-file and --replica-tls-ca are for a replica: give --replica-of too");
  }
  if (config.client_cert_roles && config.tls_client_ca_path.empty()) {
    return absl::InvalidArgumentError(
        "--client-cert-roles needs client certificates: give --tls-client-ca");
  }
  return config;
}

}  // namespace afford
