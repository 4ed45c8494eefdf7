add_executable(registration_bench registration_bench.cc)
target_link_libraries(registration_bench PRIVATE afford::core afford::sim afford_warnings)

add_executable(affordance_eval affordance_eval.cc labelled_meshes.cc)
target_link_libraries(affordance_eval PRIVATE afford::core afford::sim afford::client nlohmann_json::nlohmann_json
                      ${OpenCV_LIBS} afford_warnings)

add_executable(recognition_eval recognition_eval.cc)
target_link_libraries(recognition_eval PRIVATE afford::core afford::sim afford::client nlohmann_json::nlohmann_json
                      afford_warnings)

add_executable(ppf_compare ppf_compare.cc)
target_link_libraries(ppf_compare PRIVATE afford::core afford::sim ${OpenCV_LIBS} opencv_surface_matching afford_warnings)

add_executable(annotation_bench annotation_bench.cc)
target_link_libraries(annotation_bench PRIVATE afford::core afford::sim ${OpenCV_LIBS} afford_warnings)

add_executable(confidence_eval confidence_eval.cc)
target_link_libraries(confidence_eval PRIVATE bench_shared_meshes afford::sim nlohmann_json::nlohmann_json
                      ${OpenCV_LIBS} afford_warnings)

add_library(bench_shared_meshes STATIC shared_meshes.cc)
target_link_libraries(bench_shared_meshes PUBLIC afford::core afford::client afford_warnings)

add_executable(recall_eval recall_eval.cc)
target_link_libraries(recall_eval PRIVATE bench_shared_meshes afford::sim nlohmann_json::nlohmann_json
                      afford_warnings)

add_executable(evidence_picture evidence_picture.cc)
target_link_libraries(evidence_picture PRIVATE afford::core ${OpenCV_LIBS} afford_warnings)

add_executable(load_gen load_gen.cc)
target_link_libraries(load_gen PRIVATE afford::client afford::core afford::sim afford_warnings)

add_executable(shape_affordance_eval shape_affordance_eval.cc labelled_meshes.cc)
target_link_libraries(shape_affordance_eval PRIVATE afford::core afford::sim afford::client
                      nlohmann_json::nlohmann_json ${OpenCV_LIBS} ${PCL_LIBRARIES} afford_warnings)
target_include_directories(shape_affordance_eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

add_executable(recognition_probe recognition_probe.cc)
target_link_libraries(recognition_probe PRIVATE bench_shared_meshes afford::sim afford_warnings)

add_executable(colour_eval colour_eval.cc)
target_link_libraries(colour_eval PRIVATE bench_shared_meshes afford::sim ${OpenCV_LIBS} afford_warnings)
