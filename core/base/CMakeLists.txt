# Status macros and small containers: what every other library needs, storage included.
add_library(afford_base INTERFACE)
add_library(afford::base ALIAS afford_base)
target_include_directories(afford_base INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(afford_base INTERFACE absl::status absl::statusor)
