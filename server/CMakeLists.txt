# gRPC services (thin), proto <-> service conversion, config, main.
afford_library(server
  SOURCES access.cc config.cc conversions.cc services.cc
  PUBLIC afford::service afford::proto gRPC::grpc++
  PRIVATE OpenSSL::Crypto
  PRIVATE absl::strings nlohmann_json::nlohmann_json)

add_executable(affordd main.cc)
target_link_libraries(affordd PRIVATE afford::server afford_health_proto gRPC::grpc++_reflection
  afford_warnings)
