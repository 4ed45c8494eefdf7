# The Python client package: its sources (client/python/affordance) and the gRPC stubs that
# Debian's protoc and grpc_python_plugin generate, together in build/python/affordance, so that
# PYTHONPATH=build/python python3 -c 'import affordance' works after the build.
find_program(AFFORD_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(PY_OUT ${PROJECT_BINARY_DIR}/python)
set(PY_PACKAGE ${PY_OUT}/affordance)
set(PY_SOURCES __init__.py client.py frames.py ros.py types.py)
set(API_PROTO ${PROJECT_SOURCE_DIR}/proto/affordance/v1/affordance.proto)

set(outputs)
foreach(source ${PY_SOURCES})
  add_custom_command(OUTPUT ${PY_PACKAGE}/${source}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/affordance/${source}
            ${PY_PACKAGE}/${source}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/affordance/${source})
  list(APPEND outputs ${PY_PACKAGE}/${source})
endforeach()

add_custom_command(
  OUTPUT ${PY_PACKAGE}/v1/affordance_pb2.py ${PY_PACKAGE}/v1/affordance_pb2_grpc.py
         ${PY_PACKAGE}/v1/__init__.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PY_OUT}
  COMMAND protobuf::protoc -I${PROJECT_SOURCE_DIR}/proto --python_out=${PY_OUT}
          --grpc_python_out=${PY_OUT}
          --plugin=protoc-gen-grpc_python=${AFFORD_GRPC_PYTHON_PLUGIN} ${API_PROTO}
  COMMAND ${CMAKE_COMMAND} -E touch ${PY_PACKAGE}/v1/__init__.py
  DEPENDS ${API_PROTO}
  COMMENT "Generating the Python stubs of affordance.v1")
# Standard protos of Debian's grpc-proto (health checking, reflection), generated as
# affordance.<name>.<version> (their proto packages stay grpc.*): a module path grpc.health
# would hide the grpc package itself.
function(afford_python_grpc_proto name version)
  set(proto /usr/share/grpc-proto/grpc/${name}/${version}/${name}.proto)
  set(stage ${PROJECT_BINARY_DIR}/python_proto/affordance/${name}/${version})
  set(out ${PY_PACKAGE}/${name}/${version})
  add_custom_command(
    OUTPUT ${out}/${name}_pb2.py ${out}/${name}_pb2_grpc.py
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}
    COMMAND ${CMAKE_COMMAND} -E copy ${proto} ${stage}/${name}.proto
    COMMAND protobuf::protoc -I${PROJECT_BINARY_DIR}/python_proto --python_out=${PY_OUT}
            --grpc_python_out=${PY_OUT}
            --plugin=protoc-gen-grpc_python=${AFFORD_GRPC_PYTHON_PLUGIN} ${stage}/${name}.proto
    COMMAND ${CMAKE_COMMAND} -E touch ${PY_PACKAGE}/${name}/__init__.py ${out}/__init__.py
    DEPENDS ${proto}
    COMMENT "Generating the Python stubs of grpc.${name}.${version}")
  set(generated ${generated} ${out}/${name}_pb2.py PARENT_SCOPE)
endfunction()
set(generated ${PY_PACKAGE}/v1/affordance_pb2.py)
afford_python_grpc_proto(health v1)
afford_python_grpc_proto(reflection v1alpha)

add_custom_target(afford_python ALL DEPENDS ${outputs} ${generated})
