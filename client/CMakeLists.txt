# Client library and command-line tools. Depends on the API (proto, health) only.
add_library(afford_client STATIC affordance_client.cc cli_args.cc mesh_manifest.cc)
add_library(afford::client ALIAS afford_client)
target_include_directories(afford_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_client PUBLIC afford::proto gRPC::grpc++ PRIVATE afford_health_proto
                      absl::status afford_warnings)

add_executable(affordctl affordctl.cc affordctl_common.cc affordctl_learning.cc affordctl_parts.cc
               affordctl_annotate.cc frame_files.cc)
# OpenCV decodes pictures (interactive labelling, label PNGs, overlays); PCL reads PCD frames;
# Eigen turns poses (annotation step moves); geometry bakes an OBJ's material colours.
target_link_libraries(affordctl PRIVATE afford::client afford::frames afford::geometry nlohmann_json::nlohmann_json ${OpenCV_LIBS}
                      ${PCL_LIBRARIES} Eigen3::Eigen afford_warnings)
target_include_directories(affordctl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(affordctl PRIVATE ${PCL_DEFINITIONS})

# The robot-side CLI. PCL reads organised PCD clouds (only in frame_files.cc), OpenCV images.
add_executable(afford afford.cc affordctl_common.cc frame_files.cc)
target_link_libraries(afford PRIVATE afford::client afford::frames nlohmann_json::nlohmann_json ${OpenCV_LIBS}
                      ${PCL_LIBRARIES} afford_warnings)
target_include_directories(afford SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(afford PRIVATE ${PCL_DEFINITIONS})

add_subdirectory(python)
