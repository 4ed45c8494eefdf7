# Fuzz targets: frame decoding, mesh import, mesh upload, label and token parsing, request
# conversion. In the normal build each target is linked with a replay driver and runs as a test
# over its seed corpus and a fixed number of random mutations of it (a few seconds). The
# mesh_import target imports in process: the regression seeds an importer once hung or crashed
# on must be refused by the checks before it. The mesh_upload target sends the same inputs
# through the analysis child, as the server does (a process per input, so fewer runs): a crash
# inside assimp itself must come back as an answer. With AFFORD_FUZZ (deploy/fuzz.sh, Debian's
# clang) each is also a libFuzzer binary, fuzz_NAME, with coverage guidance.
set(AFFORD_FUZZ_TARGETS frame_decode mesh_import mesh_upload label_parse request)
set(AFFORD_FUZZ_LIBS_frame_decode afford::frames)
set(AFFORD_FUZZ_LIBS_mesh_import afford::geometry)
set(AFFORD_FUZZ_LIBS_mesh_upload afford::service)
set(AFFORD_FUZZ_LIBS_label_parse afford::parts afford::server)
set(AFFORD_FUZZ_LIBS_request afford::server)
# Mutations per test run: a few seconds each on this project's CI machine.
set(AFFORD_FUZZ_RUNS_frame_decode 40000)
set(AFFORD_FUZZ_RUNS_mesh_import 20000)
set(AFFORD_FUZZ_RUNS_mesh_upload 150)
set(AFFORD_FUZZ_RUNS_label_parse 200000)
set(AFFORD_FUZZ_RUNS_request 200000)
set(AFFORD_FUZZ_CORPUS_mesh_upload mesh_import)  # the same inputs

foreach(target ${AFFORD_FUZZ_TARGETS})
  add_executable(fuzz_${target}_replay ${target}_fuzz.cc fuzz_replay_main.cc)
  target_include_directories(fuzz_${target}_replay PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${target}_replay PRIVATE ${AFFORD_FUZZ_LIBS_${target}})
  set(corpus ${target})
  if(AFFORD_FUZZ_CORPUS_${target})
    set(corpus ${AFFORD_FUZZ_CORPUS_${target}})
  endif()
  add_test(NAME FuzzReplay.${target}
           COMMAND fuzz_${target}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus}
                   --runs ${AFFORD_FUZZ_RUNS_${target}})
  # A sanitized build runs the same mutations several times slower.
  if(AFFORD_SANITIZE)
    set_tests_properties(FuzzReplay.${target} PROPERTIES TIMEOUT 900)
  else()
    set_tests_properties(FuzzReplay.${target} PROPERTIES TIMEOUT 120)
  endif()
  if(AFFORD_FUZZ)
    add_executable(fuzz_${target} ${target}_fuzz.cc)
    target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(fuzz_${target} PRIVATE ${AFFORD_FUZZ_LIBS_${target}})
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
set(mesh_upload_binaries fuzz_mesh_upload_replay)
if(AFFORD_FUZZ)
  list(APPEND mesh_upload_binaries fuzz_mesh_upload)
endif()
foreach(binary ${mesh_upload_binaries})
  target_compile_definitions(${binary} PRIVATE
                             AFFORD_ANALYSE_PATH="$<TARGET_FILE:affordd-analyse>")
  add_dependencies(${binary} affordd-analyse)
endforeach()

