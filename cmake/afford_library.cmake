# afford_library(NAME SOURCES ... [PUBLIC ...] [PRIVATE ...]): one static library per folder,
# named afford_NAME with the alias afford::NAME, the project root on its include path and the
# project warnings linked privately.
function(afford_library name)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(afford_${name} STATIC ${L_SOURCES})
  add_library(afford::${name} ALIAS afford_${name})
  target_include_directories(afford_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(afford_${name} PUBLIC ${L_PUBLIC} PRIVATE afford_warnings ${L_PRIVATE})
endfunction()
