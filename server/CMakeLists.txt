# gRPC services (thin), proto <-> core conversion, config, main.
add_library(afford_server STATIC
  affordance_learner.cc
  affordance_state.cc
  annotation.cc
  config.cc
  conversions.cc
  label_images.cc
  model_meshes.cc
  model_records.cc
  recognition.cc
  registration.cc
  services.cc
  view_catalog.cc
)
add_library(afford::server ALIAS afford_server)
target_include_directories(afford_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_server
  PUBLIC afford::core afford::storage afford::proto gRPC::grpc++
  PRIVATE afford_warnings absl::strings nlohmann_json::nlohmann_json)

add_executable(affordd main.cc)
target_link_libraries(affordd PRIVATE afford::server afford_health_proto gRPC::grpc++_reflection
  afford_warnings)
