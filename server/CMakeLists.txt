# gRPC services (thin), proto <-> service conversion, config, main.
afford_library(server
  SOURCES access.cc call_observer.cc config.cc conversions.cc metrics.cc replica_follower.cc
          serving_setup.cc services.cc
  PUBLIC afford::service afford::proto afford::console gRPC::grpc++
  PRIVATE OpenSSL::Crypto prometheus-cpp::core PkgConfig::HTTPLIB toml11::toml11
  PRIVATE absl::strings nlohmann_json::nlohmann_json)

# Parses and measures one uploaded mesh in a child process with memory and time limits.
add_executable(affordd-analyse analyse_main.cc)
target_link_libraries(affordd-analyse PRIVATE afford::service afford_warnings)

add_executable(affordd main.cc)
add_dependencies(affordd affordd-analyse)
target_link_libraries(affordd PRIVATE afford::server afford_health_proto gRPC::grpc++_reflection
  afford_warnings)
