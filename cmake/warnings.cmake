# Project warnings as an INTERFACE target, linked PRIVATE by each project target, so that the
# generated protobuf code is not held to them.
add_library(afford_warnings INTERFACE)
target_compile_options(afford_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-sign-compare)
option(AFFORD_WERROR "Treat project warnings as errors" OFF)
if(AFFORD_WERROR)
  target_compile_options(afford_warnings INTERFACE -Werror)
endif()
