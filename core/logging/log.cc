#include "core/logging/log.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>

#include "nlohmann/json.hpp"

namespace afford {
namespace {

std::atomic<LogFormat> g_format{LogFormat::kText};

const char* LevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kError:
      return "error";
  }
  return "info";
}

void WriteAll(const std::string& line) {
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(STDERR_FILENO, line.data() + done, line.size() - done);
    if (n <= 0) return;  // stderr closed: nothing more to do
    done += static_cast<size_t>(n);
  }
}

}  // namespace

std::string UtcIso8601Now(bool with_milliseconds) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const int ms = static_cast<int>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[64];
  std::snprintf(text, sizeof(text), "%04d-%02d-%02dT%02d:%02d:%02d", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec);
  std::string out = text;
  if (with_milliseconds) {
    std::snprintf(text, sizeof(text), ".%03d", ms);
    out += text;
  }
  return out + "Z";
}

void SetLogFormat(LogFormat format) { g_format = format; }
LogFormat GetLogFormat() { return g_format; }

bool ParseLogFormat(std::string_view name, LogFormat* format) {
  if (name == "text") {
    *format = LogFormat::kText;
  } else if (name == "json") {
    *format = LogFormat::kJson;
  } else {
    return false;
  }
  return true;
}

std::string JsonLogLine(LogLevel level, const std::string& message,
                        const std::vector<std::pair<std::string, LogValue>>& fields) {
  nlohmann::ordered_json line;
  line["time"] = UtcIso8601Now(true);
  line["level"] = LevelName(level);
  line["message"] = message;
  for (const auto& [key, value] : fields) {
    std::visit([&line, &key = key](const auto& v) { line[key] = v; }, value);
  }
  // Messages quote file names and client input: invalid UTF-8 is replaced, not thrown on.
  return line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

Log& Log::With(std::string key, std::string value) {
  fields_.emplace_back(std::move(key), std::move(value));
  return *this;
}
Log& Log::With(std::string key, int64_t value) {
  fields_.emplace_back(std::move(key), value);
  return *this;
}
Log& Log::With(std::string key, double value) {
  fields_.emplace_back(std::move(key), value);
  return *this;
}
Log& Log::With(std::string key, bool value) {
  fields_.emplace_back(std::move(key), value);
  return *this;
}

Log::~Log() {
  std::string message = message_.str();
  while (!message.empty() && message.back() == '\n') message.pop_back();
  if (g_format == LogFormat::kJson) {
    WriteAll(JsonLogLine(level_, message, fields_) + "\n");
  } else {
    WriteAll(std::string("affordd: ") + (level_ == LogLevel::kWarning ? "WARNING: " : "") +
             message + "\n");
  }
}

}  // namespace afford
