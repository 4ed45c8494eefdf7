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
# reflection can describe it. protoc is called directly: protobuf_generate mis-derives output
# paths for a .proto outside the source tree.
set(HEALTH_PROTO_DIR /usr/share/grpc-proto)
set(HEALTH_OUT ${PROTO_OUT}/grpc/health/v1)
add_custom_command(
  OUTPUT ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.pb.h
         ${HEALTH_OUT}/health.grpc.pb.cc ${HEALTH_OUT}/health.grpc.pb.h
  COMMAND protobuf::protoc --cpp_out=${PROTO_OUT} --grpc_out=${PROTO_OUT}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> -I${HEALTH_PROTO_DIR}
          ${HEALTH_PROTO_DIR}/grpc/health/v1/health.proto
  DEPENDS ${HEALTH_PROTO_DIR}/grpc/health/v1/health.proto
  COMMENT "Generating grpc.health.v1 messages")
add_library(afford_health_proto STATIC ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.grpc.pb.cc)
target_link_libraries(afford_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(afford_health_proto PUBLIC ${PROTO_OUT})
