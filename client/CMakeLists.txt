# Client library and command-line tools. Depends on the API (proto) only.
add_library(afford_client STATIC affordance_client.cc cli_args.cc mesh_manifest.cc)
add_library(afford::client ALIAS afford_client)
target_include_directories(afford_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_client PUBLIC afford::proto gRPC::grpc++ PRIVATE afford_warnings)

add_executable(affordctl affordctl.cc affordctl_common.cc affordctl_learning.cc)
# OpenCV decodes the rendered pose pictures for the terminal (interactive labelling).
target_link_libraries(affordctl PRIVATE afford::client nlohmann_json::nlohmann_json ${OpenCV_LIBS}
                      afford_warnings)
