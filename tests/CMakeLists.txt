include(GoogleTest)

# The tests' waits and time limits are for a plain build; a sanitizer build multiplies them
# (tests/testing/time_scale.h): AddressSanitizer ran the suite about 3 times slower here,
# ThreadSanitizer 30 to 60 times.
if(AFFORD_SANITIZE MATCHES "thread")
  set(AFFORD_TEST_TIME_SCALE 60)
elseif(AFFORD_SANITIZE)
  set(AFFORD_TEST_TIME_SCALE 4)
else()
  set(AFFORD_TEST_TIME_SCALE 1)
endif()
math(EXPR AFFORD_TEST_TIMEOUT "600 * ${AFFORD_TEST_TIME_SCALE}")

# One test executable per module (style.md).
function(afford_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE AFFORD_TEST_TIME_SCALE=${AFFORD_TEST_TIME_SCALE})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gmock GTest::gtest_main afford_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT ${AFFORD_TEST_TIMEOUT}
                       PROPERTIES TIMEOUT ${AFFORD_TEST_TIMEOUT})
endfunction()

# Unit suites, one per library, mirroring the folders.
afford_test(geometry_test
  SOURCES core/geometry/camera_test.cc core/geometry/mesh_colours_test.cc
          core/geometry/mesh_io_test.cc core/geometry/nearest_points_test.cc
          core/geometry/obj_materials_test.cc
          core/geometry/oriented_box_test.cc
  LIBS afford::geometry afford::sim assimp::assimp ${OpenCV_LIBS})

afford_test(frames_test
  SOURCES core/frames/depth_frame_test.cc core/frames/png_test.cc
  LIBS afford::frames ${OpenCV_LIBS} PkgConfig::DEFLATE)

afford_test(stable_poses_test
  SOURCES core/stable_poses/pose_groups_test.cc core/stable_poses/stable_poses_test.cc
  LIBS afford::stable_poses afford::sim)

afford_test(affordance_test
  SOURCES core/affordance/affordances_test.cc core/affordance/pose_descriptors_test.cc
          core/affordance/affordance_learning_test.cc core/affordance/computed_evidence_test.cc
          core/affordance/observed_shape_test.cc
  LIBS afford::affordance afford::sim)

afford_test(recognition_test
  SOURCES core/recognition/confidence_test.cc core/recognition/convex_parts_test.cc
          core/recognition/frame_recognition_test.cc
          core/recognition/colour_check_test.cc core/recognition/icp_test.cc
          core/recognition/matching_test.cc core/recognition/verification_test.cc
          core/recognition/roll_alignment_test.cc core/recognition/roll_histogram_test.cc
          core/recognition/size_and_noise_test.cc core/recognition/stacking_test.cc
  LIBS afford::recognition afford::sim ${PCL_LIBRARIES})
target_include_directories(recognition_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

afford_test(parts_test
  SOURCES core/parts/part_labels_test.cc core/parts/annotation_test.cc
  LIBS afford::parts afford::sim)

afford_test(storage_test
  SOURCES storage/model_store_test.cc
  LIBS afford::storage SQLite::SQLite3)

add_library(afford_test_server_process STATIC testing/server_process.cc)
target_include_directories(afford_test_server_process PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(afford_test_server_process
  PUBLIC AFFORD_TEST_TIME_SCALE=${AFFORD_TEST_TIME_SCALE}
  PRIVATE
  AFFORD_AFFORDCTL_PATH="$<TARGET_FILE:affordctl>"
  AFFORD_AFFORDD_PATH="$<TARGET_FILE:affordd>"
  AFFORD_AFFORD_PATH="$<TARGET_FILE:afford>")
target_link_libraries(afford_test_server_process PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(afford_test_server_process affordd affordctl afford)

add_library(afford_test_demo_models STATIC testing/demo_models_in_server.cc)
target_link_libraries(afford_test_demo_models PUBLIC afford_test_server_process afford::core
                      afford::sim)

afford_test(integration_test
  SOURCES integration/admin_cli_test.cc integration/learning_cli_test.cc
          integration/recognition_cli_test.cc integration/annotation_cli_test.cc
          integration/floor_scene_test.cc integration/access_cli_test.cc
          integration/isolated_analysis_cli_test.cc integration/admission_cli_test.cc
          integration/observability_cli_test.cc integration/keepalive_cli_test.cc
          integration/colour_cli_test.cc
  LIBS afford_test_demo_models afford::client afford::core afford::sim afford::proto afford_health_proto
       nlohmann_json::nlohmann_json ${OpenCV_LIBS} PkgConfig::HTTPLIB)
target_compile_definitions(integration_test PRIVATE AFFORD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

afford_test(realdata_test
  SOURCES realdata/real_meshes_test.cc realdata/real_frames_test.cc
  LIBS afford_test_server_process afford::sim afford::stable_poses nlohmann_json::nlohmann_json)
target_compile_definitions(realdata_test PRIVATE AFFORD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

afford_test(realscenes_test
  SOURCES realdata/real_scenes_test.cc
  LIBS afford::recognition ${PCL_LIBRARIES})
target_include_directories(realscenes_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(realscenes_test PRIVATE AFFORD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

afford_test(service_test
  SOURCES service/service_test.cc service/isolated_analysis_test.cc
          service/frame_admission_test.cc service/model_meshes_test.cc
  LIBS afford::service afford::sim)
target_compile_definitions(service_test PRIVATE
  AFFORD_ANALYSE_PATH="$<TARGET_FILE:affordd-analyse>")
add_dependencies(service_test affordd-analyse)

afford_test(server_test
  SOURCES server/server_test.cc server/config_test.cc
  LIBS afford::server nlohmann_json::nlohmann_json)
target_compile_definitions(server_test PRIVATE AFFORD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

find_package(Bullet REQUIRED)
afford_test(physics_test
  SOURCES core/stable_poses/physics_drop_test.cc
  LIBS afford::stable_poses afford::sim ${BULLET_LIBRARIES})
target_include_directories(physics_test PRIVATE ${BULLET_INCLUDE_DIRS})


# The house format, checked on every C++ file (tests/style/check_format.sh).
find_program(CLANG_FORMAT clang-format REQUIRED)
add_test(NAME StyleTest.EveryFileIsClangFormatted
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/style/check_format.sh)
set_tests_properties(StyleTest.EveryFileIsClangFormatted PROPERTIES
                     ENVIRONMENT CLANG_FORMAT=${CLANG_FORMAT})
add_subdirectory(fuzz)

# The Python client against the real server (Debian's python3: its grpcio, numpy and OpenCV).
find_program(AFFORD_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
foreach(suite test_client test_ros test_ros1 test_fleet test_catalogue_heldout)
  add_test(NAME Python.${suite} COMMAND ${AFFORD_SYSTEM_PYTHON} -m unittest -v ${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.${suite} PROPERTIES TIMEOUT ${AFFORD_TEST_TIMEOUT} ENVIRONMENT
    "AFFORD_TEST_TIME_SCALE=${AFFORD_TEST_TIME_SCALE};PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;AFFORDD=$<TARGET_FILE:affordd>;AFFORD=$<TARGET_FILE:afford>;AFFORDCTL=$<TARGET_FILE:affordctl>")
endforeach()

afford_test(console_test
  SOURCES console/console_unit_test.cc
  LIBS afford::console)

# The operator console in a real browser: Debian's chromium, headless, driven by puppeteer-core
# (console/web/package.json); skipped (77) only where chromium cannot start.
find_program(AFFORD_NODE node)
if(AFFORD_NODE)
  add_test(NAME Console.browser COMMAND ${AFFORD_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/console/console.test.mjs)
  math(EXPR AFFORD_BROWSER_TIMEOUT "900 * ${AFFORD_TEST_TIME_SCALE}")
  set_tests_properties(Console.browser PROPERTIES SKIP_RETURN_CODE 77
    TIMEOUT ${AFFORD_BROWSER_TIMEOUT} ENVIRONMENT
    "AFFORD_TEST_TIME_SCALE=${AFFORD_TEST_TIME_SCALE};AFFORDD=$<TARGET_FILE:affordd>;AFFORDCTL=$<TARGET_FILE:affordctl>;NODE_MODULES=${AFFORD_CONSOLE_NODE_MODULES};ANNOTATION_BENCH=$<$<TARGET_EXISTS:annotation_bench>:$<TARGET_FILE:annotation_bench>>;AFFORD_SHARED_DATA=${PROJECT_SOURCE_DIR}/../shared/data")
endif()

# The deployment files, checked offline (skipped where systemd-analyze or kubectl is missing).
foreach(check systemd k8s)
  add_test(NAME Deploy.${check}
           COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/check_deploy.sh ${check} $<TARGET_FILE:affordd>
                   ${PROJECT_BINARY_DIR}/npm)
  set_tests_properties(Deploy.${check} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()
