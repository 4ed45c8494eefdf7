#pragma once
// The service's log: one line per event on stderr, as text ("affordd: message") or, with
// SetLogFormat(kJson), as one JSON object a line with a time, a level, the message and fields.
//
//   Log() << "registered '" << name << "'";
//   Log(LogLevel::kWarning).With("method", method).With("peer", peer) << "refused";
//
// A text warning reads "affordd: WARNING: message".
// Fields are for machines (request ids, codes, durations) and appear only in JSON lines; the
// text line keeps the message alone. Never log frame data or secrets.

#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace afford {

enum class LogFormat { kText, kJson };
enum class LogLevel { kInfo, kWarning, kError };

// Process-wide; set once at start before other threads log.
void SetLogFormat(LogFormat format);
LogFormat GetLogFormat();
// "text" or "json"; false for anything else.
bool ParseLogFormat(std::string_view name, LogFormat* format);

using LogValue = std::variant<std::string, int64_t, double, bool>;

class Log {
 public:
  explicit Log(LogLevel level = LogLevel::kInfo) : level_(level) {}
  ~Log();  // writes the line (one write, so lines from threads do not interleave)
  Log(const Log&) = delete;
  Log& operator=(const Log&) = delete;

  Log& With(std::string key, std::string value);
  Log& With(std::string key, const char* value) { return With(std::move(key), std::string(value)); }
  Log& With(std::string key, int64_t value);
  Log& With(std::string key, int value) { return With(std::move(key), int64_t{value}); }
  Log& With(std::string key, double value);
  Log& With(std::string key, bool value);

  template <typename T>
  Log& operator<<(const T& part) {
    message_ << part;
    return *this;
  }

 private:
  LogLevel level_;
  std::ostringstream message_;
  std::vector<std::pair<std::string, LogValue>> fields_;
};

// The time now as ISO 8601 UTC, "2026-12-23T18:29:00Z" (with milliseconds: ".684Z").
std::string UtcIso8601Now(bool with_milliseconds = false);

// The JSON line of an event (without the newline), for tests and for Log itself.
std::string JsonLogLine(LogLevel level, const std::string& message,
                        const std::vector<std::pair<std::string, LogValue>>& fields);

}  // namespace afford
