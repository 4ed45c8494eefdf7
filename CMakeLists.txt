cmake_minimum_required(VERSION 3.25)
project(affordance_service VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(AFFORD_BUILD_TESTS "Build the test suites" ON)
option(AFFORD_BUILD_BENCH "Build the benchmarks" ON)
set(AFFORD_SANITIZE "" CACHE STRING
    "Sanitizers to build with (-fsanitize=...): address, undefined, address,undefined or thread")
option(AFFORD_FUZZ "Build the libFuzzer targets (clang; deploy/fuzz.sh)" OFF)

include(cmake/warnings.cmake)
include(cmake/afford_library.cmake)
if(AFFORD_SANITIZE)
  add_compile_options(-fsanitize=${AFFORD_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${AFFORD_SANITIZE})
  if(AFFORD_SANITIZE MATCHES "address")
    # Eigen stops trusting malloc's 16-byte alignment under AddressSanitizer and frees with its
    # own scheme, while Debian's PCL (not instrumented) allocates with plain malloc: PCL's
    # clouds freed here would be freed wrongly. ASan's malloc aligns to 16 bytes as glibc's.
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endif()
if(AFFORD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for libFuzzer, in every library
endif()

# The service renders with its own code: VTK is not needed, and Debian's VTK config breaks on
# a missing MPI target (pitfalls.md).
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(absl CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs ml calib3d surface_matching aruco)
find_package(assimp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(nlohmann_json 3 REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(toml11 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(QHULL REQUIRED IMPORTED_TARGET qhull_r)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation
             features filters registration recognition)

add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(storage)
add_subdirectory(service)
add_subdirectory(console)
add_subdirectory(server)
add_subdirectory(client)

if(AFFORD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(AFFORD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
