add_library(afford_proto STATIC affordance/v1/affordance.proto)
add_library(afford::proto ALIAS afford_proto)
target_link_libraries(afford_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(afford_proto PUBLIC ${PROTO_OUT})
protobuf_generate(TARGET afford_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${PROTO_OUT})
protobuf_generate(TARGET afford_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${PROTO_OUT})

# Standard health checking (grpc.health.v1), generated from Debian's grpc-proto so that
# reflection can describe it.
set(HEALTH_PROTO_DIR /usr/share/grpc-proto)
add_library(afford_health_proto STATIC ${HEALTH_PROTO_DIR}/grpc/health/v1/health.proto)
target_link_libraries(afford_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(afford_health_proto PUBLIC ${PROTO_OUT})
protobuf_generate(TARGET afford_health_proto LANGUAGE cpp
  IMPORT_DIRS ${HEALTH_PROTO_DIR} PROTOC_OUT_DIR ${PROTO_OUT})
protobuf_generate(TARGET afford_health_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${HEALTH_PROTO_DIR} PROTOC_OUT_DIR ${PROTO_OUT})
