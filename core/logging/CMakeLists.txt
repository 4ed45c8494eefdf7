# The service's log lines: text or JSON (one object a line) on stderr.
afford_library(logging SOURCES log.cc PRIVATE nlohmann_json::nlohmann_json)
